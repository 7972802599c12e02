"""Batched opponents of ``PettingZooVecEnv`` (``opponents=`` + ``opponent_policy=``) and the
self-play pool acting through them: slot-formatted observations, one call per step, the same
trajectories as the per-agent ``others=`` path and as every agent a slot, processes or not."""

import gymnasium
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from toy_envs import JointTarget  # noqa: E402

import pz_faultyrobots  # noqa: E402
from baselines.common.selfplay import (  # noqa: E402
    OpponentPool,
    SelfPlayCallback,
    SelfPlayConfig,
    opponent_policy,
    split_teams,
)
from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv  # noqa: E402

BLUE, PURPLE = ["blue_striker", "blue_goalie"], ["purple_striker", "purple_goalie"]


def seeded(make, seed):
    """A factory whose env is seeded once, so copies replay alike whatever the slot layout
    (``VecEnv.seed`` would give copy ``c`` a seed that depends on the number of slots)."""

    def factory():
        env = make()
        env.reset(seed=seed)
        return env

    return factory


def soccer(**kwargs):
    return lambda: pz_faultyrobots.make("soccer_twos-v0", obs_type="vector", max_cycles=6, **kwargs)


def ant_8x1():
    return pz_faultyrobots.make("faulty_ant-v0", partition="8x1", max_cycles=5, terminate_when_unhealthy=False)


class Recorder:
    """An opponent policy that replays given actions and records what it was called with."""

    def __init__(self, actions=None, policy=None):
        self.actions, self.policy, self.calls = actions, policy, []

    def __call__(self, observations):
        self.calls.append(observations.copy())
        return self.policy(observations) if self.policy else self.actions


def deterministic_actions(observations):
    """MultiDiscrete([3, 3, 3]) actions that depend on the first 81 observation entries only."""
    return (observations[:, :3] > 0).astype(np.int64) + (observations[:, 3:6] > 0)


@pytest.mark.parametrize("indicator", [False, True])
@pytest.mark.parametrize(
    "make, learners, opponents",
    [
        pytest.param(soccer(), BLUE, PURPLE, id="soccer"),
        pytest.param(soccer(action_type="continuous"), BLUE, PURPLE, id="soccer-continuous"),
        pytest.param(ant_8x1, [f"agent_{i}" for i in range(4)], [f"agent_{i}" for i in range(4, 8)], id="ant-8x1"),
    ],
)
def test_opponents_see_slot_rows_of_the_same_copy(make, learners, opponents, indicator):
    """Side by side with every agent a slot and the same actions: the opponent policy receives
    exactly the rows that the all-slots env gives those agents (padded: ant 8x1 has 29 and 32
    entries), plus slot ``j``'s one-hot for opponent ``j``; the learners' slots match too."""
    n_copies = 3
    factories = [seeded(make, 10 + c) for c in range(n_copies)]
    every = PettingZooVecEnv(factories)  # every agent a slot, no indicator: the raw padded rows
    possible = every.layout.agents
    n_all, n, m = len(possible), len(learners), len(opponents)
    learner_rows = np.array([c * n_all + possible.index(a) for c in range(n_copies) for a in learners])
    opponent_rows = np.array([c * n_all + possible.index(a) for c in range(n_copies) for a in opponents])
    policy = Recorder()
    venv = PettingZooVecEnv(factories, agents=learners, opponents=opponents, opponent_policy=policy,
                            agent_indicator=indicator)
    width = every.layout.obs_size
    assert venv.observation_space.shape == (width + (n if indicator else 0),)
    expected_indicator = np.tile(np.eye(n, dtype=np.float32)[:m], (n_copies, 1))
    every_obs, obs = every.reset(), venv.reset()
    every.action_space.seed(0)
    resets = 0
    for _ in range(13):  # two automatic resets (max_cycles 6 / 5)
        received = venv.opponent_observations
        assert received.shape == (n_copies * m, venv.observation_space.shape[0])
        np.testing.assert_array_equal(received[:, :width], every_obs[opponent_rows])
        np.testing.assert_array_equal(obs[:, :width], every_obs[learner_rows])
        if indicator:
            np.testing.assert_array_equal(received[:, width:], expected_indicator)
            np.testing.assert_array_equal(obs[:, width:], np.tile(np.eye(n), (n_copies, 1)))
        actions = np.stack([every.action_space.sample() for _ in range(every.num_envs)])
        policy.actions = actions[opponent_rows]
        every_obs, every_rewards, every_dones, _ = every.step(actions)
        obs, rewards, dones, infos = venv.step(actions[learner_rows])
        np.testing.assert_array_equal(policy.calls[-1], received)
        np.testing.assert_array_equal(rewards, every_rewards[learner_rows])
        np.testing.assert_array_equal(dones, every_dones[learner_rows])
        resets += "reset_info" in infos[0]
    assert resets >= 2 and len(policy.calls) == 13


def test_opponent_policy_is_called_once_per_step_with_every_opponent():
    n_copies = 3
    policy = Recorder(policy=deterministic_actions)
    venv = PettingZooVecEnv([soccer()] * n_copies, agents=BLUE, opponents=PURPLE, opponent_policy=policy,
                            agent_indicator=True)
    venv.reset()
    assert policy.calls == []  # resetting asks nothing
    for step in range(1, 9):  # across an automatic reset
        venv.step(np.zeros((venv.num_envs, 3), dtype=np.int64))
        assert len(policy.calls) == step
    assert {call.shape for call in policy.calls} == {(n_copies * 2, 81 + 2)}
    assert all(call.dtype == venv.observation_space.dtype for call in policy.calls)


@pytest.mark.parametrize("indicator", [False, True])
def test_batched_path_replays_the_per_agent_path(indicator):
    """A deterministic opponent gives the same trajectory through ``opponents=`` (one batched
    call, slot rows) as through ``others=`` (one call per agent and copy, raw observations)."""
    factories = [seeded(soccer(), 3 + c) for c in range(2)]
    others = {a: (lambda o: deterministic_actions(np.asarray(o)[None])[0]) for a in PURPLE}
    old = PettingZooVecEnv(factories, agents=BLUE, others=others, agent_indicator=indicator)
    new = PettingZooVecEnv(factories, agents=BLUE, opponents=PURPLE,
                           opponent_policy=lambda rows: deterministic_actions(rows[:, :81]), agent_indicator=indicator)
    rng = np.random.default_rng(0)
    resets = 0
    old_obs, new_obs = old.reset(), new.reset()
    np.testing.assert_array_equal(new_obs, old_obs)
    for _ in range(14):
        actions = rng.integers(0, 3, (old.num_envs, 3))
        old_obs, old_rewards, old_dones, old_infos = old.step(actions)
        new_obs, new_rewards, new_dones, new_infos = new.step(actions)
        np.testing.assert_array_equal(new_obs, old_obs)
        np.testing.assert_array_equal(new_rewards, old_rewards)
        np.testing.assert_array_equal(new_dones, old_dones)
        for old_info, new_info in zip(old_infos, new_infos):
            if "terminal_observation" in old_info:
                np.testing.assert_array_equal(new_info["terminal_observation"], old_info["terminal_observation"])
        for c in range(2):  # the opponents' rows are their raw observations of the same copy
            raw = old.runners[c].last_obs
            np.testing.assert_array_equal(new.opponent_observations[2 * c:2 * c + 2, :81],
                                          np.stack([raw[a] for a in PURPLE]))
        resets += bool(old_dones.any())
    assert resets >= 2


def test_processes_give_the_same_results_as_in_process():
    def rollout(processes):
        policy = Recorder(policy=deterministic_actions)
        venv = PettingZooVecEnv([seeded(soccer(), 7 + c) for c in range(2)], agents=BLUE, opponents=PURPLE,
                                opponent_policy=policy, agent_indicator=True, processes=processes)
        rng = np.random.default_rng(1)
        seen = [venv.reset(), venv.opponent_observations]
        for _ in range(13):
            obs, rewards, dones, _ = venv.step(rng.integers(0, 3, (venv.num_envs, 3)))
            seen += [obs, rewards, dones, venv.opponent_observations]
        venv.close()
        return seen, policy.calls

    (in_process, in_calls), (workers, worker_calls) = rollout(False), rollout(True)
    assert len(worker_calls) == len(in_calls) == 13
    for a, b in zip(in_process + in_calls, workers + worker_calls):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("action_type", ["discrete", "continuous"])
def test_ppo_with_agent_indicator_plays_the_opponents(action_type):
    """The learner's own policy and a frozen snapshot act for the opponents from their slot rows
    (83 entries with the indicator; raw 81-entry observations crashed ``predict``)."""
    make = soccer(action_type=action_type)
    learners, opponents = split_teams(make().possible_agents)
    pool = OpponentPool(SelfPlayConfig(save_steps=32, swap_steps=16, window=2, play_latest_ratio=0.5), seed=0)
    venv = PettingZooVecEnv([make] * 2, agents=learners, opponents=opponents, opponent_policy=opponent_policy(pool),
                            agent_indicator=True)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, device="cpu", seed=0)
    pool.attach(model)
    model.learn(128, callback=SelfPlayCallback(pool))
    assert pool.draws >= 5 and len(pool.snapshots) == 2
    for current in (None, 1):  # the learner itself, then a snapshot
        pool.current = current
        actions = pool.act_batch(venv.opponent_observations)
        assert actions.shape == (4, 3)
        assert all(venv.action_space.contains(a.astype(venv.action_space.dtype)) for a in actions)
    venv.step(np.stack([venv.action_space.sample() for _ in range(venv.num_envs)]))


@pytest.mark.parametrize("space", [gymnasium.spaces.Discrete(3), gymnasium.spaces.MultiDiscrete([3, 3, 3]),
                                   gymnasium.spaces.MultiDiscrete([2, 4]),
                                   gymnasium.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)], ids=str)
def test_sampled_actions_follow_the_policys_distribution(space):
    """The fast sampler (Gumbel-max, mean + std * noise) draws from SB3's own distribution."""
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    from baselines.common.selfplay import sample_actions

    torch.manual_seed(0)
    obs_space = gymnasium.spaces.Box(-np.inf, np.inf, (5,), dtype=np.float32)
    policy = ActorCriticPolicy(obs_space, space, lr_schedule=lambda _: 0.0, log_std_init=-0.5)
    with torch.no_grad():  # choices far from uniform (probabilities ~0.15 to 0.5), means far from 0
        for p in policy.action_net.parameters():
            p.normal_(0.0, 0.2)
    obs = torch.as_tensor(np.random.default_rng(0).normal(size=(1, 5)), dtype=torch.float32).repeat(20_000, 1)
    samples = sample_actions(policy, obs).numpy()
    with torch.no_grad():
        reference = policy.get_distribution(obs[:1]).distribution
    if isinstance(space, gymnasium.spaces.Box):
        np.testing.assert_allclose(samples.mean(0), reference.mean[0].numpy(), atol=0.02)
        np.testing.assert_allclose(samples.std(0), reference.stddev[0].numpy(), rtol=0.03)
        return
    columns = samples[:, None] if samples.ndim == 1 else samples
    dists = reference if isinstance(reference, list) else [reference]
    assert columns.shape == (20_000, len(dists))
    for column, dist in zip(columns.T, dists):
        probs = dist.probs[0].numpy()
        np.testing.assert_allclose(np.bincount(column, minlength=len(probs)) / len(column), probs, atol=0.015)


def test_pool_draws_stay_deterministic_given_the_seed():
    """Acting draws nothing from the pool's rng: the opponent sequence depends on the seed only."""
    model = PPO("MlpPolicy", PettingZooVecEnv([soccer()]), n_steps=8, batch_size=8, device="cpu", seed=0)

    def draws(act):
        pool = OpponentPool(SelfPlayConfig(window=4, play_latest_ratio=0.3), seed=5)
        pool.attach(model)
        sequence = []
        for _ in range(12):
            pool.snapshot()
            pool.draw()
            if act:
                pool.act_batch(np.zeros((6, 81), dtype=np.float32))
            sequence.append(pool.current)
        return sequence

    assert draws(act=True) == draws(act=False)
    assert len(set(draws(act=False))) > 1


def test_pool_state_round_trips():
    """A pool restored from ``state_dict`` plays the same opponent and draws the same ones next."""
    import torch

    model = PPO("MlpPolicy", PettingZooVecEnv([soccer()]), n_steps=8, batch_size=8, device="cpu", seed=0)
    pool = OpponentPool(SelfPlayConfig(window=3, play_latest_ratio=0.3), seed=2)
    pool.attach(model)
    for _ in range(4):
        with torch.no_grad():
            next(model.policy.parameters()).add_(0.1)
        pool.snapshot()
        pool.draw()
    while pool.current is None:
        pool.draw()
    restored = OpponentPool(SelfPlayConfig(window=3, play_latest_ratio=0.3), seed=99)
    restored.attach(model)
    restored.load_state_dict(torch.load(_saved(pool.state_dict()), weights_only=False))
    assert (restored.current, restored.draws, len(restored.snapshots)) == (pool.current, pool.draws, 3)
    for mine, theirs in zip(restored.frozen.state_dict().values(), pool.frozen.state_dict().values()):
        torch.testing.assert_close(mine, theirs)
    following = []
    for p in (pool, restored):
        drawn = []
        for _ in range(8):
            p.draw()
            drawn.append(p.current)
        following.append(drawn)
    assert following[0] == following[1] and len(set(following[0])) > 1


def _saved(state):
    import io

    import torch

    buffer = io.BytesIO()
    torch.save(state, buffer)
    buffer.seek(0)
    return buffer


def test_gone_opponents_get_zero_rows_and_their_actions_are_ignored():
    """An opponent that leaves before its copy ends (agent_0 at step 2) gets a zero row, indicator
    included, and the env no longer receives its action, until the copy resets."""

    class Staggered(pz_faultyrobots.ant.FaultyAntEnv):
        def step(self, actions):
            gone = "agent_0" not in self.agents
            if gone:  # the physics still needs a command for agent_0's motors
                actions = {"agent_0": np.zeros(2), **actions}
                self.agents = list(self.possible_agents)
            obs, rewards, terms, truncs, infos = super().step(actions)
            if gone or self.step_count == 2:
                if gone:
                    for d in (obs, rewards, terms, truncs, infos):
                        d.pop("agent_0")
                else:
                    terms = {**terms, "agent_0": True}
                self.agents = [a for a in self.agents if a != "agent_0"]
            return obs, rewards, terms, truncs, infos

    policy = Recorder(actions=np.full((1, 2), 0.9, dtype=np.float32))
    venv = PettingZooVecEnv([lambda: Staggered(max_cycles=4, terminate_when_unhealthy=False)],
                            agents=["agent_1", "agent_2", "agent_3"], opponents=["agent_0"], opponent_policy=policy,
                            agent_indicator=True)
    venv.reset()
    env = venv.runners[0].env
    hip, ankle = env.layout.actuator_of_joint["hip_1"], env.layout.actuator_of_joint["ankle_1"]
    rows, ctrl = [], []
    for _ in range(4):
        venv.step(np.zeros((3, 2), dtype=np.float32))
        rows.append(venv.opponent_observations[0].copy())
        ctrl.append(env.data.ctrl[[hip, ankle]].copy())
    np.testing.assert_allclose(ctrl[0], [0.9, 0.9], rtol=1e-6)  # alive: its action arrives
    assert rows[0][-3] == 1.0 and np.abs(rows[0][:42]).sum() > 0  # slot 0's one-hot
    assert not rows[1].any() and not rows[2].any()  # gone after step 2: zeros, indicator too
    np.testing.assert_array_equal(ctrl[2], [0.0, 0.0])  # and its action is ignored
    assert len(policy.calls) == 4 and not policy.calls[2].any()
    assert rows[3][-3] == 1.0 and np.abs(rows[3][:42]).sum() > 0  # the copy reset: back


def test_box_actions_are_cut_to_each_opponents_size():
    class Uneven(JointTarget):
        """agent_0 acts with two numbers, agent_1 with one; the env keeps what it receives."""

        def __init__(self):
            super().__init__(episode_length=3)
            self.received = []

        def action_space(self, agent):
            return gymnasium.spaces.Box(-1.0, 1.0, (2,) if agent == "agent_0" else (1,), dtype=np.float32)

        def step(self, actions):
            self.received.append({a: np.asarray(v).copy() for a, v in actions.items()})
            return super().step(actions)

    venv = PettingZooVecEnv([Uneven] * 2, agents=["agent_0"], opponents=["agent_1"],
                            opponent_policy=lambda rows: np.array([[0.3, 0.7], [-0.2, 0.5]], dtype=np.float32))
    venv.reset()
    venv.step(np.array([[0.1, 0.2], [0.4, 0.5]], dtype=np.float32))
    for runner, mine, theirs in zip(venv.runners, ([0.1, 0.2], [0.4, 0.5]), ([0.3], [-0.2])):
        np.testing.assert_allclose(runner.env.received[-1]["agent_0"], mine)
        np.testing.assert_allclose(runner.env.received[-1]["agent_1"], theirs)


def test_opponent_arguments_are_checked():
    with pytest.raises(ValueError, match="give both or neither"):
        PettingZooVecEnv([soccer()], agents=BLUE, opponents=PURPLE)
    with pytest.raises(ValueError, match="each agent once"):
        PettingZooVecEnv([soccer()], agents=BLUE, opponents=["blue_goalie", "purple_striker", "purple_goalie"],
                         opponent_policy=deterministic_actions)
    with pytest.raises(ValueError, match="cannot also have a policy"):
        PettingZooVecEnv([soccer()], agents=BLUE, opponents=PURPLE, opponent_policy=deterministic_actions,
                         others={"purple_goalie": lambda o: np.zeros(3, dtype=np.int64)})
    with pytest.raises(ValueError, match="one-hot"):
        PettingZooVecEnv([soccer()], agents=["blue_striker"], opponents=PURPLE, opponent_policy=deterministic_actions,
                         others={"blue_goalie": lambda o: np.zeros(3, dtype=np.int64)}, agent_indicator=True)
    venv = PettingZooVecEnv([soccer()], agents=BLUE, opponents=PURPLE, opponent_policy=lambda rows: rows[:1, :3])
    venv.reset()
    with pytest.raises(ValueError, match="returned 1 actions for 2 opponents"):
        venv.step(np.zeros((2, 3), dtype=np.int64))


def _reference_game(seed, steps, blue_actions, handed_over):
    """One copy stepped by hand: blue plays ``blue_actions``; purple plays the heuristics built
    directly on this env on the steps ``handed_over``, ``deterministic_actions`` otherwise."""
    from pz_faultyrobots.soccer.scripted import GoalkeeperHeuristic, StrikerHeuristic

    env = soccer()()
    env.reset(seed=seed)
    heuristics = {"purple_striker": StrikerHeuristic(env, "purple_striker"),
                  "purple_goalie": GoalkeeperHeuristic(env, "purple_goalie")}
    obs, _ = env.reset()
    seen, scripted_moved = [], False
    for t in range(steps):
        joint = {a: blue_actions[t][i] for i, a in enumerate(BLUE)}
        for agent in PURPLE:
            if handed_over(t):
                joint[agent] = heuristics[agent](obs[agent])
                scripted_moved |= bool(np.any(joint[agent] != 0))
            else:
                joint[agent] = deterministic_actions(np.asarray(obs[agent])[None])[0]
        obs, rewards, _, _, _ = env.step(joint)
        seen.append((np.stack([obs[a] for a in BLUE]), np.array([rewards[a] for a in BLUE], dtype=np.float32)))
        if not env.agents:
            obs, _ = env.reset()
            seen[-1] = (np.stack([obs[a] for a in BLUE]), seen[-1][1])
    env.close()
    return seen, scripted_moved


@pytest.mark.parametrize("processes", [False, True])
def test_scripted_opponents_act_on_the_steps_the_policy_hands_over(processes):
    """``opponent_policy`` returning ``None`` hands the step to each copy's own scripted players
    (built in the copy, reading its physics): the slots see exactly the game of a plain env whose
    purple players are the heuristics on those steps and the batched policy on the others."""
    import functools

    from pz_faultyrobots.soccer.scripted import scripted_team

    handed_over = lambda t: (t // 3) % 2 == 0  # noqa: E731  three steps scripted, three batched
    calls = []

    def policy(rows):
        calls.append(len(rows))
        return None if handed_over(len(calls) - 1) else deterministic_actions(rows[:, :81])

    venv = PettingZooVecEnv([seeded(soccer(), 20 + c) for c in range(2)], agents=BLUE, opponents=PURPLE,
                            opponent_policy=policy, processes=processes,
                            scripted_opponents=functools.partial(scripted_team, agents=PURPLE))
    rng = np.random.default_rng(4)
    blue = rng.integers(0, 3, (15, venv.num_envs, 3))
    venv.reset()
    got = [venv.step(blue[t])[:2] for t in range(15)]
    venv.close()
    for c in range(2):
        seen, moved = _reference_game(20 + c, 15, blue[:, 2 * c:2 * c + 2], handed_over)
        assert moved
        for t, (obs, rewards) in enumerate(seen):
            np.testing.assert_array_equal(got[t][0][2 * c:2 * c + 2], obs)
            np.testing.assert_array_equal(got[t][1][2 * c:2 * c + 2], rewards)
    # the batched policy alone is not the same game: the scripted players really acted
    plain = _reference_game(20, 15, blue[:, :2], lambda t: False)[0]
    assert any(not np.array_equal(p[0], g[0][:2]) for p, g in zip(plain, got))


def test_scripted_opponent_arguments_are_checked():
    import functools

    from pz_faultyrobots.soccer.scripted import scripted_team

    with pytest.raises(ValueError, match="opponent_policy returned None"):
        venv = PettingZooVecEnv([soccer()], agents=BLUE, opponents=PURPLE, opponent_policy=lambda rows: None)
        venv.reset()
        venv.step(np.zeros((2, 3), dtype=np.int64))
    with pytest.raises(TypeError, match="factory"):
        PettingZooVecEnv([soccer()], agents=BLUE, opponents=PURPLE, opponent_policy=deterministic_actions,
                         scripted_opponents={"purple_striker": None})
    with pytest.raises(ValueError, match="give opponents"):
        PettingZooVecEnv([soccer()], scripted_opponents=functools.partial(scripted_team, agents=PURPLE))
    with pytest.raises(ValueError, match="a player for each opponent"):
        PettingZooVecEnv([soccer()], agents=BLUE, opponents=PURPLE, opponent_policy=deterministic_actions,
                         scripted_opponents=functools.partial(scripted_team, agents=PURPLE[:1]))
    with pytest.raises(ValueError, match="not a soccer player"):
        scripted_team(soccer()(), ["agent_0"])


def test_the_scripted_team_as_a_drawn_opponent():
    """With ``scripted_ratio`` a draw may make the scripted team the opponent: the batched path
    then answers ``None`` (the copies' scripted players act), the game is not rated, the draw is
    restored on resume, and the shares of random, scripted and pool draws follow the ratios."""
    import torch

    from baselines.common.selfplay import RANDOM, SCRIPTED, scripted_opponents

    space = gymnasium.spaces.MultiDiscrete([3, 3, 3])
    model = PPO("MlpPolicy", PettingZooVecEnv([soccer()]), n_steps=8, batch_size=8, device="cpu", seed=0)
    pool = OpponentPool(SelfPlayConfig(scripted_ratio=1.0), seed=0, action_space=space)
    pool.attach(model)
    pool.draw()
    assert pool.current == SCRIPTED and pool.act_batch(np.zeros((4, 81), dtype=np.float32)) is None
    assert pool.record(1.0) == pool.elo == 1200.0  # not rated
    with pytest.raises(ValueError, match="batched path"):
        pool.act(np.zeros(81, dtype=np.float32))
    restored = OpponentPool(SelfPlayConfig(scripted_ratio=1.0), seed=9, action_space=space)
    restored.attach(model)
    restored.load_state_dict(torch.load(_saved(pool.state_dict()), weights_only=False))
    assert restored.current == SCRIPTED
    mixed = OpponentPool(SelfPlayConfig(random_ratio=0.2, scripted_ratio=0.3, play_latest_ratio=1.0), seed=1,
                         action_space=space)
    mixed.attach(model)
    drawn = []
    for _ in range(2000):
        mixed.draw()
        drawn.append(mixed.current)
    assert set(drawn) == {RANDOM, SCRIPTED, None}
    assert abs(drawn.count(RANDOM) / 2000 - 0.2) < 0.03 and abs(drawn.count(SCRIPTED) / 2000 - 0.3) < 0.03
    assert scripted_opponents(pool, PURPLE)(soccer()()).keys() == set(PURPLE)
    assert scripted_opponents(OpponentPool(SelfPlayConfig(), seed=0), PURPLE) is None
    with pytest.raises(ValueError, match="at most 1"):
        SelfPlayConfig(random_ratio=0.6, scripted_ratio=0.5)
    with pytest.raises(ValueError, match="scripted_ratio"):
        SelfPlayConfig(scripted_ratio=-0.1)

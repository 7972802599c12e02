"""Behaviour cloning of the scripted soccer team: the demonstrations are the scripted players'
own games (replayed here with the tournament's ``play_game`` loop), noise changes what is played
and not what is taught, the clone fits its teacher, and a run starts from the clone."""

import dataclasses
import json
import os

import numpy as np
import pytest

import pz_faultyrobots
from baselines.common import demonstrations
from pz_faultyrobots.soccer.scripted import scripted_team
from pz_faultyrobots.wrappers.sb3 import SlotLayout

KWARGS = {"obs_type": "vector", "reward_mode": "team", "max_cycles": 60}
BLUE, PURPLE = ["blue_striker", "blue_goalie"], ["purple_striker", "purple_goalie"]


SHAPED = {**KWARGS, "shaping": ["ball_to_goal", "approach_ball"], "shaping_roles": ["striker", "goalie"]}


def _replay_rewards(seed: int):
    """Every player's rewards along game 0 of :func:`demonstrations.collect` without noise."""
    env = pz_faultyrobots.make("soccer_twos-v0", **SHAPED)
    players = scripted_team(env, BLUE + PURPLE)
    obs, _ = env.reset(seed=int(np.random.default_rng(seed).integers(2**31)))
    rewards = {a: [] for a in BLUE + PURPLE}
    while env.agents:
        obs, reward, *_ = env.step({a: players[a](obs[a]) for a in env.agents})
        for a in rewards:
            rewards[a].append(reward[a])
    return rewards


def test_returns_are_each_players_discounted_rewards_to_the_end_of_its_game():
    data = demonstrations.collect("soccer_twos-v0", SHAPED, BLUE, PURPLE, False, games=1, noise=0.0, seed=3)
    returns = demonstrations.discounted_returns(data, 0.9)
    rewards = _replay_rewards(3)
    steps = len(rewards["blue_striker"])
    for k, player in enumerate(BLUE + PURPLE):  # rows per step: blue striker, blue goalie, purple's two
        r = np.asarray(rewards[player])
        expected = [sum(0.9 ** j * r[t + j] for j in range(steps - t)) for t in range(steps)]
        np.testing.assert_allclose(data["reward"][k::4], r, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(returns[k::4], expected, rtol=1e-6, atol=1e-9)
    assert np.abs(returns).max() > 0.01  # the shaping pays along the way


def _replay(seed: int, indicator: bool):
    """Game 0 of :func:`demonstrations.collect` without noise, played by hand: scripted vs
    scripted from the first reset seed its generator draws; every player's (row, action)."""
    env = pz_faultyrobots.make("soccer_twos-v0", **KWARGS)
    layout = SlotLayout(env, BLUE, indicator, PURPLE)
    players = scripted_team(env, BLUE + PURPLE)
    obs, _ = env.reset(seed=int(np.random.default_rng(seed).integers(2**31)))
    rows = {a: [] for a in BLUE + PURPLE}
    while env.agents:
        blue = layout.observations(obs, [True, True])
        purple = layout.opponent_observations(obs, [True, True])
        actions = {a: players[a](obs[a]) for a in env.agents}
        for i, a in enumerate(BLUE):
            rows[a].append((blue[i], actions[a]))
        for j, a in enumerate(PURPLE):
            rows[a].append((purple[j], actions[a]))
        obs, *_ = env.step(actions)
    return rows


@pytest.mark.parametrize("indicator", [False, True])
def test_the_demonstrations_are_the_scripted_players_games(indicator):
    data = demonstrations.collect("soccer_twos-v0", KWARGS, BLUE, PURPLE, indicator, games=1, noise=0.0, seed=3)
    rows = _replay(3, indicator)
    steps = len(rows["blue_striker"])
    assert steps == 60 and len(data["obs"]) == 4 * steps  # both teams taught, every step
    assert data["obs"].shape[1] == 81 + (2 if indicator else 0)
    for slot, (blue, purple) in enumerate(zip(BLUE, PURPLE)):
        mine = data["slot"] == slot
        expected = rows[blue] + rows[purple]  # per step: blue's row, then purple's of the same role
        got_obs, got_actions = data["obs"][mine], data["actions"][mine]
        order = [2 * t for t in range(steps)] + [2 * t + 1 for t in range(steps)]
        for k, (obs, action) in zip(order, expected):
            np.testing.assert_allclose(got_obs[k], obs, rtol=0, atol=1e-6)
            np.testing.assert_array_equal(got_actions[k], action)
    if indicator:  # purple's striker wears the striker slot's one-hot
        assert (data["obs"][data["slot"] == 0][:, 81:] == [1, 0]).all()


def test_noise_changes_the_game_not_the_labels():
    clean = demonstrations.collect("soccer_twos-v0", KWARGS, BLUE, PURPLE, False, games=1, noise=0.0, seed=3)
    noisy = demonstrations.collect("soccer_twos-v0", KWARGS, BLUE, PURPLE, False, games=1, noise=1.0, seed=3)
    # the first step is the same state: the same observations, the same (teacher's) labels
    np.testing.assert_array_equal(noisy["obs"][:4], clean["obs"][:4])
    np.testing.assert_array_equal(noisy["actions"][:4], clean["actions"][:4])
    # then the random executed actions take the game elsewhere
    assert not np.allclose(noisy["obs"][40:], clean["obs"][40:])
    replay = _replay(3, False)
    assert len(noisy["obs"]) == len(clean["obs"]) and len(replay["blue_goalie"]) == 60


def test_random_opponents_are_not_taught():
    data = demonstrations.collect("soccer_twos-v0", KWARGS, BLUE, PURPLE, False, games=2, noise=0.0, seed=0)
    played = [np.count_nonzero(data["game"] == g) for g in (0, 1)]
    steps = [len(_replay(0, False)["blue_striker"]), played[1] // 2]
    assert played == [4 * steps[0], 2 * steps[1]] and steps[1] > 0  # game 1: the random team is not taught
    assert (data["slot"][data["game"] == 1] == np.tile([0, 1], steps[1])).all()
    with pytest.raises(ValueError, match="noise"):
        demonstrations.collect("soccer_twos-v0", KWARGS, BLUE, PURPLE, False, games=1, noise=1.5, seed=0)


def test_clone_fits_a_teacher_and_leaves_the_value_network():
    import gymnasium
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    torch.manual_seed(0)
    space = gymnasium.spaces.Box(-1, 1, (6,), dtype=np.float32)
    policy = ActorCriticPolicy(space, gymnasium.spaces.MultiDiscrete([3, 3, 3]), lambda _: 3e-4, net_arch=[64, 64])
    obs = np.random.default_rng(0).uniform(-1, 1, (3000, 6)).astype(np.float32)
    # the teacher: each branch is 0, 1 or 2 by thirds of one feature
    actions = np.digitize(obs[:, :3], [-1 / 3, 1 / 3]).astype(np.int64)
    value = [p.detach().clone() for p in policy.value_net.parameters()] + \
        [p.detach().clone() for p in policy.mlp_extractor.value_net.parameters()]
    with torch.no_grad():
        start = float((policy.get_distribution(torch.as_tensor(obs)).mode().numpy() == actions).all(1).mean())
    fit = demonstrations.clone(policy, obs, actions, epochs=30, seed=0)
    assert start < 0.2 and fit["accuracy"] > 0.9 and fit["samples"] == 3000
    with torch.no_grad():
        chosen = policy.get_distribution(torch.as_tensor(obs)).mode().numpy()
    assert fit["accuracy"] == pytest.approx(float((chosen == actions).all(1).mean()))
    after = list(policy.value_net.parameters()) + list(policy.mlp_extractor.value_net.parameters())
    assert all(torch.equal(a, b) for a, b in zip(value, after))
    # with returns, the value network learns them (here a function of the observation)
    returns = obs[:, 3] * 2.0 - obs[:, 4]
    fit = demonstrations.clone(policy, obs, actions, epochs=30, seed=0, returns=returns)
    assert fit["explained_variance"] > 0.9 and fit["accuracy"] > 0.9
    with torch.no_grad():
        values = policy.predict_values(torch.as_tensor(obs)).flatten().numpy()
    assert fit["explained_variance"] == pytest.approx(1 - np.var(returns - values) / np.var(returns), abs=1e-3)


def _run(tmp_path, mode, **selfplay):
    from baselines import ppo
    from baselines.common.config import EnvConfig, RunConfig
    from baselines.common.selfplay import SelfPlayConfig

    env = EnvConfig(env_id="soccer_twos-v0", env_kwargs=KWARGS, n_envs=2, agent_indicator=True)
    run = RunConfig(total_timesteps=64, mode=mode, seed=0, runs_dir=str(tmp_path), run_name=f"{mode}", progress=False,
                    eval_episodes=1, checkpoint_every=32)
    config = ppo.PPOConfig(n_steps=16, batch_size=32, n_epochs=1, learning_rate=1e-12)  # the run keeps the clone
    return ppo.train(config, env, run, SelfPlayConfig(self_play=True, **selfplay))


@pytest.mark.parametrize("mode", ["independent", "shared"])
def test_a_run_starts_from_the_clone(tmp_path, mode):
    from baselines.policies import load_policy

    run_dir = _run(tmp_path, mode, demo_games=2, demo_noise=0.0, demo_epochs=20)
    summary = open(os.path.join(run_dir, "summary.txt")).read()
    assert "demonstrations: 2 games of the scripted team (noise 0), cloned for 20 epochs" in summary
    assert ("blue_striker:" in summary) == (mode == "independent")
    assert "value explained variance" not in summary  # demo_value is off
    assert json.load(open(os.path.join(run_dir, "config.json")))["SelfPlayConfig"]["demo_games"] == 2
    # at a learning rate of 1e-12 the final policy is the clone: on a game it has not seen it plays
    # the teacher's striker far more often than the same run without demonstrations
    data = demonstrations.collect("soccer_twos-v0", KWARGS, BLUE, PURPLE, True, games=1, noise=0.0, seed=99)
    obs, teacher = data["obs"][data["slot"] == 0], data["actions"][data["slot"] == 0]

    def agreement(run_dir):
        policy, _ = load_policy(os.path.join(run_dir, "checkpoints", "final.zip"))
        model = policy if mode == "shared" else policy.models[0]
        return float((np.asarray(model.predict(obs, deterministic=True)[0]) == teacher).all(1).mean())

    untrained = agreement(_run(tmp_path / "plain", mode))
    assert agreement(run_dir) > max(0.15, 5 * untrained)


def test_a_resumed_run_does_not_clone_again(tmp_path):
    from baselines import ppo
    from baselines.common.config import EnvConfig, RunConfig
    from baselines.common.selfplay import SelfPlayConfig

    first = _run(tmp_path, "independent", demo_games=1, demo_epochs=1)
    env = EnvConfig(env_id="soccer_twos-v0", env_kwargs=KWARGS, n_envs=2, agent_indicator=True)
    run = RunConfig(total_timesteps=32, mode="independent", seed=0, runs_dir=str(tmp_path), run_name="resumed",
                    progress=False, eval_episodes=1, resume=os.path.join(first, "checkpoints", "step_32.zip"))
    resumed = ppo.train(ppo.PPOConfig(n_steps=16, batch_size=32, n_epochs=1), env, run,
                        SelfPlayConfig(self_play=True, demo_games=1, demo_epochs=1))
    summary = open(os.path.join(resumed, "summary.txt")).read()
    assert "cloned for" not in summary  # it keeps the demonstrations in its loss, collected again
    assert "collected again for the policies' loss (weight 1)" in summary


def test_demonstrations_need_the_scripted_soccer_team_and_an_sb3_learner(tmp_path):
    from baselines import maddpg, mappo, ppo
    from baselines.common.config import EnvConfig, RunConfig
    from baselines.common.off_runner import train_off_policy
    from baselines.common.selfplay import SelfPlayConfig

    run = RunConfig(total_timesteps=32, seed=0, runs_dir=str(tmp_path), progress=False)
    with pytest.raises(ValueError, match="scripted soccer team"):
        ppo.train(ppo.PPOConfig(n_steps=16, batch_size=16), EnvConfig(env_id="faulty_ant-v0", n_envs=1), run,
                  SelfPlayConfig(demo_games=1))
    soccer = EnvConfig(env_id="soccer_twos-v0", env_kwargs=KWARGS, n_envs=1)
    with pytest.raises(ValueError, match="PPO, A2C, MADDPG and MAAC"):
        train_off_policy("mappo", mappo, mappo.MAPPOConfig(), soccer, run,
                         selfplay=SelfPlayConfig(self_play=True, demo_games=1))
    with pytest.raises(ValueError, match="scripted soccer team"):
        train_off_policy("maddpg", maddpg, maddpg.MADDPGConfig(), EnvConfig(env_id="faulty_ant-v0", n_envs=1), run,
                         selfplay=SelfPlayConfig(demo_games=1))
    with pytest.raises(ValueError, match="demo_value"):
        train_off_policy("maddpg", maddpg, maddpg.MADDPGConfig(), soccer, run,
                         selfplay=SelfPlayConfig(self_play=True, demo_games=1, demo_value=True))
    with pytest.raises(ValueError):
        SelfPlayConfig(demo_games=-1)
    assert not os.listdir(tmp_path)  # nothing was left behind


@pytest.mark.parametrize("name", ["maddpg", "maac"])
def test_the_off_policy_actors_log_likelihood_by_hand(name):
    """MADDPG: the sum over branches of each branch's log-softmax at the choice; MAAC: the
    log-softmax of the joint categorical at the row-major index of the three choices."""
    import importlib

    import torch

    from baselines.common.learner import LearnerSpec

    module = importlib.import_module(f"baselines.{name}")
    cls = module.MADDPG if name == "maddpg" else module.MAAC
    learner = cls(cls.CONFIG(), LearnerSpec(n_agents=2, obs_dim=5, branches=(3, 3, 3)), seed=0)
    obs = torch.randn(2, 7, 5)
    actions = torch.as_tensor(np.random.default_rng(0).integers(0, 3, (2, 7, 3)))
    got = learner.demo_log_prob(obs, actions).detach()
    out = learner.actor(obs).detach()
    for i in range(2):
        for b in range(7):
            a = actions[i, b].tolist()
            if name == "maddpg":
                expected = sum(torch.log_softmax(out[i, b, 3 * k:3 * k + 3], -1)[a[k]] for k in range(3))
            else:
                expected = torch.log_softmax(out[i, b], -1)[a[0] * 9 + a[1] * 3 + a[2]]
            assert float(got[i, b]) == pytest.approx(float(expected), abs=1e-5)
    # and the env action the most likely joint choice maps to is that choice (MAAC's unravel)
    best = out.argmax(-1) if name == "maac" else None
    if best is not None:
        one_hot = torch.nn.functional.one_hot(best, 27).numpy()
        choices = learner.env_actions(one_hot)
        assert (choices[..., 0] * 9 + choices[..., 1] * 3 + choices[..., 2] == best.numpy()).all()


@pytest.mark.parametrize("name", ["maddpg", "maac"])
def test_a_soccer_run_of_an_off_policy_learner_starts_from_the_clone(tmp_path, name):
    import importlib

    from baselines.common.config import EnvConfig, RunConfig
    from baselines.common.off_runner import train_off_policy
    from baselines.common.selfplay import SelfPlayConfig
    from baselines.policies import load_policy

    module = importlib.import_module(f"baselines.{name}")
    config = (module.MADDPGConfig if name == "maddpg" else module.MAACConfig)(learning_starts=10_000)
    env = EnvConfig(env_id="soccer_twos-v0", env_kwargs=KWARGS, n_envs=2)

    def run(label, **demos):
        run_cfg = RunConfig(total_timesteps=40, seed=0, runs_dir=str(tmp_path), run_name=label, progress=False,
                            eval_episodes=1)
        return train_off_policy(name, module, config, env, run_cfg, selfplay=SelfPlayConfig(self_play=True, **demos))

    cloned = run("cloned", demo_games=2, demo_noise=0.0, demo_epochs=20)
    summary = open(os.path.join(cloned, "summary.txt")).read()
    assert "demonstrations: 2 games of the scripted team (noise 0), cloned for 20 epochs; blue_striker:" in summary
    data = demonstrations.collect("soccer_twos-v0", KWARGS, BLUE, PURPLE, False, games=1, noise=0.0, seed=99)
    rows = np.stack([np.flatnonzero(data["slot"] == i)[:60] for i in range(2)], axis=1)  # (60, agents)

    def agreement(run_dir):  # learning never started (learning_starts): the final actors are the start's
        policy, _ = load_policy(os.path.join(run_dir, "checkpoints", "final.zip"))
        chosen = policy.learner.env_actions(policy.learner.act(data["obs"][rows]))
        return float((chosen == data["actions"][rows]).all(-1).mean())

    assert agreement(cloned) > max(0.15, 5 * agreement(run("plain")))

    # learning from the third step on: the critics alone while demo_critic_steps last, the clone intact
    config = dataclasses.replace(config, learning_starts=3, batch_size=8, **({"update_every": 2} if name == "maac" else {}))
    warm = run("warm", demo_games=2, demo_noise=0.0, demo_epochs=20, demo_critic_steps=1_000)
    summary = open(os.path.join(warm, "summary.txt")).read()
    assert "the critics learned alone for the first 1000 env steps" in summary and "gradient updates: 0" not in summary
    assert agreement(warm) == agreement(cloned)
    assert agreement(run("eager", demo_games=2, demo_noise=0.0, demo_epochs=20, demo_critic_steps=0)) != agreement(cloned)


def test_demo_value_fits_the_critics_of_a_run(tmp_path):
    run_dir = _run(tmp_path, "independent", demo_games=1, demo_epochs=5, demo_value=True)
    summary = open(os.path.join(run_dir, "summary.txt")).read()
    assert summary.count("value explained variance") == 2  # the striker's and the goalie's


@pytest.mark.parametrize("name", ["maddpg", "maac"])
def test_kept_demonstrations_add_their_weighted_likelihood_to_the_actors_loss(name):
    """``demo_loss`` is weight × the mean negative log-likelihood of a minibatch of the kept
    demonstrations, computed here from the actors' logits by hand; and gradient steps on it
    alone (a zero critic gradient) move the actors towards the teacher's actions."""
    import copy
    import importlib

    import torch

    from baselines.common.learner import LearnerSpec

    module = importlib.import_module(f"baselines.{name}")
    env = pz_faultyrobots.make("soccer_twos-v0", **KWARGS)
    spec = LearnerSpec(2, env.observation_space(BLUE[0]).shape[0], 0, tuple(env.action_space(BLUE[0]).nvec))
    config = (module.MADDPGConfig if name == "maddpg" else module.MAACConfig)(batch_size=64)
    learner = (module.MADDPG if name == "maddpg" else module.MAAC)(config, spec, seed=3)
    data = demonstrations.collect("soccer_twos-v0", KWARGS, BLUE, PURPLE, False, games=2, noise=0.0, seed=5)
    x, y, rows = demonstrations.learner_rows(learner, data)
    assert learner.demo_loss() is None
    learner.keep_demonstrations(x, y, 0.5)
    state, weights = learner.generator.get_state(), copy.deepcopy(learner.actor.state_dict())
    loss = learner.demo_loss()
    learner.generator.set_state(state)
    learner.actor.load_state_dict(weights)  # MAAC's input normalisation moved on the demonstrations
    index = torch.randint(x.shape[1], (64,), generator=learner.generator)
    with torch.no_grad():
        out = learner.actor(x[:, index])
        taken = y[:, index].long()
        if name == "maddpg":  # a log-softmax per branch
            nll, start = 0.0, 0
            for branch, width in enumerate(spec.branches):
                logits = out[..., start:start + width]
                nll = nll - torch.log_softmax(logits, -1).gather(-1, taken[..., branch:branch + 1]).squeeze(-1)
                start += width
        else:  # MAAC: one softmax over the joint choices, numbered row-major (numpy's ravel_multi_index)
            joint = np.ravel_multi_index(tuple(taken.numpy().reshape(-1, len(spec.branches)).T), spec.branches)
            joint = torch.as_tensor(joint).view(*taken.shape[:2], 1)
            nll = -torch.log_softmax(out, -1).gather(-1, joint).squeeze(-1)
    assert float(loss.detach()) == pytest.approx(0.5 * float(nll.mean()), rel=1e-5)

    def agreement():
        chosen = learner.env_actions(learner.act(x.transpose(0, 1).numpy()))
        return float((chosen == data["actions"][rows].swapaxes(0, 1)).all(-1).mean())

    before = agreement()
    for _ in range(100):
        learner.actor_opt.zero_grad()
        learner.demo_loss().backward()
        learner.actor_opt.step()
    assert agreement() > before + 0.2


def test_a_resumed_off_policy_run_collects_its_demonstrations_again(tmp_path):
    from baselines import maddpg
    from baselines.common.config import EnvConfig, RunConfig
    from baselines.common.off_runner import train_off_policy
    from baselines.common.selfplay import SelfPlayConfig

    env = EnvConfig(env_id="soccer_twos-v0", env_kwargs=KWARGS, n_envs=2)
    config = maddpg.MADDPGConfig(learning_starts=3, batch_size=8)
    selfplay = SelfPlayConfig(self_play=True, demo_games=1, demo_epochs=1, demo_critic_steps=10)

    def run(label, resume=None):
        cfg = RunConfig(total_timesteps=20, seed=0, runs_dir=str(tmp_path), run_name=label, progress=False,
                        eval_episodes=1, checkpoint_every=20, resume=resume or "")
        return open(os.path.join(train_off_policy("maddpg", maddpg, config, env, cfg, selfplay=selfplay),
                                 "summary.txt")).read()

    first = run("first")
    assert "cloned for 1 epochs" in first and "kept in the actors' loss (weight 1" in first
    resumed = run("resumed", os.path.join(tmp_path, "first", "checkpoints", "step_20.zip"))
    assert "collected again for the actors' loss (weight 1)" in resumed and "cloned for" not in resumed
    assert "critics learned alone" not in resumed  # past demo_critic_steps already


def _cartpole_ppo(seed=0, **kwargs):
    import gymnasium
    from stable_baselines3 import PPO

    return PPO("MlpPolicy", gymnasium.make("CartPole-v1"), seed=seed, device="cpu", verbose=0,
               policy_kwargs={"net_arch": [16]}, **kwargs)


def test_the_demonstration_gradient_is_the_weighted_likelihood_by_hand():
    """``zero_grad`` of the wrapped optimiser leaves the gradient of weight × the mean negative
    log-likelihood of one seeded minibatch, the logits composed here from the policy's layers; the
    rest is the optimiser's (learning-rate schedule, state), and a copy of the policy (a frozen
    self-play opponent) gets the plain optimiser."""
    import copy

    import torch

    policy = _cartpole_ppo().policy
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(300, 4)).astype(np.float32)
    actions = rng.integers(0, 2, size=300)
    inner = policy.optimizer
    wrapped = demonstrations.DemonstrationGradient.install(policy, obs, actions, 0.5, seed=7)
    assert policy.optimizer is wrapped and wrapped.optimizer is inner
    assert isinstance(copy.deepcopy(policy).optimizer, torch.optim.Adam)
    wrapped.zero_grad()
    got = [None if p.grad is None else p.grad.clone() for p in policy.parameters()]
    inner.zero_grad()
    index = torch.randint(300, (demonstrations.BATCH_SIZE,), generator=torch.Generator().manual_seed(7))
    x = torch.as_tensor(obs[index.numpy()])
    logits = policy.action_net(policy.mlp_extractor.forward_actor(policy.extract_features(x, policy.pi_features_extractor)))
    chosen = torch.log_softmax(logits, -1).gather(1, torch.as_tensor(actions[index.numpy()]).view(-1, 1))
    (-0.5 * chosen.mean()).backward()
    for g, p in zip(got, policy.parameters()):
        expected = torch.zeros_like(p) if p.grad is None else p.grad  # the value head has no part in it
        torch.testing.assert_close(g if g is not None else torch.zeros_like(p), expected)
    wrapped.param_groups[0]["lr"] = 0.125
    assert inner.param_groups[0]["lr"] == 0.125 and wrapped.state_dict() == inner.state_dict()
    assert demonstrations.DemonstrationGradient.install(policy, obs, actions, 1.0, seed=0).optimizer is inner  # once
    with pytest.raises(ValueError, match="weight"):
        demonstrations.DemonstrationGradient(inner, policy, obs, actions, 0.0, seed=0)


def test_ppo_with_kept_demonstrations_learns_them_beside_its_own_loss():
    """The same PPO run (seeded) with and without the demonstrations in its loss: with them, its
    policy takes the taught action on the demonstrations' states; every gradient step drew them."""
    import torch

    rng = np.random.default_rng(1)
    obs = rng.normal(scale=0.5, size=(400, 4)).astype(np.float32)
    actions = (obs[:, 2] > 0).astype(np.int64)  # a rule the task's own reward does not teach
    runs = {}
    for kept in (False, True):
        model = _cartpole_ppo(seed=3, n_steps=128, batch_size=64, n_epochs=4, learning_rate=3e-3)
        if kept:
            wrapped = demonstrations.DemonstrationGradient.install(model.policy, obs, actions, 2.0, seed=0)
            calls = []
            original = wrapped.demo_loss
            wrapped.demo_loss = lambda: calls.append(1) or original()
        model.learn(128 * 8)
        with torch.no_grad():
            _, log_prob, _ = model.policy.evaluate_actions(torch.as_tensor(obs), torch.as_tensor(actions))
        runs[kept] = float(log_prob.exp().mean())
    assert len(calls) == 8 * 4 * (128 // 64)  # rollouts × epochs × minibatches
    assert runs[True] > 0.65 and runs[True] > runs[False] + 0.15  # measured 0.71 and 0.52

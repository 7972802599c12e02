"""Soccer training aids: the kickoff curriculum's schedule, per-role policies in self-play."""

import os

import numpy as np
import pytest

from baselines.common import selfplay
from baselines.common.config import EnvConfig, RunConfig
from baselines.common.curriculum import KickoffCurriculum, from_config
from baselines.common.driver import RunDriver
from baselines.common.run import read_csv
from baselines.common.venvs import make_venv
from baselines.common.selfplay import SelfPlayConfig, TeamOpponents
from test_driver import _Nothing  # an idle learner's checkpointer

JITTER = 2.5  # the kickoff ball's jitter, metres (the env's documented placement)


def test_the_schedule_is_a_staircase_down_to_the_real_kickoff():
    curriculum = KickoffCurriculum(12.0, steps=800, stages=4)
    assert [curriculum.advance_at(s) for s in (0, 199, 200, 399, 400, 600, 799, 800, 10_000)] == \
        [12.0, 12.0, 9.0, 9.0, 6.0, 3.0, 3.0, 0.0, 0.0]
    assert curriculum.options(0) == {"ball_advance": 12.0} and curriculum.options(800) is None
    attack = KickoffCurriculum(12.0, steps=800, stages=4, striker=True)
    assert attack.options(200) == {"ball_advance": 9.0, "striker_advance": 9.0} and attack.options(800) is None
    assert from_config(SelfPlayConfig(curriculum_advance=6.0, curriculum_striker=True), "soccer_twos-v0").striker
    for bad in (dict(advance=14.0, steps=10), dict(advance=-1.0, steps=10), dict(advance=5.0, steps=0)):
        with pytest.raises(ValueError):
            KickoffCurriculum(**bad)
    assert from_config(SelfPlayConfig(), "soccer_twos-v0") is None
    with pytest.raises(ValueError, match="soccer"):
        from_config(SelfPlayConfig(curriculum_advance=5.0), "faulty_ant-v0")


@pytest.mark.parametrize("striker", [False, True])
def test_kickoffs_follow_the_schedule_through_automatic_resets(tmp_path, striker):
    """Every episode a copy starts (automatic resets included) places the ball by the stage in
    force when it starts: advance 10 m, then 5 m, then the centre; with ``striker=True`` blue's
    striker (kickoff x −4 ± 1 m) moves forward as far, else it stays."""
    env_cfg = EnvConfig(env_id="soccer_twos-v0", env_kwargs={"obs_type": "vector", "max_cycles": 10}, n_envs=2)
    run_cfg = RunConfig(runs_dir=str(tmp_path), progress=False, eval_episodes=1)
    venv = make_venv(env_cfg, monitor=False)
    driver = RunDriver("ppo", [env_cfg, run_cfg], env_cfg, run_cfg, venv, 300)
    driver.start(_Nothing())
    curriculum = KickoffCurriculum(10.0, steps=200, stages=2, striker=striker)
    curriculum.attach(driver)
    venv.reset()

    def physics(c):  # copy c's physics, whichever face make_venv chose
        return venv.get_attr("physics", indices=[c * venv.n_agents])[0]

    starts = [(0, physics(c).ball()[0]) for c in range(2)]
    strikers = [(0, physics(c).players()[0, 0]) for c in range(2)]
    rng = np.random.default_rng(0)
    while driver.env_step < 300:
        step_before = driver.env_step
        _, rewards, dones, infos = venv.step(rng.integers(0, 3, (venv.num_envs, 3)))
        for c in range(2):
            if "reset_info" in infos[c * venv.n_agents]:
                starts.append((step_before, physics(c).ball()[0]))
                strikers.append((step_before, physics(c).players()[0, 0]))
        driver.on_step(rewards, dones, infos)
    driver.finish()
    venv.close()
    assert len(starts) == 2 + 2 * 15  # 300 env steps: 150 of each of 2 copies, episodes of 10
    for step, x in starts:
        expected = 10.0 if step < 100 else 5.0 if step < 200 else 0.0
        assert expected - JITTER <= x <= expected + JITTER, (step, x)
    assert np.mean([x for s, x in starts if s >= 200]) == pytest.approx(0.0, abs=1.0)
    for step, x in strikers:
        expected = -4.0 + (0.0 if not striker else 10.0 if step < 100 else 5.0 if step < 200 else 0.0)
        assert expected - 1.0 <= x <= expected + 1.0, (step, x)


def test_team_opponents_route_each_role_to_its_policy(monkeypatch):
    """Rows come copy-major (striker, goalie per copy): policy 0 gets exactly the strikers."""
    seen = {}

    def fake(policy, observations):
        seen[policy] = observations.copy()
        return np.full((len(observations), 3), policy, dtype=np.int64)

    monkeypatch.setattr(selfplay, "policy_actions", fake)
    opponents = TeamOpponents([0, 1])
    rows = np.arange(6, dtype=np.float32)[:, None]  # 3 copies x (striker, goalie)
    actions = opponents(rows)
    np.testing.assert_array_equal(seen[0][:, 0], [0, 2, 4])
    np.testing.assert_array_equal(seen[1][:, 0], [1, 3, 5])
    np.testing.assert_array_equal(actions[:, 0], [0, 1, 0, 1, 0, 1])


@pytest.mark.parametrize("algo", ["ppo", "a2c"])
def test_per_role_self_play_trains_a_striker_and_a_goalie(tmp_path, algo):
    """``--mode independent`` with self-play: one model per role, each fed only its role's slots
    (the agent indicator says whose row it is), the pool snapshots both, the checkpoint is a team
    the tournament can field, and the curriculum's stage and the reward terms are logged."""
    import importlib
    import unittest.mock

    import pz_faultyrobots
    from baselines.policies import load_policy
    from baselines.tournament import make_team, play

    module = importlib.import_module(f"baselines.{algo}")
    env = EnvConfig(env_id="soccer_twos-v0", n_envs=2, agent_indicator=True,
                    env_kwargs={"max_cycles": 20, "obs_type": "vector", "shaping": ["ball_to_goal", "approach_ball"]})
    run_cfg = RunConfig(total_timesteps=192, mode="independent", runs_dir=str(tmp_path), progress=False,
                        eval_episodes=1)
    sp = SelfPlayConfig(self_play=True, save_steps=64, swap_steps=32, curriculum_advance=8.0, curriculum_steps=96,
                        curriculum_stages=2)
    config = module.PPOConfig(n_steps=16, batch_size=32, n_epochs=1) if algo == "ppo" else module.A2CConfig(n_steps=16)
    from stable_baselines3.common.policies import ActorCriticPolicy

    seen, acted = [], {}
    call, forward = TeamOpponents.__call__, ActorCriticPolicy.forward

    def spy(self, observations):
        seen.append(observations.copy())
        return call(self, observations)

    def spy_forward(self, obs, *args, **kwargs):  # the learners' rollouts: which rows each model acts on
        acted.setdefault(id(self), []).append(obs[:, -2:].numpy().copy())
        return forward(self, obs, *args, **kwargs)

    with unittest.mock.patch.object(TeamOpponents, "__call__", spy), \
            unittest.mock.patch.object(ActorCriticPolicy, "forward", spy_forward):
        run_dir = module.train(config, env, run_cfg, sp)
    assert len(acted) == 2  # two models, each acting only on its role's slots (striker, then goalie)
    roles = sorted(np.concatenate(rows)[0].argmax() for rows in acted.values())
    assert roles == [0, 1]
    for rows in acted.values():
        rows = np.concatenate(rows)
        np.testing.assert_array_equal(rows, np.eye(2)[[rows[0].argmax()] * len(rows)])
        assert len(rows) == 192  # one row per env step (of each copy)
    policy, meta = load_policy(os.path.join(run_dir, "checkpoints", "final.zip"))
    assert len(policy.models) == 2
    rows = np.concatenate(seen)  # purple's rows: striker then goalie, each with its own indicator
    np.testing.assert_array_equal(rows[0::2, -2:], np.eye(2)[[0] * (len(rows) // 2)])
    np.testing.assert_array_equal(rows[1::2, -2:], np.eye(2)[[1] * (len(rows) // 2)])
    summary = open(os.path.join(run_dir, "summary.txt")).read()
    assert "self-play: pool of" in summary and "Elo " in summary
    assert meta["configs"]["SelfPlayConfig"]["curriculum_advance"] == 8.0
    episodes = read_csv(os.path.join(run_dir, "episodes.csv"))
    assert any(float(r["reward_approach_ball"]) != 0.0 for r in episodes)
    # the tournament fields the team: one deterministic predict for both players
    game_env = pz_faultyrobots.make("soccer_twos-v0", max_cycles=20, obs_type="vector")
    game = play(game_env, make_team(os.path.join(run_dir, "checkpoints", "final.zip"), game_env, "blue"),
                make_team("random", game_env, "purple"), seed=0, names=("team", "random"))
    assert game.steps <= 20

"""Training runs of the SB3 baselines: run directory, CSV, checkpoints, resume, trainer faults, CLI."""

import json
import os

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines import a2c, maac, maddpg, mqf, ppo  # noqa: E402
from baselines.__main__ import main as cli  # noqa: E402
from baselines.common.config import EnvConfig, RunConfig  # noqa: E402
from baselines.common.run import EPISODE_COLUMNS, read_csv  # noqa: E402
from baselines.common.training import TrainerFault  # noqa: E402
from baselines.common.checkpoint import read_checkpoint
import pz_faultyrobots  # noqa: E402

ANT = dict(env_id="faulty_ant-v0", preset="PAPER_R2", env_kwargs={"partition": "4x2", "max_cycles": 50}, n_envs=2)


def counters_of(checkpoint):
    """The counters a checkpoint holds."""
    return read_checkpoint(checkpoint)["counters"]


def run(tmp_path, algo=ppo, algo_cfg=None, steps=600, **run_kwargs):
    algo_cfg = algo_cfg or (ppo.PPOConfig(n_steps=64, batch_size=128, n_epochs=2) if algo is ppo else a2c.A2CConfig())
    run_cfg = RunConfig(total_timesteps=steps, runs_dir=str(tmp_path), progress=False, eval_episodes=2, **run_kwargs)
    return algo.train(algo_cfg, EnvConfig(**ANT), run_cfg)


@pytest.mark.parametrize("algo", [ppo, a2c])
def test_run_directory_contents(tmp_path, algo):
    run_dir = run(tmp_path, algo)
    name = os.path.basename(run_dir)
    assert name.startswith(f"faulty_ant-v0__{algo.__name__.split('.')[-1]}__0__")
    files = set(os.listdir(run_dir))
    assert {"config.json", "episodes.csv", "evaluations.csv", "learning_curve.png", "summary.txt"} <= files
    assert any(f.startswith("events.out.tfevents") for f in files)
    assert set(os.listdir(os.path.join(run_dir, "checkpoints"))) == {"final.zip"}
    rows = read_csv(os.path.join(run_dir, "episodes.csv"))
    assert tuple(rows[0]) == EPISODE_COLUMNS
    # 2 copies x 50 steps per episode: an episode ends every 50 env steps (of both copies together).
    assert len(rows) == 600 // 50
    assert [int(r["env_step"]) for r in rows] == [100 * (k // 2 + 1) for k in range(12)]
    assert all(int(r["slot_step"]) == 4 * int(r["env_step"]) for r in rows)
    assert [int(r["episode"]) for r in rows] == list(range(1, len(rows) + 1))
    assert all(int(r["length"]) == 50 for r in rows)
    config = json.load(open(os.path.join(run_dir, "config.json")))
    assert config["RunConfig"]["total_timesteps"] == 600 and config["EnvConfig"]["preset"] == "PAPER_R2"
    evals = read_csv(os.path.join(run_dir, "evaluations.csv"))
    assert [e["condition"] for e in evals] == ["current"]


def test_runs_are_never_overwritten(tmp_path):
    first = run(tmp_path, steps=100, run_name="same")
    second = run(tmp_path, steps=100, run_name="same")
    assert first != second and os.path.basename(second) == "same_1"


def test_checkpoint_reloads_with_the_same_actions(tmp_path):
    from stable_baselines3 import PPO

    run_dir = run(tmp_path)
    model = PPO.load(os.path.join(run_dir, "checkpoints", "final.zip"), device="cpu")
    again = PPO.load(os.path.join(run_dir, "checkpoints", "final.zip"), device="cpu")
    obs = np.random.default_rng(0).normal(size=(16, model.observation_space.shape[0]))
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], again.predict(obs, deterministic=True)[0])


def test_trainer_fault_fires_at_the_global_episode(tmp_path):
    run_dir = run(tmp_path, steps=1000, trainer_faults=["episode=4:dead(leg_1)"], eval_faults=["none"])
    rows = read_csv(os.path.join(run_dir, "episodes.csv"))
    before = [r for r in rows if int(r["episode"]) <= 4]
    after = [r for r in rows if int(r["episode"]) > 4]
    assert before and after
    assert all(r["fault_active"] == "0" and r["trainer_faults"] == "" for r in before)
    assert all(r["fault_active"] == "1" and r["trainer_faults"] == "episode=4:dead(leg_1)" for r in after)
    evals = {e["condition"]: e for e in read_csv(os.path.join(run_dir, "evaluations.csv"))}
    assert set(evals) == {"current", "none"}
    assert "trainer faults fired: episode=4:dead(leg_1)" in open(os.path.join(run_dir, "summary.txt")).read()


def test_resume_continues_the_counters_and_keeps_fired_faults(tmp_path):
    first = run(tmp_path, steps=600, trainer_faults=["step=200:weak(leg_2, magnitude=0.5)"])
    counters = counters_of(os.path.join(first, "checkpoints", "final.zip"))
    assert counters["env_step"] == 640 and counters["episode"] == 12  # whole rollouts of 64 steps x 2 copies
    second = run(tmp_path, steps=400, resume=os.path.join(first, "checkpoints", "final.zip"),
                 trainer_faults=["step=200:weak(leg_2, magnitude=0.5)", "episode=14:dead(leg_3)"])
    rows = read_csv(os.path.join(second, "episodes.csv"))
    assert int(rows[0]["episode"]) == 13 and int(rows[0]["env_step"]) > counters["env_step"]
    assert rows[0]["trainer_faults"] == "step=200:weak(leg_2, magnitude=0.5)"
    assert rows[-1]["trainer_faults"] == "step=200:weak(leg_2, magnitude=0.5)|episode=14:dead(leg_3)"
    assert counters_of(os.path.join(second, "checkpoints", "final.zip"))["env_step"] >= 640 + 400


def test_trainer_fault_text_round_trips_and_validates():
    fault = TrainerFault.parse("episode=30000:dead(leg_1);weak(leg_2, magnitude=0.3)")
    assert fault.trigger == "episode" and fault.at == 30000 and len(fault.faults) == 2
    assert TrainerFault.parse(str(fault)) == fault
    for bad, message in [("dead(leg_1)", "expected"), ("hour=3:dead(leg_1)", "valid: episode, step"),
                         ("step=x:dead(leg_1)", "whole number"), ("step=5:", "at least one")]:
        with pytest.raises(ValueError, match=message):
            TrainerFault.parse(bad)


def test_cli_train_evaluate_plot(tmp_path, capsys):
    code = cli(["train", "--algo", "a2c", "--env-id", "soccer_twos-v0", "--env-kwargs", '{"max_cycles": 40}',
                "--n-envs", "1", "--total-timesteps", "100", "--runs-dir", str(tmp_path), "--no-progress",
                "--eval-episodes", "1", "--algo-n-steps", "8"])
    assert code == 0
    out = capsys.readouterr().out
    run_dir = out.split("run: ")[1].split("\n")[0]
    assert os.path.isdir(run_dir) and "soccer_twos-v0" in run_dir
    checkpoint = os.path.join(run_dir, "checkpoints", "final.zip")
    assert cli(["evaluate", checkpoint, "--episodes", "1", "--faults", "none",
                "--faults", "dead(blue_striker);dead(purple_striker)"]) == 0
    out = capsys.readouterr().out
    assert "[none] mean return" in out and "[dead(blue_striker);dead(purple_striker)] mean return" in out
    png = str(tmp_path / "curve.png")
    assert cli(["plot", run_dir, run_dir, "--out", png]) == 0
    assert os.path.getsize(png) > 5000


@pytest.mark.parametrize("algo", [ppo, a2c])
def test_independent_learners(tmp_path, algo):
    from stable_baselines3 import A2C, PPO

    from baselines.common.independent import Team

    run_dir = run(tmp_path, algo, steps=800, mode="independent", trainer_faults=["episode=4:dead(leg_2)"])
    rows = read_csv(os.path.join(run_dir, "episodes.csv"))
    # env steps, as in shared mode (each agent's model counts its copies' steps)
    assert len(rows) == 800 // 50 and int(rows[-1]["env_step"]) == 800
    assert all(r["fault_active"] == "1" for r in rows if int(r["episode"]) > 4)
    algo_cls = PPO if algo is ppo else A2C
    team = Team.load(algo_cls, os.path.join(run_dir, "checkpoints", "final.zip"))
    assert len(team.models) == 4
    weights = [next(m.policy.parameters()).detach().numpy().copy() for m in team.models]
    for i in range(4):
        for j in range(i + 1, 4):
            assert not np.allclose(weights[i], weights[j])  # four different learners
    # The team acts for every slot; each model for its own agent.
    obs = np.random.default_rng(1).normal(size=(8, team.models[0].observation_space.shape[0]))
    joint, _ = team.predict(obs, deterministic=True)
    own, _ = team.models[2].predict(obs[2::4], deterministic=True)
    np.testing.assert_array_equal(joint[2::4], own)
    # Resume continues every learner's counters.
    again = run(tmp_path, algo, steps=200, mode="independent", resume=os.path.join(run_dir, "checkpoints", "final.zip"))
    # whole rollouts of n_steps x 2 copies (PPO: 64, 800 -> 896 env steps; A2C: 5, exactly 800)
    rollout = 2 * (64 if algo is ppo else 5)
    first_steps = -(-800 // rollout) * rollout
    assert counters_of(os.path.join(run_dir, "checkpoints", "final.zip"))["env_step"] == first_steps
    assert counters_of(os.path.join(again, "checkpoints", "final.zip"))["env_step"] == \
        first_steps + -(-200 // rollout) * rollout
    assert cli(["evaluate", os.path.join(again, "checkpoints", "final.zip"), "--episodes", "1"]) == 0


def test_unknown_mode_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="valid: shared, independent"):
        run(tmp_path, steps=100, mode="centralised")


def test_opponent_pool_draws_and_window():
    from stable_baselines3 import PPO

    from baselines.common.selfplay import OpponentPool, SelfPlayConfig
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    venv = PettingZooVecEnv([lambda: __import__("pz_faultyrobots").make("soccer_twos-v0", obs_type="vector")])
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=8, device="cpu", seed=0)
    pool = OpponentPool(SelfPlayConfig(window=3, play_latest_ratio=0.0), seed=0)
    pool.attach(model)
    for _ in range(5):
        pool.snapshot()
    assert len(pool.snapshots) == 3  # only the latest `window` snapshots stay
    pool.draw()
    assert pool.current in (0, 1, 2)
    # A drawn snapshot acts with its own (frozen) weights, not the learner's.
    with __import__("torch").no_grad():
        for p in model.policy.parameters():
            p.add_(1.0)
    frozen = next(pool.frozen.parameters()).detach().numpy()
    assert not np.allclose(frozen, next(model.policy.parameters()).detach().numpy())
    always_latest = OpponentPool(SelfPlayConfig(play_latest_ratio=1.0), seed=0)
    always_latest.attach(model)
    always_latest.draw()
    assert always_latest.current is None
    with pytest.raises(ValueError, match="play_latest_ratio"):
        SelfPlayConfig(play_latest_ratio=1.5)


def test_the_random_team_as_a_drawn_opponent():
    """With ``random_ratio`` a draw may make the random team the opponent: uniform actions in the
    opponents' space from the pool's generator (restored on resume), and no rating change."""
    import gymnasium
    from stable_baselines3 import PPO

    from baselines.common.selfplay import RANDOM, OpponentPool, SelfPlayConfig
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    venv = PettingZooVecEnv([lambda: __import__("pz_faultyrobots").make("soccer_twos-v0", obs_type="vector")])
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=8, device="cpu", seed=0)
    space = gymnasium.spaces.MultiDiscrete([3, 3, 3])
    pool = OpponentPool(SelfPlayConfig(random_ratio=1.0, play_latest_ratio=0.0), seed=0, action_space=space)
    pool.attach(model)
    pool.draw()
    assert pool.current == RANDOM
    rows = np.zeros((3000, venv.observation_space.shape[0]), dtype=np.float32)
    actions = pool.act_batch(rows)
    assert actions.shape == (3000, 3) and all(space.contains(a) for a in actions[:50])
    for branch in range(3):  # uniform: each choice about a third of the time
        counts = np.bincount(actions[:, branch], minlength=3) / len(actions)
        assert np.all(np.abs(counts - 1 / 3) < 0.04)
    assert pool.record(1.0) == pool.elo == 1200.0  # not rated
    state = pool.state_dict()
    after = pool.act_batch(rows[:10])
    restored = OpponentPool(SelfPlayConfig(random_ratio=1.0, play_latest_ratio=0.0), seed=7, action_space=space)
    restored.attach(model)
    restored.load_state_dict(state)
    np.testing.assert_array_equal(restored.act_batch(rows[:10]), after)
    box = OpponentPool(SelfPlayConfig(random_ratio=1.0), seed=0, action_space=gymnasium.spaces.Box(-1, 1, (3,)))
    box.attach(model)
    box.draw()
    assert np.abs(box.act_batch(rows[:100])).max() <= 1.0 and box.act_batch(rows[:100]).std() > 0.4
    half = OpponentPool(SelfPlayConfig(random_ratio=0.5, play_latest_ratio=1.0), seed=0, action_space=space)
    half.attach(model)
    drawn = []
    for _ in range(400):
        half.draw()
        drawn.append(half.current)
    assert set(drawn) == {RANDOM, None} and 0.4 < drawn.count(RANDOM) / 400 < 0.6
    with pytest.raises(ValueError, match="random_ratio"):
        SelfPlayConfig(random_ratio=1.5)
    with pytest.raises(ValueError, match="action_space"):
        OpponentPool(SelfPlayConfig(random_ratio=0.5), seed=0)


def test_soccer_self_play_run(tmp_path):
    from baselines.common.selfplay import SelfPlayConfig

    env = EnvConfig(env_id="soccer_twos-v0", env_kwargs={"max_cycles": 30, "obs_type": "vector"}, n_envs=2)
    run_cfg = RunConfig(total_timesteps=600, runs_dir=str(tmp_path), progress=False, eval_episodes=1)
    selfplay = SelfPlayConfig(self_play=True, save_steps=300, swap_steps=200, window=2)
    run_dir = ppo.train(ppo.PPOConfig(n_steps=32, batch_size=64, n_epochs=1), env, run_cfg, selfplay)
    summary = open(os.path.join(run_dir, "summary.txt")).read()
    assert "self-play: pool of 2 snapshot(s) (window 2)" in summary
    draws = int(summary.split("snapshot(s) (window 2), ")[1].split(" ")[0])
    assert draws >= 5
    rows = read_csv(os.path.join(run_dir, "episodes.csv"))
    assert rows and all(1 <= int(r["length"]) <= 30 for r in rows)  # a goal or the 30-step limit


@pytest.mark.parametrize("team", ["random", "scripted"])
@pytest.mark.parametrize("algo, mode", [("ppo", "independent"), ("maddpg", "shared")])
def test_self_play_against_a_built_in_team_runs(tmp_path, algo, mode, team):
    """``random_ratio=1`` / ``scripted_ratio=1``: every draw after the first swap is that team, for
    SB3's per-role policies and for the package's own learners (the random team's actions come
    from the pool, batched; the scripted team acts in the copies, on worker processes too), and
    its games are logged as ``self_play/result_vs_<team>``, unrated."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from baselines.common.off_runner import train_off_policy
    from baselines.common.selfplay import SelfPlayConfig

    env = EnvConfig(env_id="soccer_twos-v0", env_kwargs={"max_cycles": 30, "obs_type": "vector"}, n_envs=2,
                    agent_indicator=algo == "ppo", processes=team == "scripted" and algo == "ppo")
    run_cfg = RunConfig(total_timesteps=400, runs_dir=str(tmp_path), progress=False, eval_episodes=1, mode=mode)
    selfplay = SelfPlayConfig(self_play=True, save_steps=200, swap_steps=60, window=2,
                              **{f"{team}_ratio": 1.0})
    if algo == "ppo":
        run_dir = ppo.train(ppo.PPOConfig(n_steps=32, batch_size=64, n_epochs=1), env, run_cfg, selfplay)
    else:
        from baselines import maddpg

        run_dir = train_off_policy("maddpg", maddpg, maddpg.MADDPGConfig(learning_starts=50, batch_size=32), env,
                                   run_cfg, selfplay=selfplay)
    summary = open(os.path.join(run_dir, "summary.txt")).read()
    assert "self-play: pool of" in summary and "Elo 1200.0" in summary
    assert json.load(open(os.path.join(run_dir, "config.json")))["SelfPlayConfig"][f"{team}_ratio"] == 1.0
    events = EventAccumulator(run_dir)
    events.Reload()
    games = read_csv(os.path.join(run_dir, "episodes.csv"))
    against = events.Scalars(f"self_play/result_vs_{team}")
    # every game that ended after the first draw (60 learner steps: 15 env steps of 2 copies x 2)
    assert 0 < len(against) == sum(int(r["env_step"]) > 30 for r in games)


@pytest.mark.parametrize("algo", ["maddpg", "mqf", "maac"])
def test_off_policy_algorithms_through_the_cli(tmp_path, capsys, algo):
    args = ["train", "--algo", algo, "--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2", "max_cycles": 25}',
            "--n-envs", "2", "--total-timesteps", "400", "--runs-dir", str(tmp_path), "--no-progress",
            "--eval-episodes", "1", "--algo-learning-starts", "50", "--algo-batch-size", "32",
            "--trainer-faults", "episode=4:dead(leg_3)"]
    if algo == "mqf":
        args += ["--algo-n-samples", "64"]
    if algo == "maac":  # one update per step of the 2 copies, as the others
        args += ["--algo-update-every", "2", "--algo-updates-per-step", "1", "--algo-critic-hidden", "16"]
    resume_args = list(args)
    args += ["--checkpoint-every", "200"]
    assert cli(args) == 0
    run_dir = capsys.readouterr().out.split("run: ")[1].split("\n")[0]
    rows = read_csv(os.path.join(run_dir, "episodes.csv"))
    assert len(rows) == 400 // 25  # 25-step episodes: one ends every 25 env steps (of both copies)
    assert all(r["fault_active"] == ("1" if int(r["episode"]) > 4 else "0") for r in rows)
    checkpoints = set(os.listdir(os.path.join(run_dir, "checkpoints")))
    assert {"final.zip", "step_200.zip"} <= checkpoints
    summary = open(os.path.join(run_dir, "summary.txt")).read()
    assert "gradient updates: 150" in summary  # 200 loop steps, learning from step 50
    final = os.path.join(run_dir, "checkpoints", "final.zip")
    assert cli(["evaluate", final, "--episodes", "1", "--faults", "dead(leg_1)"]) == 0
    assert "[dead(leg_1)] mean return" in capsys.readouterr().out
    # Resume: counters go on, the exploration schedule too.
    assert cli(resume_args + ["--resume", final]) == 0
    resumed = capsys.readouterr().out.split("run: ")[1].split("\n")[0]
    counters = counters_of(os.path.join(resumed, "checkpoints", "final.zip"))
    assert counters["env_step"] == 800 and counters["episode"] == 2 * len(rows)


@pytest.mark.parametrize("algo, action_type", [("maddpg", "discrete"), ("mqf", "continuous"), ("maac", "discrete"),
                                               ("maac", "continuous")])
def test_off_policy_algorithms_on_soccer_through_the_cli(tmp_path, capsys, algo, action_type):
    """Both envs: the off-policy learners train all four soccer players, with a player's drive
    dying by a trainer fault, and evaluate and checkpoint as on the ant."""
    kwargs = json.dumps({"obs_type": "vector", "action_type": action_type, "max_cycles": 20})
    args = ["train", "--algo", algo, "--env-id", "soccer_twos-v0", "--env-kwargs", kwargs, "--n-envs", "2",
            "--total-timesteps", "160", "--runs-dir", str(tmp_path), "--no-progress", "--eval-episodes", "1",
            "--algo-learning-starts", "20", "--algo-batch-size", "16",
            "--trainer-faults", "episode=2:dead(blue_striker)"]
    if algo == "mqf":
        args += ["--algo-n-samples", "32"]
    if algo == "maac":
        args += ["--algo-update-every", "2", "--algo-updates-per-step", "1", "--algo-critic-hidden", "16"]
    assert cli(args) == 0
    run_dir = capsys.readouterr().out.split("run: ")[1].split("\n")[0]
    rows = read_csv(os.path.join(run_dir, "episodes.csv"))
    assert len(rows) == 160 // 20  # 20-step games (or shorter: a goal), 2 copies
    assert all(r["fault_active"] == ("1" if int(r["episode"]) > 2 else "0") for r in rows)
    summary = open(os.path.join(run_dir, "summary.txt")).read()
    assert "gradient updates: 60" in summary  # 80 loop steps, learning from step 20
    final = os.path.join(run_dir, "checkpoints", "final.zip")
    learner = {"maddpg": maddpg, "mqf": mqf, "maac": maac}[algo].load_learner(final)
    assert learner.n_agents == 4
    if algo == "maddpg":  # critics on the soccer state: positions and velocities of everything
        assert learner.state_dim == pz_faultyrobots.make("soccer_twos-v0").state_space.shape[0]


def test_resume_with_new_faults_for_transfer(tmp_path):
    first = run(tmp_path, steps=200)
    env = EnvConfig(**{**ANT, "faults": ["dead(leg_4)"]})  # the adjacent leg breaks in the new run
    run_cfg = RunConfig(total_timesteps=200, runs_dir=str(tmp_path), progress=False, eval_episodes=1,
                        resume=os.path.join(first, "checkpoints", "final.zip"))
    second = ppo.train(ppo.PPOConfig(n_steps=64, batch_size=128, n_epochs=2), env, run_cfg)
    rows = read_csv(os.path.join(second, "episodes.csv"))
    assert rows and all(r["fault_active"] == "1" for r in rows)
    assert int(rows[0]["episode"]) == 5  # the first run finished 4 episodes
    config = json.load(open(os.path.join(second, "config.json")))
    assert config["EnvConfig"]["faults"] == ["dead(leg_4)"] and config["resumed_counters"]["episode"] == 4

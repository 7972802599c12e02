"""The run driver: exact resume, the config in force on resume, replay buffers in checkpoints,
fired trainer faults, logs (CSV, TensorBoard, summary), soccer's team statistics, evaluation."""

import json
import os
import signal

import gymnasium
import numpy as np
import pytest
from pettingzoo import ParallelEnv

pytest.importorskip("stable_baselines3")

from baselines import happo, hatrpo, maac, maddpg, mappo, mqf  # noqa: E402
from baselines.__main__ import main as cli  # noqa: E402
from baselines.common.config import EnvConfig, RunConfig  # noqa: E402
from baselines.common.driver import Checkpointer, RunDriver  # noqa: E402
from baselines.common.run import read_csv  # noqa: E402
from baselines.common.venvs import make_venv  # noqa: E402
from baselines.common.training import evaluate, parse_conditions  # noqa: E402
from baselines.common.checkpoint import read_checkpoint

ANT = ["--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2", "max_cycles": 25}', "--n-envs", "2"]
ALGO_ARGS = {
    "ppo": ["--algo-n-steps", "25", "--algo-batch-size", "50", "--algo-n-epochs", "2"],
    "maddpg": ["--algo-learning-starts", "30", "--algo-batch-size", "32"],
    "mqf": ["--algo-learning-starts", "30", "--algo-batch-size", "32", "--algo-n-samples", "64"],
    "maac": ["--algo-learning-starts", "30", "--algo-batch-size", "32", "--algo-update-every", "4",
             "--algo-updates-per-step", "1", "--algo-hidden", "16", "--algo-critic-hidden", "16"],
    # rollouts of 30 steps of each copy: the checkpoint at 200 env steps falls inside the fourth
    "mappo": ["--algo-n-steps", "30", "--algo-hidden", "16,16"],
    "happo": ["--algo-n-steps", "30", "--algo-hidden", "16,16"],
    "hatrpo": ["--algo-n-steps", "30", "--algo-hidden", "16,16"],
}
MODULES = {"maddpg": maddpg, "mqf": mqf, "maac": maac, "mappo": mappo, "happo": happo, "hatrpo": hatrpo}


def counters_of(checkpoint):
    """The counters a checkpoint holds."""
    return read_checkpoint(checkpoint)["counters"]


def train(capsys, *args) -> str:
    assert cli(["train", "--no-progress", "--eval-episodes", "1", *args]) == 0
    return capsys.readouterr().out.split("run: ")[1].split("\n")[0]


def episodes(run_dir):
    return [(int(r["env_step"]), float(r["return"]), r["trainer_faults"])
            for r in read_csv(os.path.join(run_dir, "episodes.csv"))]


def final(run_dir):
    return os.path.join(run_dir, "checkpoints", "final.zip")


@pytest.mark.parametrize("algo", ["ppo", "maddpg", "mqf", "maac", "mappo", "happo", "hatrpo"])
def test_a_resumed_run_continues_exactly_as_the_uninterrupted_run(tmp_path, capsys, algo):
    """400 env steps in one go, or 200 and then 200 more from the checkpoint: the same episodes,
    returns and trainer faults (a fault pending at the resume fires at the same step)."""
    common = ["--algo", algo, *ANT, *ALGO_ARGS[algo], "--trainer-faults", "step=250:weak(leg_2, magnitude=0.5)"]
    whole = train(capsys, *common, "--total-timesteps", "400", "--runs-dir", str(tmp_path / "whole"))
    first = train(capsys, *common, "--total-timesteps", "200", "--runs-dir", str(tmp_path / "first"))
    # Only --resume and the length: every other option comes from the resumed run's config.
    second = train(capsys, "--algo", algo, "--resume", final(first), "--total-timesteps", "200",
                   "--runs-dir", str(tmp_path / "second"))
    assert len(episodes(whole)) == 16
    assert episodes(first) + episodes(second) == episodes(whole)
    assert episodes(whole)[-1][2] == "step=250:weak(leg_2, magnitude=0.5)"
    config = json.load(open(os.path.join(second, "config.json")))
    assert config["EnvConfig"]["env_kwargs"] == {"partition": "4x2", "max_cycles": 25}
    assert config["RunConfig"]["trainer_faults"] == ["step=250:weak(leg_2, magnitude=0.5)"]
    assert_same_weights(algo, final(whole), final(second))


def assert_same_weights(algo, a, b):
    import torch

    if algo == "ppo":
        from stable_baselines3 import PPO

        from baselines.common.independent import Team, is_team_checkpoint

        if is_team_checkpoint(a):
            pairs = [(p, q) for x, y in zip(Team.load(PPO, a).models, Team.load(PPO, b).models)
                     for p, q in zip(x.policy.parameters(), y.policy.parameters())]
        else:
            pairs = zip(PPO.load(a).policy.parameters(), PPO.load(b).policy.parameters())
    else:
        module = MODULES[algo]
        x, y = module.load_learner(a), module.load_learner(b)
        pairs = [(p, q) for name in x.STATE if not name.endswith("opt") and name != "optimizer"
                 for p, q in zip([*getattr(x, name).parameters(), *getattr(x, name).buffers()],
                                 [*getattr(y, name).parameters(), *getattr(y, name).buffers()])]
    assert all(torch.equal(p, q) for p, q in pairs)


SELF_PLAY_ARGS = {"ppo": ["--algo-n-steps", "20", "--algo-batch-size", "40"],
                  "maac": ["--algo-learning-starts", "10", "--algo-batch-size", "16", "--algo-update-every", "4",
                           "--algo-updates-per-step", "1", "--algo-hidden", "16", "--algo-critic-hidden", "16"],
                  "happo": ["--algo-n-steps", "15", "--algo-hidden", "16,16"]}


@pytest.mark.parametrize("algo, extra", [("ppo", []), ("maac", []), ("happo", []),
                                         ("ppo", ["--mode", "independent"]),
                                         ("ppo", ["--curriculum-advance", "8", "--curriculum-steps", "120"])],
                         ids=["ppo", "maac", "happo", "ppo-roles", "ppo-curriculum"])
def test_a_resumed_self_play_run_continues_exactly(tmp_path, capsys, algo, extra):
    """The opponent pool (snapshots, drawn opponent, its stream) resumes with the learner, for SB3
    learners (one shared model, or per-role models with a kickoff curriculum) and for the
    package's own learners (whose actors the opponents play)."""
    common = ["--algo", algo, "--env-id", "soccer_twos-v0", "--env-kwargs", '{"obs_type": "vector", "max_cycles": 20}',
              "--n-envs", "2", "--self-play", "--save-steps", "40", "--swap-steps", "20", *SELF_PLAY_ARGS[algo], *extra]
    whole = train(capsys, *common, "--total-timesteps", "160", "--runs-dir", str(tmp_path / "whole"))
    first = train(capsys, *common, "--total-timesteps", "80", "--runs-dir", str(tmp_path / "first"))
    second = train(capsys, "--algo", algo, "--resume", final(first), "--total-timesteps", "80",
                   "--runs-dir", str(tmp_path / "second"))
    assert episodes(first) + episodes(second) == episodes(whole)
    assert_same_weights(algo, final(whole), final(second))
    summary = open(os.path.join(whole, "summary.txt")).read()
    assert "self-play: pool of 9 snapshot(s) (window 10), 16 opponent draw(s)" in summary  # 320 blue slot steps
    elo = [open(os.path.join(r, "summary.txt")).read().split("Elo ")[1].split()[0] for r in (whole, second)]
    assert elo[0] == elo[1]  # the ratings resume with the pool


def test_self_play_needs_an_actor(tmp_path, capsys):
    from baselines.common.off_runner import train_off_policy
    from baselines.common.selfplay import SelfPlayConfig

    with pytest.raises(ValueError, match="self-play plays snapshots of the learner's actors: mqf has none"):
        train_off_policy("mqf", mqf, mqf.MQFConfig(), EnvConfig(env_id="soccer_twos-v0"),
                         RunConfig(runs_dir=str(tmp_path)), selfplay=SelfPlayConfig(self_play=True))
    # the command line checks the configs against the env first: MQF cannot act in soccer at all
    code = cli(["train", "--algo", "mqf", "--env-id", "soccer_twos-v0", "--self-play", "--runs-dir", str(tmp_path)])
    assert code == 2 and "MQF is for Box actions" in capsys.readouterr().err
    assert not os.listdir(tmp_path)


def test_off_policy_checkpoints_hold_the_replay_buffer(tmp_path, capsys):
    run_dir = train(capsys, "--algo", "maddpg", *ANT, *ALGO_ARGS["maddpg"], "--total-timesteps", "100",
                    "--runs-dir", str(tmp_path))
    learner = maddpg.load_learner(final(run_dir))
    assert len(learner.buffer) == 100  # 50 steps of 2 copies: one joint transition per copy and step
    again = maddpg.load_learner(final(run_dir))
    np.testing.assert_array_equal(learner.buffer.obs[:100], again.buffer.obs[:100])
    assert learner.buffer.obs[:100].any() and not learner.buffer.obs[100:].any()


def test_without_the_buffer_a_resumed_run_refills_it_with_random_steps(tmp_path, capsys):
    first = train(capsys, "--algo", "mqf", *ANT, *ALGO_ARGS["mqf"], "--total-timesteps", "100", "--no-save-buffer",
                  "--runs-dir", str(tmp_path))
    assert len(mqf.load_learner(final(first)).buffer) == 0
    second = train(capsys, "--algo", "mqf", "--resume", final(first), "--total-timesteps", "100", "--save-buffer",
                   "--runs-dir", str(tmp_path))
    summary = open(os.path.join(second, "summary.txt")).read()
    # 50 loop steps per run: 20 updates in the first (from step 30), 20 more after 30 random steps.
    assert "gradient updates: 40" in summary and "refilled with 30 steps of random actions" in summary
    assert len(mqf.load_learner(final(second)).buffer) == 100


def test_options_given_on_resume_apply_and_network_shapes_are_refused(tmp_path, capsys):
    first = train(capsys, "--algo", "maddpg", *ANT, *ALGO_ARGS["maddpg"], "--total-timesteps", "60",
                  "--runs-dir", str(tmp_path))
    second = train(capsys, "--algo", "maddpg", "--resume", final(first), "--total-timesteps", "60",
                   "--algo-critic-lr", "0.0003", "--algo-batch-size", "16", "--runs-dir", str(tmp_path))
    config = json.load(open(os.path.join(second, "config.json")))["MADDPGConfig"]
    assert config["critic_lr"] == 0.0003 and config["batch_size"] == 16 and config["learning_starts"] == 30
    learner = maddpg.load_learner(final(second))
    assert learner.config.critic_lr == 0.0003 and learner.critic_opt.param_groups[0]["lr"] == 0.0003
    assert cli(["train", "--algo", "maddpg", "--resume", final(first), "--algo-hidden", "32,32",
                "--runs-dir", str(tmp_path), "--no-progress"]) == 2
    assert "cannot resume with a different hidden ('64,64' in the checkpoint's run, '32,32' given)" in \
        capsys.readouterr().err


def test_fired_trainer_faults_stay_in_force_on_resume_unless_repaired(tmp_path, capsys):
    first = train(capsys, "--algo", "ppo", *ANT, *ALGO_ARGS["ppo"], "--total-timesteps", "100",
                  "--trainer-faults", "step=50:dead(leg_1)", "--runs-dir", str(tmp_path))
    assert read_csv(os.path.join(first, "trainer_faults.csv")) == [
        {"env_step": "50", "episode": "2", "fault": "step=50:dead(leg_1)"}]
    # Transfer: another leg breaks; the first one stays broken without repeating it.
    kept = train(capsys, "--algo", "ppo", "--resume", final(first), "--faults", "dead(leg_4)",
                 "--total-timesteps", "50", "--runs-dir", str(tmp_path))
    rows = read_csv(os.path.join(kept, "episodes.csv"))
    assert rows and all(r["trainer_faults"] == "step=50:dead(leg_1)" and r["fault_active"] == "1" for r in rows)
    assert "carried over from" in open(os.path.join(kept, "summary.txt")).read()
    repaired = train(capsys, "--algo", "ppo", "--resume", final(first), "--no-keep-fired-faults",
                     "--total-timesteps", "50", "--runs-dir", str(tmp_path))
    rows = read_csv(os.path.join(repaired, "episodes.csv"))
    assert rows and all(r["trainer_faults"] == "" and r["fault_active"] == "0" for r in rows)


def scalars(run_dir):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(run_dir)
    events.Reload()
    return {tag: [(e.step, e.value) for e in events.Scalars(tag)] for tag in events.Tags()["scalars"]}


@pytest.mark.parametrize("algo", ["ppo", "maddpg"])
def test_every_learner_logs_every_episode_and_its_losses_against_env_steps(tmp_path, capsys, algo):
    run_dir = train(capsys, "--algo", algo, *ANT, *ALGO_ARGS[algo], "--total-timesteps", "1100",
                    "--runs-dir", str(tmp_path))
    rows = read_csv(os.path.join(run_dir, "episodes.csv"))
    logged = scalars(run_dir)
    returns = logged["charts/episodic_return"]
    assert len(returns) == len(rows) == 44  # one point per finished episode, not one per log write
    assert [s for s, _ in returns] == [int(r["env_step"]) for r in rows]
    np.testing.assert_allclose([v for _, v in returns], [float(r["return"]) for r in rows], rtol=1e-6)
    losses = [t for t in logged if t.startswith("train/")]
    assert losses and all(logged[t] for t in losses)
    assert max(s for t in losses for s, _ in logged[t]) <= 1100 + 50  # env steps, not slot steps
    assert "eval/current/mean_return" in logged


def test_a_run_without_a_finished_episode_still_writes_its_summary(tmp_path, capsys):
    run_dir = train(capsys, "--algo", "ppo", *ANT, "--algo-n-steps", "5", "--algo-batch-size", "10",
                    "--total-timesteps", "20", "--runs-dir", str(tmp_path))
    summary = open(os.path.join(run_dir, "summary.txt")).read()
    assert "episodes: 0" in summary and "learning curve: none" in summary
    assert read_csv(os.path.join(run_dir, "episodes.csv")) == []


def test_the_planned_steps_are_the_steps_the_run_takes(tmp_path, capsys):
    """The progress bar's total: PPO collects whole rollouts (here 25 steps x 2 copies)."""
    run_dir = train(capsys, "--algo", "ppo", *ANT, *ALGO_ARGS["ppo"], "--total-timesteps", "120",
                    "--runs-dir", str(tmp_path))
    counters = counters_of(os.path.join(run_dir, "checkpoints", "final.zip"))
    assert counters["env_step"] == 150 and counters["slot_step"] == 600


class _Nothing(Checkpointer):
    def save(self, path):
        open(path, "w").close()

    @property
    def policy(self):
        class Idle:
            def predict(self, obs, deterministic=True):
                return np.zeros((len(obs), 3), dtype=np.int64), None
        return Idle()


def test_soccer_episodes_log_team_returns_roles_goals_and_the_result(tmp_path):
    """The role rewards cancel in a mean over the players; the log keeps what they say."""
    env_cfg = EnvConfig(env_id="soccer_twos-v0", env_kwargs={"obs_type": "vector", "max_cycles": 5}, n_envs=1)
    run_cfg = RunConfig(runs_dir=str(tmp_path), progress=False, eval_episodes=1)
    venv = make_venv(env_cfg, monitor=False)
    driver = RunDriver("ppo", [env_cfg, run_cfg], env_cfg, run_cfg, venv, 3)
    driver.start(_Nothing())
    agents = venv.layout.agents  # blue_striker, blue_goalie, purple_striker, purple_goalie
    assert agents[:2] == ["blue_striker", "blue_goalie"]
    step = np.array([-0.001, 0.001, -0.001, 0.001], dtype=np.float32)
    for t in range(3):
        rewards = step + (np.array([1.0, 0.1, -0.1, -1.0], dtype=np.float32) if t == 2 else 0.0)  # blue scores
        infos = [{"score_own": 0.0, "score_opponent": 0.0} for _ in agents]
        if t == 2:
            infos = [{"score_own": own, "score_opponent": opp, "reset_info": {}}
                     for own, opp in ((1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, 1.0))]
        for k, info in enumerate(infos):  # shaping terms: 0.01 * (t + 1) for the strikers, 0.5 for purple's goalie
            info["reward_ball_to_goal"] = 0.01 * (t + 1) if k in (0, 2) else 0.5 * (k == 3)
        driver.on_step(rewards, np.full(4, t == 2), infos)
    driver.finish()
    venv.close()
    (row,) = read_csv(os.path.join(driver.run_dir, "episodes.csv"))
    assert float(row["return_striker"]) == pytest.approx(1.0 - 3 * 0.001)
    assert float(row["return_goalie"]) == pytest.approx(0.1 + 3 * 0.001)
    assert float(row["return"]) == pytest.approx((1.0 + 0.1) / 2)  # blue's players
    assert float(row["return_purple"]) == pytest.approx((-0.1 - 1.0) / 2)
    assert (row["goals_for"], row["goals_against"], row["result"], row["length"]) == ("1.0", "0.0", "1", "3")
    # each term: summed over the episode, averaged over blue's two players; absent terms are 0
    assert float(row["reward_ball_to_goal"]) == pytest.approx((0.01 + 0.02 + 0.03) / 2)
    assert float(row["reward_face_ball"]) == 0.0
    (evaluation,) = read_csv(os.path.join(driver.run_dir, "evaluations.csv"))
    assert evaluation["win_rate"] == "0.0"  # the idle policy never scores in its evaluation game


class EarlyLeaver(ParallelEnv):
    """agent_0 is done after 2 steps, agent_1 after 5; both get reward 1 per step they act."""

    metadata = {"name": "early_leaver_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self):
        self.possible_agents = ["agent_0", "agent_1"]
        self.agents = []
        self.render_mode = None

    def observation_space(self, agent):
        return gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def action_space(self, agent):
        return gymnasium.spaces.Box(0.0, 2.0, (1,), dtype=np.float32)

    def reset(self, seed=None, options=None):
        self.agents, self.t = self.possible_agents[:], 0
        return {a: np.zeros(1, dtype=np.float32) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        self.last_actions = actions
        ends = {"agent_0": self.t >= 2, "agent_1": self.t >= 5}
        agents = self.agents
        self.agents = [a for a in agents if not ends[a]]
        return ({a: np.zeros(1, dtype=np.float32) for a in agents}, dict.fromkeys(agents, 1.0),
                {a: ends[a] for a in agents}, dict.fromkeys(agents, False), {a: {} for a in agents})


def test_evaluation_ends_episodes_whose_agents_leave_at_different_times():
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    class Zero:
        def predict(self, obs, deterministic=True):
            return np.zeros((len(obs), 1), dtype=np.float32), None

    def alarm(signum, frame):
        raise TimeoutError("evaluate() never ended an episode")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(20)
    try:
        (result,) = evaluate(Zero(), lambda f: PettingZooVecEnv([EarlyLeaver] * 2), [("none", ())], 3, seed=0)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert result["episodes"] == 3 and result["mean_return"] == pytest.approx((2 + 5) / 2)


def test_learner_policies_act_in_the_envs_box_as_in_training():
    """Evaluation's actions are rescaled to the env's box like the training loop's."""
    from baselines.common.off_runner import LearnerPolicy
    from pz_faultyrobots.wrappers.sb3 import PettingZooVecEnv

    venv = PettingZooVecEnv([EarlyLeaver])
    learner = maddpg.make_learner(maddpg.MADDPGConfig(), venv, seed=0)
    obs = np.random.default_rng(0).uniform(-1, 1, (6, 1)).astype(np.float32)
    actions, _ = LearnerPolicy(learner).predict(obs)
    raw = learner.act(obs.reshape(3, 2, 1), noise=0.0).reshape(6, 1)
    np.testing.assert_allclose(actions, raw + 1.0, rtol=1e-6)  # [-1, 1] -> [0, 2]
    assert (actions >= 0).all() and (actions <= 2).all()


def test_mqf_evaluation_of_a_condition_does_not_depend_on_what_came_before(tmp_path, capsys):
    run_dir = train(capsys, "--algo", "mqf", *ANT, *ALGO_ARGS["mqf"], "--total-timesteps", "100",
                    "--runs-dir", str(tmp_path))
    assert cli(["evaluate", final(run_dir), "--episodes", "1", "--faults", "dead(leg_1)", "--faults", "none",
                "--faults", "dead(leg_1)"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == lines[2] and lines[0] != lines[1]
    # ... and evaluating leaves the learner's training streams where they were
    from baselines.common.off_runner import LearnerPolicy

    learner = mqf.load_learner(final(run_dir))
    before = learner.get_state()
    make = lambda f: make_venv(EnvConfig(preset="PAPER_R2", env_kwargs={"partition": "4x2", "max_cycles": 25}),  # noqa: E731
                               f, n_envs=1, monitor=False)
    evaluate(LearnerPolicy(learner), make, parse_conditions(["none"]), 1, seed=3)
    assert learner.get_state()["rng"] == before["rng"]
    assert (learner.get_state()["generator"] == before["generator"]).all()


def test_training_flushes_denormal_floats(tmp_path, capsys):
    """Denormals (below 1.2e-38) cost several times normal floats on x86: runs flush them."""
    import torch

    torch.set_flush_denormal(False)
    tiny = torch.tensor([1e-39], dtype=torch.float32)
    assert (tiny * 1.0).item() != 0.0
    train(capsys, "--algo", "maddpg", *ANT, *ALGO_ARGS["maddpg"], "--total-timesteps", "40", "--runs-dir", str(tmp_path))
    assert (tiny * 1.0).item() == 0.0


def test_independent_models_resume_exactly(tmp_path, capsys):
    """One model per agent, in threads that take turns: SB3 draws from the global generators, so
    only a fixed order makes runs reproducible and a resumed run equal the uninterrupted one."""
    common = ["--algo", "ppo", *ANT, *ALGO_ARGS["ppo"], "--mode", "independent"]
    whole = train(capsys, *common, "--total-timesteps", "400", "--runs-dir", str(tmp_path / "whole"))
    again = train(capsys, *common, "--total-timesteps", "400", "--runs-dir", str(tmp_path / "again"))
    first = train(capsys, *common, "--total-timesteps", "200", "--runs-dir", str(tmp_path / "first"))
    second = train(capsys, "--algo", "ppo", "--resume", final(first), "--total-timesteps", "200",
                   "--runs-dir", str(tmp_path / "second"))
    assert episodes(whole) == episodes(again)
    assert episodes(first) + episodes(second) == episodes(whole)
    assert_same_weights("ppo", final(whole), final(again))
    assert_same_weights("ppo", final(whole), final(second))

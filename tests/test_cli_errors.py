"""Every foreseeable user mistake on the command line is one line on stderr and exit code 2,
refused before any work starts, with nothing left behind in the working directory.

:data:`ROWS` is the table of wrong invocations: the arguments, and what the one line must
mention (every listed piece, case-insensitive). Each row runs in a fresh working directory that
holds the :func:`fixtures` below (a plain file, an empty directory, a file named like a
checkpoint that is none, a finished-looking run directory); the shipped ``pretrained:`` policies
stand in for checkpoints. Most rows run in-process through ``baselines.__main__.main``; a few
run the real console command as a subprocess (:data:`CONSOLE_ROWS`, and a dead env worker).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

pytest.importorskip("stable_baselines3")

ANT = "pretrained:mappo-ant-4x2"  # a faulty ant 4x2 policy (MAPPO)
SOCCER = "pretrained:ppo-soccer-team"  # a soccer twos team (per-role PPO)
BIG = "1000000000000"  # 10**12
HUGE_NET = "100000000,100000000"

#: (arguments, what the error line mentions)
ROWS: list[tuple[list[str], tuple[str, ...]]] = [
    # -- the command line itself --------------------------------------------------------------
    ([], ("required",)),
    (["bogus"], ("invalid choice",)),
    (["train", "--bogus"], ("unrecognized arguments",)),
    (["train", "--algo", "dqn"], ("unknown --algo 'dqn'", "valid")),
    (["train", "--algo=dqn"], ("unknown --algo 'dqn'",)),
    (["train", "--total-timesteps", "many"], ("--total-timesteps expects a whole number",)),
    (["train", "--total-timesteps", "1e6"], ("--total-timesteps expects a whole number",)),
    (["train", "--total-timesteps", "0"], ("total_timesteps must be >= 1",)),
    (["train", "--seed", "-1"], ("seed must be",)),
    (["train", "--seed", "99999999999"], ("seed must be",)),
    (["train", "--n-envs", "0"], ("n_envs must be",)),
    (["train", "--n-envs", "100000"], ("n_envs must be",)),
    (["train", "--mode", "central"], ("valid: shared, independent",)),
    (["train", "--env-id", "nope-v0"], ("nope-v0",)),
    (["train", "--env-kwargs", "{bad"], ("--env-kwargs expects a JSON object",)),
    (["train", "--env-kwargs", "[1]"], ("--env-kwargs expects a JSON object",)),
    (["train", "--env-kwargs", '{"partition": "5x5"}'], ("5x5", "valid partitions")),
    (["train", "--env-kwargs", '{"bogus_option": 1}'], ("bogus_option",)),
    (["train", "--preset", "PAPER_R9"], ("Unknown preset 'PAPER_R9'",)),
    (["train", "--env-id", "soccer_twos-v0", "--preset", "PAPER_R2"], ("faulty ant reward setting",)),
    (["train", "--device", "tpu"], ("Unknown device 'tpu'",)),
    (["train", "--device", "cuda:x"], ("cuda:x",)),
    (["train", "--device", "cuda:99"], ("cuda:99",)),
    (["train", "--torch-threads", "-1"], ("torch_threads must be in [0, 1024]",)),
    (["train", "--torch-threads", "100000"], ("torch_threads must be in [0, 1024]",)),
    (["train", "--eval-episodes", "0"], ("eval_episodes must be >= 1",)),
    (["train", "--eval-every", "-5"], ("eval_every must be >= 0",)),
    (["train", "--checkpoint-every", "-1"], ("checkpoint_every must be >= 0",)),
    (["train", "--run-name", "../x"], ("run_name must be one plain directory name",)),
    (["train", "--run-name", ".hidden"], ("run_name must be one plain directory name",)),
    (["train", "--run-name", "a/b"], ("run_name must be one plain directory name",)),
    # -- where a run goes, what it resumes ------------------------------------------------------
    (["train", "--runs-dir", "file.txt"], ("runs_dir", "file.txt", "not a directory")),
    (["train", "--runs-dir", "file.txt/sub"], ("runs_dir", "file.txt", "not a directory")),
    (["train", "--runs-dir", ""], ("runs_dir",)),
    (["train", "--resume", "missing.zip"], ("missing.zip", "does not exist")),
    (["train", "--resume", "empty"], ("empty",)),
    (["train", "--resume", "file.txt"], ("file.txt",)),
    (["train", "--resume", "notzip.zip"], ("notzip.zip",)),
    # -- trainer faults, resolved against the env ------------------------------------------------
    (["train", "--trainer-faults", "step=1500:dead(leg_9)"], ("leg_9", "valid targets", "leg_1")),
    (["train", "--trainer-faults", "episode=3:dead(agent_7)"], ("agent_7", "valid targets")),
    (["train", "--trainer-faults", "step=10:weak(leg_1|leg_9)"], ("leg_9", "valid targets")),
    (["train", "--trainer-faults", "step=10:dead(leg_1);dead(hip_9)"], ("hip_9", "valid targets")),
    (["train", "--env-kwargs", '{"partition": "2x4"}', "--trainer-faults", "step=10:dead(agent_3)"],
     ("agent_3", "valid targets", "agent_1")),
    (["train", "--algo", "maddpg", "--trainer-faults", "step=10:sensor_noise(leg_7)"], ("leg_7", "valid targets")),
    (["train", "--algo", "ppo", "--env-id", "soccer_twos-v0", "--trainer-faults", "step=10:dead(leg_1)"],
     ("leg_1", "valid targets", "blue_striker")),
    (["train", "--trainer-faults", "hour=3:dead(leg_1)"], ("valid: episode, step",)),
    (["train", "--trainer-faults", "step=-1:dead(leg_1)"], ("must be >= 0",)),
    (["train", "--trainer-faults", "step=x:dead(leg_1)"], ("not a whole number",)),
    (["train", "--trainer-faults", "dead(leg_1)"], ("Cannot parse trainer fault",)),
    (["train", "--trainer-faults", "step=10:"], ("at least one fault",)),
    (["train", "--trainer-faults", "step=10:broken(leg_1)"], ("broken",)),
    (["train", "--trainer-faults", "step=10:weak(leg_1, magnitude=2)"], ("magnitude",)),
    (["train", "--trainer-faults", "step=10:delay(leg_1, magnitude=5000)"], ("delay",)),
    # -- evaluation conditions and the env's own faults ------------------------------------------
    (["train", "--eval-faults", "dead(leg_9)"], ("leg_9", "valid targets")),
    (["train", "--eval-faults", "none", "--eval-faults", "dead(leg_1);dead(agent_9)"], ("agent_9", "valid targets")),
    (["train", "--eval-faults", "dead(leg_1"], ("dead(leg_1",)),
    (["train", "--eval-faults", ""], ("empty", "none")),
    (["train", "--env-id", "soccer_twos-v0", "--eval-faults", "stuck(leg_2)"], ("leg_2", "valid targets")),
    (["train", "--faults", "dead(leg_9)"], ("leg_9", "valid targets")),
    (["train", "--faults", "nonsense"], ("nonsense",)),
    (["train", "--env-kwargs", '{"faults": ["dead(leg_9)"]}'], ("leg_9", "valid targets")),
    # -- sizes no machine holds, refused up front -------------------------------------------------
    (["train", "--algo", "ppo", "--algo-net-arch", HUGE_NET], ("net_arch", "memory")),
    (["train", "--algo", "a2c", "--algo-net-arch", HUGE_NET], ("net_arch", "memory")),
    (["train", "--algo", "ppo", "--mode", "independent", "--algo-net-arch", "1000000,1000000"], ("net_arch", "memory")),
    (["train", "--algo", "maddpg", "--algo-hidden", HUGE_NET], ("hidden", "memory")),
    (["train", "--algo", "mappo", "--algo-hidden", HUGE_NET], ("hidden", "memory")),
    (["train", "--algo", "happo", "--algo-hidden", "1000000000"], ("hidden", "memory")),
    (["train", "--algo", "hatrpo", "--algo-hidden", HUGE_NET], ("hidden", "memory")),
    (["train", "--algo", "maac", "--algo-hidden", HUGE_NET], ("hidden", "memory")),
    (["train", "--algo", "maddpg", "--algo-buffer-size", BIG], ("buffer_size", "memory")),
    (["train", "--algo", "mqf", "--algo-buffer-size", BIG], ("buffer_size", "memory")),
    (["train", "--algo", "maac", "--algo-buffer-size", BIG], ("buffer_size", "memory")),
    (["train", "--algo", "maddpg", "--algo-batch-size", BIG], ("batch_size", "memory")),
    (["train", "--algo", "mqf", "--algo-batch-size", BIG], ("batch_size", "memory")),
    (["train", "--algo", "maac", "--algo-batch-size", BIG], ("batch_size", "memory")),
    (["train", "--algo", "ppo", "--algo-n-steps", BIG], ("n_steps", "memory")),
    (["train", "--algo", "a2c", "--algo-n-steps", BIG], ("n_steps", "memory")),
    (["train", "--algo", "mappo", "--algo-n-steps", BIG], ("n_steps", "memory")),
    (["train", "--algo", "happo", "--algo-n-steps", BIG], ("n_steps", "memory")),
    (["train", "--algo", "mqf", "--algo-rank", "1000000"], ("rank", "memory")),
    (["train", "--algo", "mqf", "--algo-precomputed", "0", "--algo-n-samples", "1000000000"], ("n_samples", "memory")),
    (["train", "--algo", "mqf", "--algo-precomputed", "100000000000"], ("precomputed", "memory")),
    (["train", "--algo", "maac", "--algo-critic-hidden", "100000000"], ("critic_hidden", "memory")),
    (["train", "--algo", "maac", "--algo-baseline-samples", BIG], ("baseline_samples", "memory")),
    (["train", "--algo", "mqf", "--algo-mixer", "qmix", "--algo-mixing-embed", "100000000"], ("mixing_embed", "memory")),
    (["train", "--processes", "--n-envs", "1000"], ("n_envs 1000", "processes", "memory")),
    (["train", "--algo", "ppo", "--algo-batch-size", "1"], ("batch_size must be >= 2",)),
    (["train", "--algo", "ppo", "--mode", "independent", "--n-envs", "1", "--algo-n-steps", "1"],
     ("n_steps", "n_envs", "more than 1")),
    (["train", "--algo", "maddpg", "--algo-hidden", "64,0"], ("positive layer size",)),
    (["train", "--algo", "ppo", "--algo-net-arch", ""], ("at least one positive layer size",)),
    # -- the algorithms' own options -------------------------------------------------------------
    (["train", "--algo", "maddpg", "--algo-gamma", "7"], ("gamma must be in [0.0, 1.0]",)),
    (["train", "--algo", "maddpg", "--algo-tau", "0"], ("tau must be in (0.0, 1.0]",)),
    (["train", "--algo", "ppo", "--algo-tau", "0.1"], ("--algo-tau is not an option of ppo",)),
    (["train", "--algo", "maddpg", "--algo-critic-input", "joint"], ("Unknown critic_input 'joint'",)),
    (["train", "--algo", "mqf", "--algo-basis", "wavelet"], ("Unknown basis 'wavelet'",)),
    (["train", "--algo", "mqf", "--algo-mixer", "qmx"], ("Unknown mixer 'qmx'",)),
    (["train", "--algo", "mqf", "--algo-precomputed", "10"], ("precomputed (10) must be 0 or at least n_samples",)),
    (["train", "--algo", "maac", "--algo-critic-hidden", "130"], ("multiple of attend_heads",)),
    (["train", "--algo", "mqf", "--env-id", "soccer_twos-v0"], ("MQF", "Box")),
    (["train", "--algo", "maddpg", "--mode", "independent"], ("trains all agents jointly",)),
    (["train", "--algo", "ppo", "--self-play"], ("self-play needs a team-based env",)),
    (["train", "--algo", "maac", "--env-id", "soccer_twos-v0", "--self-play", "--demo-games", "2", "--demo-value"],
     ("demo_value",)),
    (["train", "--algo", "ppo", "--curriculum-advance", "3"], ("curriculum",)),
    (["train", "--algo", "ppo", "--window", "0"], ("window",)),
    (["train", "--algo", "ppo", "--random-ratio", "2"], ("random_ratio",)),
    # -- evaluate --------------------------------------------------------------------------------
    (["evaluate"], ("required",)),
    (["evaluate", ANT, "--episodes", "0"], ("--episodes must be at least 1",)),
    (["evaluate", ANT, "--episodes", "-3"], ("--episodes must be at least 1",)),
    (["evaluate", ANT, "--episodes", "x"], ("--episodes expects a whole number",)),
    (["evaluate", ANT, "--seed", "-1"], ("--seed must be",)),
    (["evaluate", ANT, "--seed", "99999999999"], ("--seed must be",)),
    (["evaluate", ANT, "--device", "bogus"], ("--device 'bogus'", "valid: cpu")),
    (["evaluate", ANT, "--device", "cuda:99"], ("cuda:99",)),
    (["evaluate", ANT, "--faults", "dead(leg_9)"], ("leg_9", "valid targets")),
    (["evaluate", ANT, "--faults", "none", "--faults", "dead(agent_9)"], ("agent_9", "valid targets")),
    (["evaluate", ANT, "--faults", "dead(leg_1"], ("dead(leg_1",)),
    (["evaluate", ANT, "--faults", ""], ("empty", "none")),
    (["evaluate", SOCCER, "--faults", "dead(leg_1)"], ("leg_1", "valid targets", "blue_striker")),
    (["evaluate", "missing.zip"], ("missing.zip", "does not exist")),
    (["evaluate", "empty"], ("empty",)),
    (["evaluate", "file.txt"], ("file.txt",)),
    (["evaluate", "notzip.zip"], ("notzip.zip",)),
    (["evaluate", "pretrained:nope"], ("nope",)),
    # -- watch -----------------------------------------------------------------------------------
    (["watch", ANT, "--steps", "0"], ("--steps must be at least 1",)),
    (["watch", ANT, "--size", "8", "8"], ("--size",)),
    (["watch", ANT, "--size", "64"], ("--size",)),
    (["watch", ANT, "--size", "100000", "100000"], ("--size", "memory")),
    (["watch", ANT, "--steps", "1000000000"], ("--steps", "memory")),
    (["watch", ANT, "--seed", "-1"], ("--seed must be",)),
    (["watch", ANT, "--out", "file.txt"], ("--out", "file.txt", "not a directory")),
    (["watch", ANT, "--faults", "dead(leg_9)"], ("leg_9", "valid targets")),
    (["watch", ANT, "--faults", "none", "--faults", "dead(leg_9)"], ("leg_9", "valid targets")),
    (["watch", "missing.zip"], ("missing.zip", "does not exist")),
    (["watch", "file.txt"], ("file.txt",)),
    # -- plot ------------------------------------------------------------------------------------
    (["plot"], ("required",)),
    (["plot", "missing"], ("missing", "is not a run directory")),
    (["plot", "file.txt"], ("file.txt", "is not a run directory")),
    (["plot", "empty"], ("empty", "is not a run directory")),
    (["plot", "run", "--out", "empty"], ("--out", "empty", "directory")),
    (["plot", "run", "--out", "nowhere/curve.png"], ("--out", "nowhere", "does not exist")),
    (["plot", "run", "--out", "file.txt/curve.png"], ("--out", "file.txt", "not a directory")),
    (["plot", "run", "--out", "curve.xyz"], ("--out", "xyz", "png")),
    (["plot", "run", "--out", ""], ("--out",)),
    (["plot", "run", "--metric", "bogus"], ("bogus", "valid")),
    (["plot", "run", "--metric", "win_rate"], ("win_rate", "valid")),
    # -- report ----------------------------------------------------------------------------------
    (["report"], ("required",)),
    (["report", "missing"], ("missing", "does not exist")),
    (["report", "file.txt"], ("file.txt",)),
    (["report", "empty"], ("holds no experiment",)),
    (["report", "empty", "--window", "0"], ("--window must be at least 1",)),
    (["report", "empty", "--window", "x"], ("--window expects a whole number",)),
    (["report", "empty", "--out", "file.txt"], ("--out", "file.txt", "not a directory")),
    # -- tournament ------------------------------------------------------------------------------
    (["tournament"], ("required",)),
    (["tournament", "scripted"], ("at least two",)),
    (["tournament", "scripted", "nobody"], ("unknown team 'nobody'",)),
    (["tournament", "scripted", "random", "--games", "0"], ("--games",)),
    (["tournament", "scripted", "random", "--max-cycles", "0"], ("--max-cycles",)),
    (["tournament", "scripted", "random", "--jobs", "-1"], ("--jobs",)),
    (["tournament", "scripted", "random", "--jobs", "100000", "--games", "100000"], ("--jobs", "memory")),
    (["tournament", "scripted", "random", "--seed", "-1"], ("--seed must be",)),
    (["tournament", "scripted", "random", "--faults", "dead(leg_1)"], ("leg_1", "valid targets", "blue_striker")),
    (["tournament", "scripted", "random", "--faults", "dead(blue_striker"], ("dead(blue_striker",)),
    (["tournament", "scripted", "random", "--out", "file.txt"], ("--out", "file.txt", "not a directory")),
    (["tournament", "scripted", ANT], ("faulty_ant-v0", "not soccer_twos-v0")),
    (["tournament", "scripted", "empty"], ("empty", "checkpoints/final.zip")),
    (["tournament", "scripted", "file.txt"], ("file.txt",)),
]

#: rows run as the real console command (``python -m baselines``), in a subprocess
CONSOLE_ROWS = [
    (["train", "--trainer-faults", "step=1500:dead(leg_9)"], ("leg_9", "valid targets")),
    (["evaluate", ANT, "--episodes", "0"], ("--episodes must be at least 1",)),
    (["train", "--algo", "maddpg", "--algo-batch-size", BIG], ("batch_size", "memory")),
]

#: seconds a row may take before it counts as "work started"
ROW_TIMEOUT = 60


def fixtures(cwd: str) -> None:
    """What every row's working directory holds."""
    with open(os.path.join(cwd, "file.txt"), "w") as f:
        f.write("not a checkpoint, not a directory\n")
    with open(os.path.join(cwd, "notzip.zip"), "w") as f:
        f.write("not a zip\n")
    os.mkdir(os.path.join(cwd, "empty"))
    run = os.path.join(cwd, "run")
    os.mkdir(run)
    with open(os.path.join(run, "config.json"), "w") as f:
        json.dump({"algo": "ppo", "EnvConfig": {"env_id": "faulty_ant-v0", "env_kwargs": {"partition": "4x2"},
                                                "preset": ""}, "RunConfig": {"seed": 0, "mode": "shared"}}, f)
    with open(os.path.join(run, "episodes.csv"), "w") as f:
        f.write("env_step,slot_step,episode,copy,return,length,fault_active,trainer_faults,time\n")
        for i in range(4):
            f.write(f"{100 * (i + 1)},{400 * (i + 1)},{i + 1},0,{float(i)},100,0,,{i}\n")


def tree(root: str) -> set[str]:
    """Every path under ``root``, relative to it."""
    out = set()
    for folder, dirs, files in os.walk(root):
        for name in dirs + files:
            out.add(os.path.relpath(os.path.join(folder, name), root))
    return out


class RowTimeout(BaseException):
    """A row ran past :data:`ROW_TIMEOUT`: it started work instead of refusing."""


def _alarm(signum, frame):
    raise RowTimeout(f"still running after {ROW_TIMEOUT} s")


def invoke(argv, cwd: str, timeout: int = ROW_TIMEOUT):
    """Run the CLI in-process in ``cwd``: ``(exit code or the exception it raised, paths it added)``.
    The caller captures the output."""
    from baselines.__main__ import main

    before = tree(cwd)
    here = os.getcwd()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(timeout)
    try:
        os.chdir(cwd)
        try:
            code = main(list(argv))
        except BaseException as error:  # noqa: BLE001 - an escaped exception is a failed row
            code = error
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
        os.chdir(here)
    return code, sorted(tree(cwd) - before)


def problems(code, err: str, added, expected) -> list[str]:
    """What is wrong with an outcome (empty: the row passes)."""
    out = []
    if isinstance(code, BaseException):
        out.append(f"raised {type(code).__name__}: {str(code)[:200]}")
    elif code != 2:
        out.append(f"exit code {code}")
    lines = [line for line in err.splitlines() if line.strip()]
    if "Traceback" in err:
        out.append("traceback")
    if len(lines) != 1:
        out.append(f"{len(lines)} lines on stderr")
    if added:
        out.append(f"left {added[:5]}")
    text = err.lower()
    missing = [piece for piece in expected if piece.lower() not in text]
    if missing and lines:
        out.append(f"line does not mention {missing}")
    return out


def _ids(rows):
    return [" ".join(argv)[:80] or "(nothing)" for argv, _ in rows]


@pytest.mark.parametrize("argv, expected", ROWS, ids=_ids(ROWS))
def test_a_wrong_invocation_is_one_line_and_exit_code_2(tmp_path, capfd, argv, expected):
    if any("cuda:99" in a for a in argv):
        import torch

        if torch.cuda.device_count() > 99:
            pytest.skip("this machine has a cuda:99")
    fixtures(str(tmp_path))
    capfd.readouterr()
    code, added = invoke(argv, str(tmp_path))
    err = capfd.readouterr().err
    assert not problems(code, err, added, expected), (problems(code, err, added, expected), err[-2000:])


def test_the_table_is_large_and_its_rows_distinct():
    assert len(ROWS) + len(CONSOLE_ROWS) + 1 >= 100
    assert len({tuple(argv) for argv, _ in ROWS}) == len(ROWS)


def _console(argv, cwd, env=None, script=None):
    command = [sys.executable, "-c", script] if script else [sys.executable, "-m", "baselines", *argv]
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    environment = {**os.environ, "PYTHONPATH": root + os.pathsep + os.environ.get("PYTHONPATH", ""), **(env or {})}
    return subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=ROW_TIMEOUT * 2, env=environment)


@pytest.mark.parametrize("argv, expected", CONSOLE_ROWS, ids=_ids(CONSOLE_ROWS))
def test_the_console_prints_one_line(tmp_path, argv, expected):
    fixtures(str(tmp_path))
    before = tree(str(tmp_path))
    result = _console(argv, str(tmp_path))
    added = sorted(tree(str(tmp_path)) - before)
    assert not problems(result.returncode, result.stderr, added, expected), result.stderr[-2000:]


#: a training run whose env worker dies (killed) before the first step
DEAD_WORKER = """
import os, signal, sys
from pz_faultyrobots.wrappers import sb3

real = sb3.PettingZooVecEnv.__init__

def init(self, *args, **kwargs):
    real(self, *args, **kwargs)
    if self.processes:
        os.kill(self.workers[0].pid, signal.SIGKILL)
        self.workers[0].join()

sb3.PettingZooVecEnv.__init__ = init
from baselines.__main__ import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_dead_env_worker_is_one_line(tmp_path):
    argv = ["train", "--algo", "ppo", "--processes", "--n-envs", "2", "--total-timesteps", "64",
            "--algo-n-steps", "8", "--algo-batch-size", "16", "--no-progress"]
    before = tree(str(tmp_path))
    result = _console(argv, str(tmp_path), script=DEAD_WORKER.replace("sys.argv[1:]", repr(argv)))
    added = sorted(tree(str(tmp_path)) - before)
    assert not problems(result.returncode, result.stderr, added, ("env worker", "SIGKILL")), result.stderr[-3000:]


def test_debug_shows_the_traceback_of_a_refused_row(tmp_path):
    from baselines.__main__ import main

    with pytest.raises(ValueError, match="leg_9"):
        main(["train", "--trainer-faults", "step=1500:dead(leg_9)", "--runs-dir", str(tmp_path), "--debug"])
    assert not os.listdir(tmp_path)


def test_a_library_run_refuses_an_unknown_fault_target_before_its_directory(tmp_path):
    """Without the CLI, the run driver resolves the trainer faults and evaluation conditions
    against the env before it makes the run directory."""
    from baselines.common.config import EnvConfig, RunConfig
    from baselines.ppo import PPOConfig, train

    env = EnvConfig(env_kwargs={"partition": "4x2", "max_cycles": 20}, n_envs=1)
    for faults in ({"trainer_faults": ["step=5:dead(leg_9)"]}, {"eval_faults": ["dead(agent_7)"]}):
        run = RunConfig(total_timesteps=16, runs_dir=str(tmp_path / "runs"), progress=False, **faults)
        with pytest.raises(ValueError, match="valid targets"):
            train(PPOConfig(n_steps=8, batch_size=8), env, run)
        assert not os.path.exists(tmp_path / "runs") or not os.listdir(tmp_path / "runs")


def test_a_run_that_fails_on_its_input_before_its_first_checkpoint_leaves_no_directory(tmp_path, monkeypatch):
    """A user error that surfaces only after some steps (here a MemoryError in the first update)
    removes the run directory when no checkpoint was written; other failures keep it."""
    from baselines import maddpg
    from baselines.__main__ import main

    def no_memory(self):
        raise MemoryError("Unable to allocate 7.28 TiB for an array")

    monkeypatch.setattr(maddpg.MADDPG, "update", no_memory)
    args = ["train", "--algo", "maddpg", "--algo-learning-starts", "5", "--algo-batch-size", "8", "--env-kwargs",
            '{"partition": "4x2", "max_cycles": 20}', "--n-envs", "1", "--total-timesteps", "40", "--no-progress",
            "--runs-dir", str(tmp_path)]
    assert main(args) == 2
    assert not os.listdir(tmp_path)

    def broken(self):
        raise KeyError("a bug")

    monkeypatch.setattr(maddpg.MADDPG, "update", broken)
    with pytest.raises(KeyError):
        main(args)
    (run,) = os.listdir(tmp_path)
    assert "FAILED: KeyError" in open(os.path.join(tmp_path, run, "summary.txt")).read()


@pytest.mark.parametrize("env_id, env_kwargs", [("faulty_ant-v0", {"partition": "4x2"}),
                                                ("soccer_twos-v0", {"obs_type": "vector"})])
def test_every_algorithms_defaults_fit_a_small_machine(env_id, env_kwargs):
    """The memory bounds refuse only what no machine holds: every algorithm's defaults need less
    than 4 GB on faulty ant 4x2 and vector soccer (the replay buffers of a million transitions most)."""
    import pz_faultyrobots
    from baselines.__main__ import ALGOS, _module
    from baselines.common.config import EnvConfig, EnvDims, RunConfig, check_memory

    env_cfg = EnvConfig(env_id=env_id, env_kwargs=env_kwargs)
    env = pz_faultyrobots.make(env_id, **env_kwargs)
    for mode in ("shared", "independent"):
        dims = EnvDims.of(env, env_cfg, RunConfig(mode=mode))
        for name in ALGOS:
            config = _module(name)[1]()
            check_memory(config.memory(dims), limit=4 * 10**9)
    with pytest.raises(ValueError, match=r"buffer_size 1000000 .* needs at least 1.4 GB of memory; this machine "
                                         r"has 1 GB: choose a smaller value"):
        check_memory(_module("maddpg")[1]().memory(EnvDims.of(pz_faultyrobots.make("faulty_ant-v0"),
                                                               EnvConfig())), limit=10**9)

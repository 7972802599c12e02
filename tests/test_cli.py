"""The command line: argparse habits, every algorithm's options, validation, one-line errors, --device."""

import json
import os

import pytest

pytest.importorskip("stable_baselines3")

from baselines.__main__ import main as cli  # noqa: E402

ANT = ["--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2", "max_cycles": 25}', "--n-envs", "2",
       "--no-progress", "--eval-episodes", "1"]
MADDPG = ["--algo", "maddpg", "--algo-learning-starts", "10", "--algo-batch-size", "8"]


def error_of(capsys, args) -> str:
    """The one line a user mistake prints (and the exit status 2)."""
    code = cli(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def help_of(capsys, args) -> str:
    assert cli(args) == 0
    return capsys.readouterr().out


def test_algo_with_an_equals_sign(tmp_path, capsys):
    args = ["train", "--algo=mqf", *ANT, "--algo-learning-starts", "10", "--algo-batch-size", "8",
            "--algo-n-samples", "16", "--total-timesteps", "40", "--runs-dir", str(tmp_path)]
    assert cli(args) == 0
    run_dir = capsys.readouterr().out.split("run: ")[1].split("\n")[0]
    config = json.load(open(os.path.join(run_dir, "config.json")))
    assert config["algo"] == "mqf" and config["MQFConfig"]["n_samples"] == 16


def test_train_help_lists_every_algorithm_and_one_algorithms_help_only_its_own(capsys):
    everything = help_of(capsys, ["train", "--help"])
    for name in ("ppo", "a2c", "maddpg", "mqf", "maac", "mappo", "hatrpo"):  # happo has no option of its own
        assert f"{name} hyperparameters" in everything
    assert "--algo-ppo-epochs PPO_EPOCHS" in everything and "mappo, happo; default: 5" in " ".join(everything.split())
    happo_only = help_of(capsys, ["train", "--algo", "happo", "--help"])
    assert "happo hyperparameters" in happo_only and "--algo-kl-threshold" not in happo_only
    for option in ("--algo-n-epochs", "--algo-use-rms-prop", "--algo-critic-input", "--algo-n-samples",
                   "--total-timesteps", "--trainer-faults", "--save-buffer", "--self-play"):
        assert option in everything
    assert "ppo, maddpg, mqf, maac; default: ppo 64, maddpg 100, mqf 256, maac 1024" in " ".join(everything.split())
    mqf_only = help_of(capsys, ["train", "--algo", "mqf", "--help"])
    assert "mqf hyperparameters" in mqf_only and "ppo hyperparameters" not in mqf_only
    assert "--algo-n-samples" in mqf_only and "--algo-n-epochs" not in mqf_only and "--algo-batch-size" in mqf_only
    assert "(default: 256)" in mqf_only


def test_options_that_did_nothing_are_gone(capsys):
    for option in ("--algo-seed", "--algo-total-steps"):
        assert "unrecognized arguments" in error_of(capsys, ["train", *MADDPG, option, "3"])


def test_another_algorithms_option_is_refused(capsys):
    err = error_of(capsys, ["train", "--algo", "ppo", "--algo-tau", "0.1"])
    assert "--algo-tau is not an option of ppo (it is of maddpg, mqf, maac)" in err


@pytest.mark.parametrize("args, message", [
    (["--algo-batch-size", "-5"], "batch_size must be >= 1, got -5"),
    (["--algo-batch-size", "0"], "batch_size must be >= 1, got 0"),
    (["--algo-gamma", "7"], "gamma must be in [0.0, 1.0], got 7.0"),
    (["--algo-tau", "5"], "tau must be in (0.0, 1.0], got 5.0"),
    (["--algo-tau", "0"], "tau must be in (0.0, 1.0], got 0.0"),
    (["--algo-buffer-size", "0"], "buffer_size must be >= 1"),
    (["--algo-gamma", "nan"], "gamma must be a finite number"),
    (["--algo-critic-input", "joint"], "Unknown critic_input 'joint'; valid: auto, state, obs"),
    (["--algo-hidden", "64,x"], "hidden must be comma-separated layer sizes"),
    (["--algo-batch-size", "many"], "--algo-batch-size expects a whole number, got 'many'"),
    (["--env-kwargs", '{"partition": 4x2}'], "--env-kwargs expects a JSON object"),
    (["--env-kwargs", "[1]"], "--env-kwargs expects a JSON object like"),
    (["--n-envs", "0"], "n_envs must be in [1, 65536], got 0"),
    (["--n-envs", "1025"], "n_envs must be at most 1024 on C MuJoCo"),
    (["--mode", "central"], "Unknown mode 'central'; valid: shared, independent"),
    (["--trainer-faults", "hour=3:dead(leg_1)"], "valid: episode, step"),
    (["--eval-faults", "dead(leg_9)x"], "leg_9"),
    (["--device", "tpu"], "Unknown device 'tpu'; valid: cpu, cuda, cuda:N, auto"),
    (["--resume", "no/such/final.zip"], "checkpoint no/such/final.zip does not exist"),
])
def test_invalid_values_are_refused_when_the_config_is_built(capsys, args, message):
    assert message in error_of(capsys, ["train", *MADDPG, *args])


def test_ppo_hyperparameters_are_validated_too(capsys):
    assert "n_steps must be >= 1, got 0" in error_of(capsys, ["train", "--algo", "ppo", "--algo-n-steps", "0"])
    assert "clip_range must be > 0.0" in error_of(capsys, ["train", "--algo", "ppo", "--algo-clip-range", "0"])


def test_a_preset_of_the_ant_on_soccer_says_so(capsys):
    err = error_of(capsys, ["train", "--env-id", "soccer_twos-v0", "--preset", "PAPER_R2"])
    assert "preset 'PAPER_R2' is a faulty ant reward setting; soccer_twos-v0 has none" in err


def test_unknown_algorithm_and_missing_files(capsys, tmp_path):
    assert "unknown --algo 'dqn'; valid: ppo, a2c, maddpg, mqf, maac" in error_of(capsys, ["train", "--algo", "dqn"])
    assert "does not exist" in error_of(capsys, ["evaluate", str(tmp_path / "final.zip")])
    assert "is not a run directory" in error_of(capsys, ["plot", str(tmp_path / "nothing")])


def test_debug_shows_the_traceback(capsys):
    with pytest.raises(ValueError, match="batch_size"):
        cli(["train", *MADDPG, "--algo-batch-size", "0", "--debug"])


def test_a_missing_extra_is_named(capsys, monkeypatch):
    import importlib

    real = importlib.import_module

    def without_torch(name, *args):
        if name == "baselines.maddpg":
            raise ModuleNotFoundError("No module named 'torch'", name="torch")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", without_torch)
    err = error_of(capsys, ["train", "--algo", "maddpg"])
    assert "torch is not installed" in err and "pz_faultyrobots[baselines]" in err


@pytest.mark.parametrize("algo", ["maddpg", "mqf", "maac", "ppo"])
def test_device_is_honoured_by_every_learner(tmp_path, capsys, algo):
    import torch

    from baselines import maac, maddpg, mqf

    extra = {"maddpg": MADDPG[2:], "mqf": ["--algo-learning-starts", "10", "--algo-batch-size", "8",
                                           "--algo-n-samples", "16"],
             "maac": ["--algo-learning-starts", "10", "--algo-batch-size", "8", "--algo-update-every", "2"], "ppo": ["--algo-n-steps", "10",
                                                                              "--algo-batch-size", "20"]}[algo]
    assert cli(["train", "--algo", algo, *extra, *ANT, "--total-timesteps", "40", "--device", "auto",
                "--runs-dir", str(tmp_path)]) == 0
    run_dir = capsys.readouterr().out.split("run: ")[1].split("\n")[0]
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    checkpoint = os.path.join(run_dir, "checkpoints", "final.zip")
    if algo == "ppo":
        from stable_baselines3 import PPO

        assert PPO.load(checkpoint, device="auto").device.type == expected
    else:
        learner = {"maddpg": maddpg, "mqf": mqf, "maac": maac}[algo].load_learner(checkpoint, device="auto")
        assert learner.device.type == expected
        assert next(iter(learner.__dict__[learner.STATE[0]].parameters())).device.type == expected
    if not torch.cuda.is_available():
        err = error_of(capsys, ["train", "--algo", algo, *extra, "--device", "cuda", "--runs-dir", str(tmp_path)])
        assert "no CUDA device is available" in err or "CUDA" in err


def test_self_play_with_agent_indicators_runs(tmp_path, capsys):
    """Opponents get the slot format the policy trains on (this crashed: (1, 81) vs (83,))."""
    args = ["train", "--algo", "ppo", "--env-id", "soccer_twos-v0", "--env-kwargs",
            '{"obs_type": "vector", "max_cycles": 20}', "--n-envs", "2", "--agent-indicator", "--self-play",
            "--save-steps", "40", "--swap-steps", "20", "--total-timesteps", "80", "--algo-n-steps", "10",
            "--algo-batch-size", "20", "--no-progress", "--eval-episodes", "1", "--runs-dir", str(tmp_path)]
    assert cli(args) == 0
    out = capsys.readouterr().out
    assert "self-play: pool of" in out and "won " in out  # evaluated against the random team
    run_dir = out.split("run: ")[1].split("\n")[0]
    header = open(os.path.join(run_dir, "episodes.csv")).readline().strip().split(",")
    assert header[-14:-8] == ["return_striker", "return_goalie", "return_purple", "goals_for", "goals_against",
                              "result"]
    assert header[-8:] == ["reward_goal", "reward_existential", "reward_ball_seen", "reward_face_ball",
                           "reward_ball_to_goal", "reward_approach_ball", "reward_behind_ball", "reward_guard_goal"]
    rows = open(os.path.join(run_dir, "episodes.csv")).read().splitlines()[1:]
    assert rows and all(row.split(",")[-12] == "" for row in rows)  # purple is not a slot in self-play


def test_a_lower_bound_of_zero_is_a_bound():
    from baselines.maddpg import MADDPGConfig

    with pytest.raises(ValueError, match=r"gamma must be in \[0.0, 1.0\], got -0.5"):
        MADDPGConfig(gamma=-0.5)
    with pytest.raises(ValueError, match=r"noise_start must be >= 0.0"):
        MADDPGConfig(noise_start=-1.0)


#: what no ``--help`` imports: the learners' libraries, the physics, the experiments' and the plots'
HEAVY = ("torch", "stable_baselines3", "mujoco", "ray", "pandas", "matplotlib")


def imported_by(args) -> set[str]:
    """The top-level packages that ``python -m baselines ARGS`` imports in a fresh interpreter
    (``-X importtime`` names each module imported, on stderr)."""
    import subprocess
    import sys

    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "baselines", *args], cwd=repo,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "usage: python -m baselines" in done.stdout
    return {line.rpartition("|")[2].strip().split(".")[0] for line in done.stderr.splitlines()
            if line.startswith("import time:")}


@pytest.mark.parametrize("args", [[], ["train"], ["train", "--algo", "mqf"], ["evaluate"], ["watch"], ["plot"],
                                  ["experiment"], ["report"], ["tournament"]])
def test_help_is_printed_before_any_learner_is_imported(args):
    imported = imported_by([*args, "--help"])
    assert "baselines" in imported and "argparse" in imported  # the reading sees the imports
    assert sorted(imported & set(HEAVY)) == []

"""Reliability of training runs: checkpoints and run directories (issue 10, findings 6 and 7).

Each test is one finding of the reliability probe and failed before its fix.
"""

from __future__ import annotations

import os
import shutil
import threading
import zipfile

import pytest

pytest.importorskip("stable_baselines3")

from baselines.__main__ import main as cli  # noqa: E402
from baselines.common import checkpoint as checkpoint_module  # noqa: E402
from baselines.common.checkpoint import META, RESUME, CheckpointError, read_checkpoint  # noqa: E402
from baselines.common.run import make_run_dir  # noqa: E402

ANT = ["--env-kwargs", '{"partition": "2x4", "max_cycles": 20}', "--n-envs", "2", "--no-progress",
       "--eval-episodes", "1"]
PPO = ["--algo", "ppo", "--algo-n-steps", "20", "--algo-batch-size", "20", "--algo-n-epochs", "1"]
MADDPG = ["--algo", "maddpg", "--algo-learning-starts", "10", "--algo-batch-size", "8"]


def train(capsys, runs_dir, *args) -> str:
    assert cli(["train", *ANT, "--total-timesteps", "40", "--runs-dir", str(runs_dir), *args]) == 0
    return capsys.readouterr().out.split("run: ")[1].split("\n")[0]


def one_line_error(capsys, args) -> str:
    code = cli(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    runs = tmp_path_factory.mktemp("runs")
    assert cli(["train", *ANT, *PPO, "--total-timesteps", "40", "--runs-dir", str(runs)]) == 0
    (run_dir,) = [os.path.join(runs, d) for d in os.listdir(runs)]
    return run_dir


# -- 6. checkpoints ----------------------------------------------------------------------------
def test_a_checkpoint_is_one_file_holding_its_counters_configs_and_resume_state(ppo_run):
    folder = os.path.join(ppo_run, "checkpoints")
    assert os.listdir(folder) == ["final.zip"]  # no sidecar a kill could separate from its zip
    path = os.path.join(folder, "final.zip")
    with zipfile.ZipFile(path) as archive:
        assert {META, RESUME} <= set(archive.namelist())
    meta = read_checkpoint(path)
    assert meta["algo"] == "ppo" and meta["counters"]["env_step"] == 40
    assert meta["configs"]["EnvConfig"]["env_kwargs"]["partition"] == "2x4"
    assert meta["spaces"]["agents"] == ["agent_0", "agent_1"]


def test_a_checkpoint_interrupted_while_it_is_written_leaves_nothing(tmp_path, monkeypatch, capsys):
    """The kill between the zip's rename and its counters' write, made reproducible: the write
    of the metadata fails; no checkpoint (and no temporary file) may be left."""
    real = zipfile.ZipFile.writestr

    def fail_on_meta(self, name, *args, **kwargs):
        if name == META:
            raise KeyboardInterrupt("killed")
        return real(self, name, *args, **kwargs)

    monkeypatch.setattr(zipfile.ZipFile, "writestr", fail_on_meta)
    assert cli(["train", *ANT, *PPO, "--total-timesteps", "40", "--runs-dir", str(tmp_path)]) != 0
    assert "interrupted" in capsys.readouterr().err
    (run_dir,) = [os.path.join(tmp_path, d) for d in os.listdir(tmp_path)]
    assert os.listdir(os.path.join(run_dir, "checkpoints")) == []


def test_a_checkpoint_copied_out_of_its_run_directory_evaluates_and_resumes(ppo_run, tmp_path, capsys):
    alone = tmp_path / "elsewhere" / "model.zip"
    alone.parent.mkdir()
    shutil.copy(os.path.join(ppo_run, "checkpoints", "final.zip"), alone)
    assert cli(["evaluate", str(alone), "--episodes", "1", "--faults", "none", "--faults", "dead(leg_1)"]) == 0
    out = capsys.readouterr().out
    assert "[none] mean return" in out and "[dead(leg_1)] mean return" in out
    resumed = train(capsys, tmp_path / "runs", "--resume", str(alone))
    counters = read_checkpoint(os.path.join(resumed, "checkpoints", "final.zip"))["counters"]
    assert counters["env_step"] == 80  # the copied checkpoint's 40 steps, then 40 more


@pytest.mark.parametrize("damage, message", [
    ("missing", "does not exist"),
    ("directory", "is a directory"),
    ("empty", "is empty (0 bytes)"),
    ("truncated", "is truncated or not a checkpoint"),
    ("text", "is truncated or not a checkpoint"),
])
def test_a_damaged_checkpoint_is_named_in_one_line(ppo_run, tmp_path, capsys, damage, message):
    path = tmp_path / "final.zip"
    source = os.path.join(ppo_run, "checkpoints", "final.zip")
    if damage == "directory":
        path.mkdir()
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "truncated":
        data = open(source, "rb").read()
        path.write_bytes(data[: len(data) // 2])
    elif damage == "text":
        path.write_text("not a model\n")
    for args in (["evaluate", str(path)], ["train", *ANT, *PPO, "--resume", str(path), "--runs-dir", str(tmp_path)]):
        err = one_line_error(capsys, args)
        assert str(path) in err and message in err, err
    assert sorted(os.listdir(tmp_path)) == ([] if damage == "missing" else ["final.zip"])  # no run directory


def test_a_checkpoint_of_another_algorithm_or_env_is_refused_before_anything_loads(ppo_run, tmp_path, capsys):
    path = os.path.join(ppo_run, "checkpoints", "final.zip")
    runs = ["--runs-dir", str(tmp_path)]
    err = one_line_error(capsys, ["train", *MADDPG, "--resume", path, *runs])
    assert "holds a ppo model, not maddpg; use --algo ppo" in err
    err = one_line_error(capsys, ["train", *PPO, "--resume", path, "--env-id", "soccer_twos-v0", *runs])
    assert "was trained on faulty_ant-v0, not soccer_twos-v0" in err
    err = one_line_error(capsys, ["train", *PPO, "--resume", path, "--env-kwargs", '{"partition": "4x2"}', *runs])
    assert "was trained with partition='2x4' (not '4x2')" in err
    err = one_line_error(capsys, ["train", *PPO, "--resume", path, "--mode", "independent", *runs])
    assert "was trained in --mode shared, not independent" in err
    assert os.listdir(tmp_path) == []


def test_an_off_policy_checkpoint_for_other_spaces_says_so_not_a_shape_error(tmp_path, capsys):
    run_dir = train(capsys, tmp_path / "a", *MADDPG)
    path = os.path.join(run_dir, "checkpoints", "final.zip")
    err = one_line_error(capsys, ["train", *ANT, *MADDPG, "--resume", path, "--env-kwargs",
                                  '{"partition": "2x4", "max_cycles": 20, "fault_observation": true}',
                                  "--runs-dir", str(tmp_path / "b")])
    assert "does not fit this env: obs_shape" in err  # MADDPG's networks used to fail with a shape error
    with pytest.raises(CheckpointError, match="holds a maddpg model, not mqf"):
        read_checkpoint(path, algo="mqf")
    assert not os.path.exists(tmp_path / "b") or os.listdir(tmp_path / "b") == []


def test_checkpoint_spaces_are_checked_against_the_env(tmp_path, capsys):
    run_dir = train(capsys, tmp_path / "a", *MADDPG)
    meta = read_checkpoint(os.path.join(run_dir, "checkpoints", "final.zip"))

    class Venv:  # another env with the same kwargs: 3 agents
        class layout:
            agents = ["agent_0", "agent_1", "agent_2"]

        class observation_space:
            shape = (10,)

        class action_space:
            shape = (4,)

    with pytest.raises(CheckpointError, match=r"does not fit this env: agents \['agent_0', 'agent_1'\] in the "
                                              r"checkpoint, \['agent_0', 'agent_1', 'agent_2'\] here"):
        checkpoint_module.check_spaces(meta, Venv)


# -- 7. run directories -------------------------------------------------------------------------------
def test_runs_started_in_the_same_second_get_their_own_directories(tmp_path):
    made, errors = [], []

    def start():
        try:
            made.append(make_run_dir(str(tmp_path), "faultyrobots/faulty_ant-v0", "ppo", 0, "same"))
        except Exception as error:  # noqa: BLE001 - the test reports whatever goes wrong
            errors.append(error)

    threads = [threading.Thread(target=start) for _ in range(32)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and len(set(made)) == 32
    assert all(os.path.isdir(os.path.join(m, "checkpoints")) for m in made)


def test_generated_names_are_one_directory_inside_runs_dir(tmp_path):
    path = make_run_dir(str(tmp_path), "faultyrobots/faulty_ant-v0", "ppo", 0)
    assert os.path.dirname(path) == str(tmp_path) and os.path.basename(path).startswith("faultyrobots_faulty_ant-v0")


@pytest.mark.parametrize("name", ["../escape", "/tmp/abs", "a/b", "..", ".hidden", "x\ny"])
def test_a_run_name_that_would_leave_runs_dir_is_refused(tmp_path, capsys, name):
    err = one_line_error(capsys, ["train", *ANT, *PPO, "--run-name", name, "--runs-dir", str(tmp_path / "runs")])
    assert "run_name must be one plain directory name" in err
    assert not os.path.exists(tmp_path / "runs") and not os.path.exists(tmp_path / "escape")


def test_a_run_that_fails_before_its_first_step_leaves_no_directory(tmp_path, capsys):
    # parses (a Fault knows no env), fails when the run applies it at its start
    err = one_line_error(capsys, ["train", *ANT, *PPO, "--trainer-faults", "step=0:dead(leg_9)",
                                  "--runs-dir", str(tmp_path)])
    assert "leg_9" in err
    assert os.listdir(tmp_path) == []

"""Pretrained policies: policy-only exports, ``pretrained:<name>`` everywhere a checkpoint is read,
and the policies shipped in ``baselines/pretrained/``."""

import json
import os
import zipfile

import numpy as np
import pytest

from baselines import pretrained
from baselines.__main__ import main as cli
from baselines.common.training import load_policy


def _train(tmp_path, capsys, *args):
    assert cli(["train", *args, "--no-progress", "--eval-episodes", "1", "--runs-dir", str(tmp_path / "runs")]) == 0
    return capsys.readouterr().out.split("checkpoint: ")[1].split("\n")[0]


@pytest.fixture
def mappo_checkpoint(tmp_path, capsys):
    return _train(tmp_path, capsys, "--algo", "mappo", "--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2"}',
                  "--n-envs", "2", "--total-timesteps", "1600")


def test_an_export_is_smaller_and_acts_exactly_as_its_checkpoint(mappo_checkpoint, tmp_path):
    out = pretrained.export(mappo_checkpoint, str(tmp_path / "policy.zip"))
    assert os.path.getsize(out) < 0.6 * os.path.getsize(mappo_checkpoint)  # no optimiser moments
    with zipfile.ZipFile(out) as archive:
        assert "pz_faultyrobots/resume.pt" not in archive.namelist()
        assert json.loads(archive.read("pz_faultyrobots/checkpoint.json"))["policy_only"] is True
    original, _ = load_policy(mappo_checkpoint)
    exported, meta = load_policy(out)
    assert meta["algo"] == "mappo" and meta["policy_only"]
    obs = np.random.default_rng(0).normal(size=(8, 18))  # 2 copies x 4 legs, PAPER_R2's 18 values
    np.testing.assert_array_equal(exported.predict(obs, deterministic=True)[0], original.predict(obs, deterministic=True)[0])


def test_training_does_not_resume_from_an_export(mappo_checkpoint, tmp_path, capsys):
    out = pretrained.export(mappo_checkpoint, str(tmp_path / "policy.zip"))
    assert cli(["train", "--algo", "mappo", "--preset", "PAPER_R2", "--env-kwargs", '{"partition": "4x2"}',
                "--n-envs", "2", "--total-timesteps", "3200", "--resume", out, "--no-progress",
                "--runs-dir", str(tmp_path / "runs")]) == 2
    assert "policy-only export" in capsys.readouterr().err


def test_an_unknown_name_is_one_line_naming_the_valid_ones(capsys):
    with pytest.raises(ValueError, match="valid: mappo-ant-4x2, mappo-ant-4x2-leg1-dead"):
        pretrained.resolve("pretrained:walker")
    assert cli(["evaluate", "pretrained:walker"]) == 2
    assert "unknown pretrained policy 'walker'" in capsys.readouterr().err
    assert pretrained.resolve("runs/x/checkpoints/final.zip") == "runs/x/checkpoints/final.zip"


def test_the_export_refuses_a_checkpoint_it_cannot_strip(tmp_path, capsys):
    ppo = _train(tmp_path, capsys, "--algo", "ppo", "--env-kwargs", '{"partition": "4x2", "max_cycles": 30}',
                 "--n-envs", "1", "--total-timesteps", "64", "--algo-n-steps", "32", "--algo-batch-size", "32")
    with pytest.raises(ValueError, match="export takes the package's own learners"):
        pretrained.export(ppo, str(tmp_path / "ppo.zip"))


SHIPPED = pretrained.names()


@pytest.mark.skipif(not SHIPPED, reason="no pretrained policy in this installation (python -m baselines.pretrained build)")
@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_policy_walks_and_is_small(name, capsys):
    """Each shipped policy is a few hundred kB and walks: its healthy return is far above a
    random policy's (about 10 on 4x2 PAPER_R2, benchmarks/results/learning.json)."""
    index = json.load(open(pretrained.INDEX))
    assert os.path.getsize(pretrained.path(name)) == index[name]["bytes"] < 1_000_000
    assert cli(["evaluate", f"pretrained:{name}", "--episodes", "2", "--faults", "none", "--faults", "dead(leg_1)",
                "--seed", "1000"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    healthy = float(lines[0].split("mean return ")[1].split()[0])
    assert healthy > 40
    recorded = index[name]["evaluation"]
    assert set(recorded) == {"none", "dead(leg_1)"} and recorded["none"]["episodes"] == 20

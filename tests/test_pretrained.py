"""Pretrained policies: policy-only exports, ``pretrained:<name>`` everywhere a checkpoint is read,
and the policies shipped in ``baselines/pretrained/``."""

import json
import os
import zipfile

import numpy as np
import pytest

from baselines import pretrained
from baselines.__main__ import main as cli
from baselines.policies import load_policy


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


def test_an_sb3_team_exports_without_its_resume_state_and_plays_the_same(tmp_path, capsys):
    """A per-role PPO self-play team: the export drops the pool's snapshots (resume state) and
    keeps SB3's zips, so the team acts exactly as before."""
    team = _train(tmp_path, capsys, "--algo", "ppo", "--env-id", "soccer_twos-v0", "--env-kwargs",
                  '{"obs_type": "vector", "max_cycles": 20}', "--n-envs", "1", "--self-play", "--mode", "independent",
                  "--agent-indicator", "--total-timesteps", "40", "--algo-n-steps", "20", "--algo-batch-size", "20")
    out = pretrained.export(team, str(tmp_path / "team.zip"))
    with zipfile.ZipFile(out) as archive:
        assert sorted(archive.namelist()) == ["agent_0.zip", "agent_1.zip", "pz_faultyrobots/checkpoint.json"]
    original, _ = load_policy(team)
    exported, meta = load_policy(out)
    assert meta["policy_only"] and meta["algo"] == "ppo"
    obs = np.random.default_rng(0).normal(size=(2, original.models[0].observation_space.shape[0])).astype(np.float32)
    np.testing.assert_array_equal(exported.predict(obs, deterministic=True)[0], original.predict(obs, deterministic=True)[0])


SHIPPED = pretrained.names()
ANTS = [n for n in SHIPPED if "ant" in n]
TEAMS = [n for n in SHIPPED if "soccer" in n]


@pytest.mark.skipif(not ANTS, reason="no pretrained ant policy in this installation (python -m baselines.pretrained build)")
@pytest.mark.parametrize("name", ANTS)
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


@pytest.mark.skipif(not TEAMS, reason="no pretrained soccer team in this installation (python -m baselines.pretrained build)")
@pytest.mark.parametrize("name", TEAMS)
def test_a_shipped_team_plays_and_never_lost_to_the_random_team(name, capsys):
    index = json.load(open(pretrained.INDEX))
    assert os.path.getsize(pretrained.path(name)) == index[name]["bytes"] < 2_000_000
    recorded = index[name]["evaluation"]
    assert set(recorded) == {"vs random", "vs scripted"} and recorded["vs random"]["games"] == 40
    assert recorded["vs random"]["won"] > 0 and recorded["vs random"]["lost"] == 0
    assert cli(["evaluate", f"pretrained:{name}", "--episodes", "2"]) == 0  # a self-play team plays the random team
    assert "won " in capsys.readouterr().out


def test_the_list_prints_every_policy_and_its_evaluation(capsys):
    assert pretrained.main(["list"]) == 0
    out = capsys.readouterr().out
    for name in pretrained.PRETRAINED:
        assert f"pretrained:{name} (" in out
    if TEAMS:
        assert "[vs random] won " in out
    if ANTS:
        assert "[dead(leg_1)] " in out

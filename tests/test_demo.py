"""The scripted gait and the demo script behind `make demo`."""

import os
import sys

import numpy as np
import pytest

import pz_faultyrobots
from pz_faultyrobots.ant.gait import TrotGait
from pz_faultyrobots.faulty_ant_v0 import PAPER_R2

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
import faulty_ant_demo  # noqa: E402


def walk(faults=None, steps=400, partition="4x2", seed=0):
    env = pz_faultyrobots.make("faulty_ant-v0", partition=partition, faults=faults, **{**PAPER_R2, "max_cycles": steps})
    gait = TrotGait(env)
    obs, _ = env.reset(seed=seed)
    while env.agents:
        obs, _, _, _, infos = env.step(gait(obs))
    return infos["agent_0"]["x_position"]


@pytest.mark.parametrize("partition", ["4x2", "2x4", "8x1"])
def test_gait_walks_forward_on_any_partition(partition):
    assert walk(partition=partition) > 10.0  # metres in 20 s (it does about 18)


def test_a_dead_leg_slows_the_gait():
    healthy = np.mean([walk(seed=s) for s in (0, 1)])
    broken = np.mean([walk(["dead(leg_1)"], seed=s) for s in (0, 1)])
    assert broken < 0.7 * healthy


def test_gait_needs_own_joint_readings():
    env = pz_faultyrobots.make("faulty_ant-v0", local_categories=[["qpos"], ["qpos"]])
    with pytest.raises(ValueError, match="qpos and qvel"):
        TrotGait(env)


def test_demo_writes_plot_csv_summary_and_never_overwrites(tmp_path, capsys):
    first = faulty_ant_demo.main(["--tiny", "--out", str(tmp_path)])  # 60 steps
    second = faulty_ant_demo.main(["--steps", "60", "--out", str(tmp_path), "--fault", "weak(leg_2, start_step=20)"])
    assert first != second
    for png in (first, second):
        folder = os.path.dirname(png)
        assert os.path.getsize(png) > 10_000
        assert open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
        rows = open(os.path.join(folder, "trajectory.csv")).read().splitlines()
        assert rows[0] == "run,step,x,y,x_velocity,fault_active" and len(rows) == 1 + 2 * 60
    summary = open(os.path.join(os.path.dirname(second), "summary.txt")).read()
    assert "weak(leg_2, magnitude=0.5, start_step=20)" in summary
    assert f"wrote {second}" in capsys.readouterr().out


def test_recovery_demo_shows_the_malfunction_and_the_recovery(tmp_path, capsys):
    """`make demo`'s second step: the pretrained policy healthy, with the leg dead, and adapted."""
    import recovery_demo

    result = recovery_demo.main(["--tiny", "--out", str(tmp_path)])  # 4 episodes
    healthy, broken, adapted = (np.mean(r) for r in result["returns"].values())
    assert broken < healthy and adapted > broken  # deterministic episodes on fixed seeds
    out = capsys.readouterr().out
    assert "% of healthy" in out and "leg_1 dead, before adapting" in out
    for name in ("recovery.png", "recovery.txt"):
        assert os.path.isfile(os.path.join(result["run_dir"], name))

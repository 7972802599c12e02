"""The single-file IPPO example: its GAE against values computed by hand, and a tiny run."""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
import ippo_faulty_ant  # noqa: E402


def test_gae_bootstraps_truncation_and_stops_at_episode_ends():
    # one copy, 3 steps: step 0 goes on, step 1 ends its episode by truncation (bootstrap from the
    # last state's value 5), step 2 ends the next episode by termination (no bootstrap)
    rewards = np.array([[1.0], [2.0], [3.0]])
    values = np.array([[0.5], [1.0], [2.0]])
    next_values = np.array([[1.0], [5.0], [9.0]])
    terminated = np.array([[0.0], [0.0], [1.0]])
    ends = np.array([[0.0], [1.0], [1.0]])
    g, lam = 0.9, 0.8
    a2 = 3.0 - 2.0  # terminal: r - V
    a1 = 2.0 + g * 5.0 - 1.0  # truncated: bootstraps from the last state, nothing from step 2
    a0 = (1.0 + g * 1.0 - 0.5) + g * lam * a1
    advantages = ippo_faulty_ant.gae(rewards, values, next_values, terminated, ends, g, lam)
    np.testing.assert_allclose(advantages[:, 0], [a0, a1, a2])


def test_trains_through_the_fault(capsys):
    returns = ippo_faulty_ant.main(["--tiny"])  # 2048 steps, 2 copies
    out = capsys.readouterr().out
    assert "leg_1 dead from now on" in out and "update 8/8" in out
    assert returns and all(np.isfinite(returns))
    with pytest.raises(SystemExit):
        ippo_faulty_ant.main(["--copies", "x"])

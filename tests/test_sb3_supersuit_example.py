"""The SB3 + SuperSuit example (PettingZoo's tutorial recipe) at a tiny budget, leg dying halfway."""

import os
import sys

import pytest

pytest.importorskip("supersuit", reason="SuperSuit is not installed (pip install -e '.[test]')")
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
import sb3_supersuit  # noqa: E402


def test_trains_through_supersuit_and_the_leg_dies_halfway(capsys):
    # 2 copies x 8 episodes of 100 steps: the env's schedule kills leg_1 from each copy's 5th
    # training episode on, so exactly half of every copy's episodes are faulty
    result = sb3_supersuit.main(["--tiny"])  # 1600 steps, 2 copies: 4 rollouts
    assert result["train_episodes"] == {"healthy": 2 * 4, "faulty": 2 * 4}
    assert result["fault"] == "dead(leg_1, start_episode=5)"
    for key in ("train_before_fault", "train_after_fault", "eval_healthy", "eval_faulty"):
        assert result[key] == result[key]  # a number, not NaN
    # the dead leg changes the evaluated behaviour of the same policy
    assert result["eval_healthy"] != result["eval_faulty"]
    assert "8 slots (2 copies x 4 legs)" in capsys.readouterr().out


def test_a_budget_that_is_not_positive_is_one_clear_error(capsys):
    with pytest.raises(SystemExit):
        sb3_supersuit.main(["--steps", "0", "--copies", "2"])
    assert "--steps must be positive" in capsys.readouterr().err

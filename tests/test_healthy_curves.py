"""The healthy-curve study's plateau rule and its per-learner curves (benchmarks/healthy_curves.py),
on hand-made curves whose answers are worked out here."""

import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))
import healthy_curves as H  # noqa: E402

STEPS = [100 * (k + 1) for k in range(10)]


def test_a_flat_curve_has_its_plateau_where_it_reaches_90_percent_of_its_end():
    values = [10, 40, 80, 91, 95, 99, 100, 100, 101, 99]  # last fifth 100, the one before 100
    p = H.plateau(STEPS, values)
    assert p["flat"] and p["final"] == 100 and p["previous_fifth"] == 100
    assert p["plateau_step"] == 400  # 91 >= 0.9 * 100 at the 4th point


def test_a_curve_still_rising_at_its_end_has_no_plateau():
    values = [10, 20, 30, 40, 50, 60, 70, 80, 90, 100]  # last fifth 95, the one before 75: +27%
    p = H.plateau(STEPS, values)
    assert not p["flat"] and p["plateau_step"] is None and p["final"] == 95 and p["previous_fifth"] == 75
    # within the tolerance (5% of the final): flat
    assert H.plateau(STEPS, [1, 2, 3, 4, 5, 6, 96, 96, 100, 100])["flat"]
    assert not H.plateau(STEPS, [1, 2, 3, 4, 5, 6, 94, 94, 100, 100])["flat"]


def test_a_curve_needs_ten_points():
    with pytest.raises(ValueError, match="at least 10"):
        H.plateau(STEPS[:9], list(range(9)))


def test_runs_of_one_learner_and_two_lengths_are_two_curves():
    pytest.importorskip("rliable")
    grid = lambda total: {"total_steps": total, "eval_every": 100, "eval_episodes": 1}  # noqa: E731
    runs = [{"algo": "happo", "seed": s, "grid": grid(1000), "steps": STEPS, "returns": [float(s)] * 10}
            for s in (0, 1, 2)]
    runs.append({"algo": "happo", "seed": 0, "grid": grid(2000), "steps": [200 * (k + 1) for k in range(10)],
                 "returns": [5.0] * 10})
    out = H.summarise(runs)
    assert set(out) == {"happo", "happo@1000"}  # the longest run keeps the learner's name
    assert out["happo@1000"]["seeds"] == [0, 1, 2] and out["happo@1000"]["curve"][0]["iqm"] == pytest.approx(1.0)
    assert out["happo"]["seeds"] == [0] and out["happo"]["curve"][-1] == {"step": 2000, "iqm": 5.0, "low": None,
                                                                           "high": None}

"""A fault run against its healthy continuation (baselines.counterfactual), on hand-made curves
whose every measure is worked out here by hand."""

import pytest

from baselines import counterfactual as C

HEALTHY = {"current": {400: 10.0, 800: 20.0, 1200: 30.0, 1600: 40.0},
           "dead(leg_1)": {400: 4.0, 800: 6.0, 1200: 8.0, 1600: 9.0}}
#: continued from 800 with the leg dead; its own evaluations after that, one step (1400) the healthy run lacks
#: (and one at the fault step itself, as a run evaluated at its start would have: not after the fault)
FAULT = {"current": {800: 7.0, 1200: 15.0, 1400: 99.0, 1600: 37.0}}


def test_measures_at_the_matched_steps_after_the_fault():
    e = C.fault_effects(FAULT, HEALTHY, 800, "dead(leg_1)")
    assert e["steps"] == [1200, 1600]  # 1400: the healthy run was not evaluated there; 800 is the fault's
    assert e["shortfall"] == [30 - 15, 40 - 37]
    assert e["relative"] == [pytest.approx(0.5), pytest.approx(37 / 40)]
    assert e["adaptation"] == [15 - 8, 37 - 9]
    assert e["immediate_cost"] == 20 - 6  # the healthy policy at 800, with the leg dead
    assert e["recovery"] == 800 and e["recovered"]  # 37 >= 0.9 * 40 at 1600, 800 steps after the fault
    assert C.fault_effects(FAULT, HEALTHY, 800, "dead(leg_1)", fraction=0.5)["recovery"] == 400  # 15 = 0.5 * 30
    assert C.at_step(e, "relative", 1600) == pytest.approx(0.925) and C.at_step(e, "shortfall", 1400) is None


def test_no_recovery_within_the_run_and_a_non_positive_healthy_return():
    healthy = {"current": {800: 5.0, 1200: -1.0, 1600: 10.0}, "dead(leg_1)": {800: 1.0, 1200: 0.0, 1600: 2.0}}
    e = C.fault_effects({"current": {1200: -3.0, 1600: 8.9}}, healthy, 800, "dead(leg_1)")
    assert e["relative"] == [None, pytest.approx(0.89)]
    assert e["recovery"] is None and not e["recovered"]  # 8.9 < 9.0
    assert C.fault_effects({"current": {1200: -3.0, 1600: 8.9}}, healthy, 800, "dead(leg_1)",
                           fraction=0.85)["recovery"] == 800


def test_without_the_fault_condition_only_the_healthy_comparison_is_made():
    e = C.fault_effects(FAULT, {"current": HEALTHY["current"]}, 800, None)
    assert e["steps"] == [1200, 1600] and e["shortfall"] == [15, 3]
    assert e["adaptation"] is None and e["immediate_cost"] is None and C.at_step(e, "adaptation", 1200) is None


def test_missing_conditions_and_steps_say_so():
    with pytest.raises(ValueError, match="under 'dead.leg_2.'"):
        C.fault_effects(FAULT, HEALTHY, 800, "dead(leg_2)")
    with pytest.raises(ValueError, match="share no evaluation step after 1600"):
        C.fault_effects(FAULT, HEALTHY, 1600, "dead(leg_1)")
    with pytest.raises(ValueError, match="fraction"):
        C.fault_effects(FAULT, HEALTHY, 800, "dead(leg_1)", fraction=0)
    with pytest.raises(ValueError, match="Unknown measure"):
        C.at_step(C.fault_effects(FAULT, HEALTHY, 800, "dead(leg_1)"), "ratio", 1200)
    e = C.fault_effects(FAULT, {**HEALTHY, "current": {k: v for k, v in HEALTHY["current"].items() if k != 800}},
                        800, "dead(leg_1)")
    assert e["immediate_cost"] is None


def test_the_drivers_csv_is_read_by_condition_and_step(tmp_path):
    path = tmp_path / "evaluations.csv"
    path.write_text("env_step,episode,condition,mean_return,std_return,episodes\n"
                    "400,4,current,1.5,0.1,2\n400,4,dead(leg_1),0.5,0.1,2\n800,8,current,2.5,0.1,2\n"
                    "800,8,current,2.5,0.1,2\n")  # the final evaluation repeats the last periodic one
    assert C.read_evaluations(str(path)) == {"current": {400: 1.5, 800: 2.5}, "dead(leg_1)": {400: 0.5}}
    path.write_text("env_step,episode,condition,mean_return,std_return,episodes\n400,4,current,nan,0,2\n")
    with pytest.raises(ValueError, match="non-finite"):
        C.read_evaluations(str(path))

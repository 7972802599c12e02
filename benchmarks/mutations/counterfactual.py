"""Mutants of the counterfactual measures (``baselines/counterfactual.py``): a fault run against
its healthy continuation at matched evaluation steps. Killed by ``tests/test_counterfactual.py``
(hand-made curves)."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from mutation import Mutant  # noqa: E402

CF = "baselines/counterfactual.py"
T = "tests/test_counterfactual.py"


def t(*names):
    return tuple(f"{T}::{n}" for n in names)


MUTATIONS = [
    Mutant("cf-steps-include-the-fault-step", "counterfactual", CF,
           "if s > fault_step and s in h", "if s >= fault_step and s in h",
           t("test_measures_at_the_matched_steps_after_the_fault")),
    Mutant("cf-steps-not-matched", "counterfactual", CF,
           "if s > fault_step and s in h and (hf is None or s in hf))", "if s > fault_step)",
           t("test_measures_at_the_matched_steps_after_the_fault")),
    Mutant("cf-shortfall-reversed", "counterfactual", CF,
           "shortfall = [h[s] - f[s] for s in steps]", "shortfall = [f[s] - h[s] for s in steps]",
           t("test_measures_at_the_matched_steps_after_the_fault")),
    Mutant("cf-adaptation-against-healthy", "counterfactual", CF,
           "adaptation = [f[s] - hf[s] for s in steps]", "adaptation = [f[s] - h[s] for s in steps]",
           t("test_measures_at_the_matched_steps_after_the_fault")),
    Mutant("cf-relative-of-non-positive", "counterfactual", CF,
           "if h[s] > 0 else None", "if h[s] != 0 else None",
           t("test_no_recovery_within_the_run_and_a_non_positive_healthy_return")),
    Mutant("cf-recovery-fraction-ignored", "counterfactual", CF,
           "if f[s] >= fraction * h[s]", "if f[s] >= RECOVERY_FRACTION * h[s]",
           t("test_no_recovery_within_the_run_and_a_non_positive_healthy_return")),
    Mutant("cf-recovery-strict", "counterfactual", CF,
           "if f[s] >= fraction * h[s]", "if f[s] > fraction * h[s]",
           t("test_measures_at_the_matched_steps_after_the_fault")),
    Mutant("cf-recovery-absolute-step", "counterfactual", CF,
           "recovery = next((s - fault_step for s", "recovery = next((s for s",
           t("test_measures_at_the_matched_steps_after_the_fault")),
    Mutant("cf-immediate-cost-at-the-first-matched-step", "counterfactual", CF,
           "immediate = h[fault_step] - hf[fault_step]", "immediate = h[steps[0]] - hf[steps[0]]",
           t("test_measures_at_the_matched_steps_after_the_fault")),
    Mutant("cf-nan-returns-kept", "counterfactual", CF,
           "if not math.isfinite(value):", "if False:",
           t("test_the_drivers_csv_is_read_by_condition_and_step")),
]

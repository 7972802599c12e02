"""Mutants of the robustness benchmark: the suite's rule and scores (``pz_faultyrobots/suite.py``),
playing, scoring and the worst-case search (``baselines/robustness.py``). Killed by
``tests/test_robustness.py`` (the rule written out, single-env loops, IQMs by hand, SB3's own
predict, a replayed worst case)."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from mutation import Mutant  # noqa: E402

S = "pz_faultyrobots/suite.py"
R = "baselines/robustness.py"
T = "tests/test_robustness.py"


def t(*names):
    return tuple(f"{T}::{n}" for n in names)


SUITE = t("test_standard_v1_holds_every_kind_on_every_leg_and_the_pairs", "test_standard_v1_is_frozen")
PLAY = t("test_play_equals_single_envs_with_common_seeds_across_chunks",
         "test_play_counts_each_copys_first_episode_only")
SCORE = t("test_score_is_the_iqm_of_the_test_split_by_hand")

D = "baselines/common/driver.py"
FP = "baselines/common/faultspec.py"
POOL = ("tests/test_fault_pool.py::test_every_episode_runs_under_its_drawn_condition_from_its_reset",)
ME = "baselines/marl_eval.py"
MARL_EVAL = ("tests/test_marl_eval.py::test_an_experiment_archive_exports_an_arm_per_task_and_its_root_the_same",
             "tests/test_marl_eval.py::test_a_trials_arm_names_its_faults_parent_and_repair")

MUTATIONS = [
    Mutant("pool-window-never-moves", "robustness", D,
           "                self._pool_next[c] += 1\n", "", POOL),
    Mutant("pool-next-episode-not-scheduled", "robustness", FP,
           "for e in (episode, episode + 1) for f in", "for e in (episode,) for f in", POOL),
    Mutant("pool-same-draw-every-copy", "robustness", FP,
           "np.random.default_rng([self.seed, 0x9F, copy, episode])", "np.random.default_rng([self.seed, 0x9F, episode])",
           ("tests/test_fault_pool.py::test_the_draw_is_a_pure_function_and_the_schedule_holds_two_episodes",)),
    Mutant("schedule-always-redraws", "robustness", "pz_faultyrobots/faults.py",
           "        if episode >= 0 and not unchanged:", "        if episode >= 0:",
           ("tests/test_fault_pool.py::test_a_schedule_changing_only_later_episodes_keeps_this_episodes_draws",)),
    Mutant("pool-start-ignores-resume", "robustness", D,
           "            self._pool_next = [int(e) + 1 for e in episodes]", "            self._pool_next = [0 for e in episodes]",
           ("tests/test_fault_pool.py::test_a_resumed_fault_aware_run_continues_exactly",)),
    Mutant("suite-held-out-leg-shifted", "robustness", S,
           "held_out = LEGS[k % len(LEGS)]", "held_out = LEGS[(k + 1) % len(LEGS)]", SUITE),
    Mutant("suite-pairs-held-out-all", "robustness", S,
           'split = "test" if pair in HELD_OUT_PAIRS else "train"', 'split = "test"', SUITE),
    Mutant("suite-one-level-as-mild", "robustness", S,
           "start=1 if len(magnitudes) == 3 else 3", "start=1", SUITE),
    Mutant("severity-weak-unscaled", "robustness", S,
           "s = (1.0 - m) / (1.0 - severe)", "s = 1.0 - m", t("test_severity_scores_by_hand")),
    Mutant("severity-factor-one-sided", "robustness", S,
           "s = abs(math.log(m)) / abs(math.log(severe))", "s = math.log(m) / math.log(severe)",
           t("test_severity_scores_by_hand")),
    Mutant("play-seeds-per-copy", "robustness", R,
           "venv._seeds = [seed + i for _, i in chunk for _ in range(n)]",
           "venv._seeds = [seed + c for c in range(len(chunk)) for _ in range(n)]", PLAY),
    Mutant("play-counts-later-episodes", "robustness", R,
           "total += np.where(live, np.asarray(rewards).reshape(len(chunk), n).mean(axis=1), 0.0)",
           "total += np.asarray(rewards).reshape(len(chunk), n).mean(axis=1)", PLAY),
    Mutant("play-faults-on-one-copy", "robustness", R,
           "batched.set_faults(list(conditions[j]), copies=copies)",
           "batched.set_faults(list(conditions[j]), copies=copies[:1])", PLAY),
    Mutant("score-over-all-splits", "robustness", R,
           'test = [r["normalised"] for r in rows if r["split"] == "test" and r["normalised"] is not None]',
           'test = [r["normalised"] for r in rows if r["normalised"] is not None]', SCORE),
    Mutant("normalised-by-difference", "robustness", R,
           "return mean / healthy if healthy > 0 else None", "return mean - healthy if healthy > 0 else None", SCORE),
    Mutant("iqm-is-mean", "robustness", R,
           "return float(trim_mean(np.asarray(values, dtype=float).reshape(-1), 0.25))",
           "return float(np.mean(np.asarray(values, dtype=float)))",
           SCORE + t("test_learners_interval_is_rliable_over_policies")),
    Mutant("worst-keeps-the-best", "robustness", R,
           "mean, faults, how = min(candidates, key=lambda c: c[0])",
           "mean, faults, how = max(candidates, key=lambda c: c[0])", t("test_worst_case_is_the_lowest_candidate_and_replays")),
    Mutant("worst-budget-unchecked", "robustness", R,
           "if sum(severity_of(f) for f in faults) <= budget + 1e-9:", "if True:",
           t("test_worst_case_is_the_lowest_candidate_and_replays")),
    Mutant("worst-rounding-overspends", "robustness", R,
           'milder_up = kind in ("weak", "friction")', 'milder_up = kind in ("mass", "damping")',
           t("test_worst_case_is_the_lowest_candidate_and_replays")),
    Mutant("callable-actions-misassigned", "robustness", R,
           "            out[:, i, :size] = action", "            out[:, n - 1 - i, :size] = action", PLAY),
    Mutant("plain-sb3-without-indicator", "robustness", R,
           "body = np.concatenate([body, np.tile(np.eye(self.n, dtype=np.float32), (len(rows) // self.n, 1))], axis=1)",
           "body = np.concatenate([body, np.zeros((len(rows), self.n), dtype=np.float32)], axis=1)",
           t("test_a_plain_sb3_model_acts_as_sb3_predicts")),
    Mutant("tensordict-agents-swapped", "robustness", R,
           "return {a: out[group, action_key][:, i].numpy() for group, agents in group_map.items()",
           "return {a: out[group, action_key][:, -1 - i].numpy() for group, agents in group_map.items()",
           ("tests/test_torchrl_example.py::test_a_torchrl_policy_as_a_robustness_callable_acts_as_torchrl_does",)),
    # the marl-eval export of experiments (tests/test_marl_eval.py, against the archive's own CSVs)
    Mutant("marl-eval-arm-without-parent", "robustness", ME,
           "    if trial.get(\"parent\"):\n", "    if False:\n", MARL_EVAL),
    Mutant("marl-eval-arm-without-repair", "robustness", ME,
           "        arm += \" repaired\"", "        arm += \"\"", MARL_EVAL),
    Mutant("marl-eval-arm-drops-the-task", "robustness", ME,
           "    task = f\"{task}__{arm}\" if arm else task", "    task = task", MARL_EVAL),
    Mutant("marl-eval-last-step-only", "robustness", ME,
           "        for i, row in enumerate(evaluations):", "        for i, row in enumerate(evaluations[-1:]):", MARL_EVAL),
    Mutant("marl-eval-learning-seeds-reversed", "robustness", ME,
           "for seed, value in zip(settings[\"seeds\"], entry[\"eval\"])}",
           "for seed, value in zip(settings[\"seeds\"][::-1], entry[\"eval\"])}",
           ("tests/test_marl_eval.py::test_a_learning_benchmark_file_exports_each_seeds_final_evaluation",)),
    Mutant("marl-eval-curves-runs-merged", "robustness", ME,
           "algo = r[\"algo\"] if total == longest[r[\"algo\"]] else f\"{r['algo']}@{total}\"",
           "algo = r[\"algo\"]",
           ("tests/test_marl_eval.py::test_a_curves_file_exports_every_evaluation_and_names_shorter_runs",)),
]

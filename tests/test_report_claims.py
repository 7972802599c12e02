"""The experiment report's metrics, statistics and claim wiring against answers known by hand.

Every section's claims are checked on hand-made trial tables (a fake experiment whose curves are
built so that the right verdict is known, and so that the plausible wrong wirings — the arguments
of a claim swapped, the earlier fault read for the later, the first window for the last, the
before/after windows of unequal span, paired arms tested as independent, a family left
uncorrected or holding a reference line — give another verdict or another number); the p-values
against every sign pattern or split enumerated here, Holm's adjusted p-values by hand; the
statistics against counting and trimming by hand; the trial reading against a tiny directory. No
training, no env runs."""

import csv
import dataclasses
import functools
import itertools
import json
import os
import re

import numpy as np
import pytest

from baselines import claims as C
from baselines import report as R

pytest.importorskip("rliable", reason="the experiments extra (rliable) is not installed")

WINDOW = 4
SEEDS = range(10)  # 10 paired seeds: the least p is 2/1024, so a family of a few claims can decide
#: a paired difference per seed whose sign-flip p (0.041, counted below) decides a claim alone but
#: not two such claims under Holm's correction (2 x 0.041 > 0.05)
BORDER = np.array([1.0, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, 2.0, 1.0, -2.0])


@pytest.fixture(autouse=True)
def _fast(monkeypatch, tmp_path):
    """Fewer bootstrap draws for the table cells, and no figures (the claims do not read them)."""
    monkeypatch.setattr(R, "iqm_ci", functools.partial(R.iqm_ci, reps=200))
    for name in ("_curves_figure", "_paths_figure", "_profile_figure", "_bars_figure"):
        monkeypatch.setattr(R, name, lambda path, *a, **k: path)


def _fake(tmp_path, name, parts, histories, budget, results=None, begun=None, algos=("a",), seeds=SEEDS):
    """An :class:`Experiment` without a directory: its plan's parts, each trial's whole training
    history ``(env steps, returns)`` and evaluation, and the step each trial began at."""
    exp = object.__new__(R.Experiment)
    exp.path, exp.root = str(tmp_path), str(tmp_path)
    exp.plan = {"experiment": name, "parts": parts, "trials": {p["trial"]: {} for p in parts}}
    exp.name, exp.algos, exp.seeds, exp.missing = name, list(algos), list(seeds), []
    exp.budget = {"name": "hand", "eval_episodes": 1, **budget}
    exp.results = results or {p["trial"]: _result(algo=p["algo"]) for p in parts}
    exp._history = {t: (np.asarray(s, dtype=float), np.asarray(r, dtype=float)) for t, (s, r) in histories.items()}
    begun = begun or {}
    exp.begun = lambda tid: begun.get(tid, 0)
    return exp


def _result(distance=1.0, algo="a"):
    end = {"distances": [distance], "ctrl_costs": [0.1], "returns": [1.0], "paths": [None]}
    return {"evaluation": {"end": end, "before": end, "after": end}, "env_steps_per_s": 100.0, "wall_s": 1.0,
            "trial": {"algo": algo}}


def _steps(end, start=0):
    """Episodes of 10 env steps ending after ``start`` up to ``end``."""
    return np.arange(start + 10, end + 1, 10)


def _cells(text, *prefix):
    """The cells of the table row whose first cells are ``prefix``."""
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[:len(prefix)] == list(prefix):
            return cells
    raise AssertionError(f"no row {prefix} in\n{text}")


_RESULT = re.compile(
    r"mean difference (?P<effect>-?[\d.]+) \[(?P<low>-?[\d.]+), (?P<high>-?[\d.]+)\], "
    r"P\(improvement\) (?P<poi>[\d.]+), p = (?P<p>[\d.e-]+)(?:, Holm p = (?P<holm>[\d.e-]+|n/a))?, "
    r"(?P<seeds>\d+ paired seeds|\d+ vs \d+ seeds)(?:: \*\*(?P<verdict>[^*]+)\*\*| \((?P<reference>[^)]*)\))")


def _line(text, start):
    """The claim line of ``text`` beginning ``- start``, read: its numbers and its verdict."""
    lines = [x for x in text.splitlines() if x.startswith("- " + start)]
    assert len(lines) == 1, (start, text)
    m = _RESULT.search(lines[0])
    assert m, lines[0]
    out = m.groupdict()
    for key in ("effect", "low", "high", "poi", "p"):
        out[key] = float(out[key])
    out["holm"] = None if out["holm"] in (None, "n/a") else float(out["holm"])
    out["text"] = lines[0]
    return out


def _sign_flip_p(d):
    """Two-sided sign-flip p of the mean of ``d``: the share of all 2^n sign patterns whose |sum|
    reaches the observed one."""
    d = np.asarray(d, dtype=float)
    signs = np.array(list(itertools.product((1.0, -1.0), repeat=d.size)))
    return float(np.mean(np.abs(signs @ d) >= abs(d.sum()) - 1e-9))


def _split_p(x, y):
    """Two-sample permutation p of the difference in means: the share of all C(n + m, n) splits
    of the pooled values whose |difference| reaches the observed one."""
    pooled, n = np.concatenate([x, y]).astype(float), len(x)
    members = np.array(list(itertools.combinations(range(pooled.size), n)))
    in_x = np.zeros((len(members), pooled.size), dtype=bool)
    np.put_along_axis(in_x, members, True, axis=1)
    sums = in_x @ pooled
    diffs = sums / n - (pooled.sum() - sums) / (pooled.size - n)
    return float(np.mean(np.abs(diffs) >= abs(np.mean(x) - np.mean(y)) - 1e-9))


def _trimmed(values):
    """rliable's IQM by hand: drop the lowest and highest quarter (rounded down) of the sorted values."""
    values = np.sort(np.asarray(values, dtype=float))
    cut = len(values) // 4
    return float(values[cut:len(values) - cut].mean())


# -- metrics ---------------------------------------------------------------------------------------
def test_the_windows_after_a_fault_are_as_long_as_before():
    """``first`` is the mean of exactly ``window`` episodes after the fault (as ``pre`` is of
    ``window`` before), ``final`` of the last ``window``, and the censoring count is the after side's."""
    m = R.fault_metrics([10.0] * 4, [2.0] * 4 + [20.0] * 4, window=4)
    assert (m["pre"], m["first"], m["drop"], m["final"]) == (10.0, 2.0, 8.0, 20.0)
    assert m["episodes_after"] == 8 and m["final_ratio"] == 2.0


def test_a_zero_pre_fault_return_defines_no_recovery():
    """Recovery to 90% of a pre-fault return of 0 would be reached by any curve: undefined, as for
    a negative one, and no ratio to it."""
    m = R.fault_metrics([0.0] * 4, [1.0] * 4, window=4)
    assert m["recovery"] is None and not m["recovery_defined"] and m["final_ratio"] is None


class _Curve:
    """A fake experiment with one trial: episodes ending every 10 env steps."""

    def __init__(self, returns):
        self.returns = np.asarray(returns, dtype=float)

    def history(self, tid):
        return np.arange(10, 10 * len(self.returns) + 1, 10), self.returns


def test_the_episode_ending_at_the_fault_step_is_before_it():
    """The episode that ends at env step ``at`` was played healthy: it is in the pre-fault window."""
    exp = _Curve([0, 0, 0, 4, 8, 1, 1])  # steps 10..70, the fault at 50
    m = R._fault_metrics_by_seed(exp, {0: "t"}, 50, window=2)[0]
    assert m["pre"] == 6.0 and m["first"] == 1.0 and m["episodes_after"] == 2


def test_exactly_a_window_of_episodes_on_each_side_is_enough():
    exp = _Curve([5, 5, 1, 1])  # 2 episodes before the fault at 20, 2 after
    assert R._fault_metrics_by_seed(exp, {3: "t"}, 20, window=2)[3]["drop"] == 4.0
    assert R._fault_metrics_by_seed(exp, {3: "t"}, 20, window=3) == {}


def _write_run(path, rows, config=None, faults=None):
    os.makedirs(path)
    with open(os.path.join(path, "config.json"), "w") as f:
        json.dump(config or {}, f)
    with open(os.path.join(path, "episodes.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["env_step", "return"])
        w.writerows(rows)
    if faults is not None:
        with open(os.path.join(path, "trainer_faults.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["env_step", "episode", "fault"])
            w.writerows([s, 0, "dead(leg_1)"] for s in faults)


@pytest.fixture
def continued(tmp_path):
    """An experiment root with a parent run (episodes ending at 10..50) and a child continuing the
    parent's step-30 checkpoint (episodes ending at 40..60), the checkpoint path from another machine."""
    root = tmp_path / "root"
    _write_run(str(root / "trials" / "parent"), [(10, 1.0), (20, 2.0), (30, 3.0), (40, 99.0), (50, 99.0)])
    config = {"resumed_from": "/elsewhere/trials/parent/checkpoints/step_30.zip", "resumed_counters": {"env_step": 30}}
    _write_run(str(root / "trials" / "child"), [(40, 4.0), (50, 5.0), (60, 6.0)], config)
    exp_dir = root / "exp"
    exp_dir.mkdir()
    plan = {"experiment": "malfunction", "budget": {"name": "hand"}, "algos": ["a"], "seeds": [0],
            "trials": {"parent": {}, "child": {}, "absent": {}}, "parts": [
                {"trial": "parent", "algo": "a", "seed": 0, "arm": "healthy"},
                {"trial": "child", "algo": "a", "seed": 0, "arm": "malfunction"},
                {"trial": "absent", "algo": "a", "seed": 0, "arm": "malfunction"}]}
    (exp_dir / "plan.json").write_text(json.dumps(plan))
    for tid in ("parent", "child"):
        (root / "trials" / tid / "trial.json").write_text(json.dumps({"id": tid}))
    return root


def test_a_continued_run_s_history_takes_the_parent_up_to_the_step_it_continued_from(continued):
    steps, returns = R.history(str(continued), str(continued / "trials" / "child"))
    np.testing.assert_array_equal(steps, [10, 20, 30, 40, 50, 60])
    np.testing.assert_array_equal(returns, [1, 2, 3, 4, 5, 6])


def test_a_trial_s_own_curve_starts_after_the_step_it_continued_from(continued):
    exp = R.Experiment(str(continued / "exp"))
    assert exp.missing == ["absent"] and [p["trial"] for p in exp.parts(arm="malfunction")] == ["child"]
    steps, returns = exp.own_curve("child")
    np.testing.assert_array_equal(steps, [10, 20, 30])  # env steps since the trial began at 30
    np.testing.assert_array_equal(returns, [4, 5, 6])
    np.testing.assert_array_equal(exp.own_returns("parent"), [1, 2, 3, 99, 99])


def test_the_fault_step_is_the_run_s_own_last_fault(continued):
    """Rows before the step the run began at are its parent's faults, carried over; one fired at
    that very step (a fault at N on a run continued from N) is the run's own."""
    child = continued / "trials" / "child"
    with open(child / "trainer_faults.csv", "w") as f:
        f.write("env_step,episode,fault\n20,2,dead(leg_2)\n30,3,dead(leg_1)\n")
    assert R.fault_step(str(child)) == 30
    with open(child / "trainer_faults.csv", "a") as f:
        f.write("45,4,dead(leg_3)\n")
    assert R.fault_step(str(child)) == 45
    with open(child / "trainer_faults.csv", "w") as f:
        f.write("env_step,episode,fault\n20,2,dead(leg_2)\n")
    assert R.fault_step(str(child)) is None


def test_a_fault_fired_by_a_killed_attempt_is_the_trial_s_own(continued):
    """The trial began at 30 (continuing its parent); its first attempt (kept as ``child.part1``)
    fired the fault at 30 and was killed; the run that continues that attempt's step-50 checkpoint
    lists the fault among those carried over: it is still the trial's, not the parent's."""
    trials = continued / "trials"
    os.rename(trials / "child", trials / "child.part1")
    config = {"resumed_from": str(trials / "child.part1" / "checkpoints" / "step_50.zip"),
              "resumed_counters": {"env_step": 50}}
    _write_run(str(trials / "child"), [(60, 6.0)], config, faults=[20, 30])
    assert R.fault_step(str(trials / "child")) == 30
    steps, returns = R.history(str(continued), str(trials / "child"))  # parent to 30, attempt 1 to 50, then its own
    np.testing.assert_array_equal(steps, [10, 20, 30, 40, 50, 60])
    np.testing.assert_array_equal(returns, [1, 2, 3, 4, 5, 6])


# -- statistics by hand ----------------------------------------------------------------------------
def test_iqm_by_hand():
    """A 25% trimmed mean: nothing trimmed below 4 values, one each side of 7."""
    assert R.iqm([3.0, 1.0, 2.0]) == 2.0
    assert R.iqm([100.0, 1.0, 8.0, 2.0, 3.0, 4.0, 7.0]) == pytest.approx((2 + 3 + 4 + 7 + 8) / 5)


def test_bootstrap_intervals_contain_the_estimate_and_exclude_what_the_seeds_rule_out():
    point, low, high = R.iqm_ci([1.0, 2.0, 3.0, 4.0, 100.0], reps=500)
    assert low < point == 3.0 < high < 100  # resampling the seeds moves the IQM both ways
    point, low, high = R.iqm_ci([10.0, 11.0, 12.0, 13.0, 14.0], reps=500)
    assert 10.0 <= low < 12.0 == point < high <= 14.0


def test_a_paired_claim_tests_the_seeds_both_arms_have():
    """"front-left worse than hind leg" is paired (both legs' runs continue one healthy
    checkpoint): the sign-flip test over the seeds with both values, a ``None`` left out."""
    claims = {}
    x = {0: 3.0, 1: 5.0, 2: 4.0, 3: None, 4: 9.0, 5: 2.0, 6: 7.0}
    y = {0: 1.0, 1: 2.0, 2: 4.5, 3: 0.0, 4: 1.0, 5: 0.5, 6: 1.0, 9: 100.0}  # seed 3's x missing; 9 has no x
    name = "front-left worse than hind leg (a)"
    assert R._claim(claims, name, x, y) == name and list(claims) == [name]
    t = claims[name]
    d = [3 - 1, 5 - 2, 4 - 4.5, 9 - 1, 2 - 0.5, 7 - 1]  # seeds 0, 1, 2, 4, 5, 6
    assert (t.kind, t.n, t.m) == ("paired", 6, 6)
    assert t.effect == pytest.approx(np.mean(d)) and t.p == pytest.approx(_sign_flip_p(d))
    assert t.poi == pytest.approx(5 / 6) and t.low <= t.effect <= t.high
    assert t.min_p == pytest.approx(2 / 2 ** 6)


def test_an_unpaired_claim_tests_each_arm_s_own_seeds():
    """"healthy pre-training beats training with the fault" compares runs of no common
    checkpoint: the two-sample test over each arm's own seeds, not only the seeds both have."""
    claims = {}
    x = {0: 8.0, 1: 7.5, 2: None, 3: 9.0, 4: 6.0}
    y = {2: 5.0, 3: 7.0, 4: 6.5, 5: 4.0, 6: 5.5, 7: 3.0, 8: None}
    name = "healthy pre-training beats training with the fault (a, leg_1)"
    assert R._claim(claims, name, x, y) == name
    t = claims[name]
    xs, ys = [8.0, 7.5, 9.0, 6.0], [5.0, 7.0, 6.5, 4.0, 5.5, 3.0]
    assert (t.kind, t.n, t.m) == ("unpaired", 4, 6)
    assert t.effect == pytest.approx(np.mean(xs) - np.mean(ys)) and t.p == pytest.approx(_split_p(xs, ys))
    wins = sum((a > b) + 0.5 * (a == b) for a in xs for b in ys)
    assert t.poi == pytest.approx(wins / 24)


def test_a_claim_needs_two_seeds_and_a_name_in_the_registry():
    """Below 2 seeds (pairs, or in either arm) nothing is entered; 2 are entered (their verdict is
    then "too few seeds", but the page shows the comparison)."""
    claims = {}
    assert R._claim(claims, "front-left worse than hind leg (a)", {0: 1.0, 1: None}, {0: 0.0, 1: 0.0}) is None
    assert R._claim(claims, "4x2 beats 2x4 (a)", {0: 1.0, 1: 2.0}, {0: 0.0}) is None
    assert claims == {}
    assert R._claim(claims, "front-left worse than hind leg (a)", {0: 1.0, 1: 3.0}, {0: 0.0, 1: 0.0})
    assert R._claim(claims, "4x2 beats 2x4 (a)", {0: 1.0, 1: 2.0}, {5: 0.0, 6: 1.0, 7: 0.5})
    assert [(t.n, t.m) for t in claims.values()] == [(2, 2), (2, 3)]
    with pytest.raises(ValueError, match="valid: "):
        R._claim(claims, "front-left better than hind leg (a)", {0: 1.0, 1: 2.0}, {0: 0.0, 1: 0.0})


def test_curves_bin_by_env_step_and_carry_the_last_value_over_empty_bins():
    """Bins (0, 10], (10, 20], (20, 30]: an episode ending on an edge falls in the bin it closes."""
    x, m = R.binned_curves([(np.array([5.0, 10.0, 25.0, 30.0]), np.array([1.0, 3.0, 5.0, 7.0]))], 30, bins=3)
    np.testing.assert_array_equal(x, [5, 15, 25])
    np.testing.assert_array_equal(m, [[2.0, 2.0, 6.0]])
    _, m = R.binned_curves([(np.array([25.0]), np.array([4.0]))], 30, bins=3)
    np.testing.assert_array_equal(m, [[4.0, 4.0, 4.0]])


def test_a_curve_band_is_the_iqm_of_each_column_inside_its_interval():
    matrix = np.array([[0.0, 5.0], [1.0, 5.0], [2.0, 5.0], [100.0, 5.0]])  # 4 seeds x 2 points
    mid, low, high = R.curve_band(matrix, reps=300)
    np.testing.assert_allclose(mid, [1.5, 5.0])  # the middle two of four
    assert np.all(low <= mid) and np.all(mid <= high) and low[0] < high[0] and low[1] == high[1] == 5.0


def test_a_never_recovered_run_counts_all_its_episodes_after_the_fault():
    """Censored at the episodes it had: IQM of [10, 12, 14, 50, 60] is (12 + 14 + 50) / 3; a run
    with no positive pre-fault return has no recovery to count."""
    ms = [{"recovery_defined": True, "recovery": r, "episodes_after": n} for r, n in
          ((10, 70), (12, 70), (14, 70), (None, 50), (None, 60))]
    ms.append({"recovery_defined": False, "recovery": None, "episodes_after": 1})
    cell = R._recovery_cell(ms)
    assert cell.startswith(f"{(12 + 14 + 50) / 3:.2f} [") and cell.endswith("(3/5 recovered)")
    assert R._recovery_cell(ms[-1:]) == "n/a"


# -- each section's claims on hand-made trials -----------------------------------------------------
def _malfunction(tmp_path, seeds=SEEDS):
    """T = 1000 env steps, faults at 400 and 600, pre-fault return 10. After the fault (k: episodes
    since it), per seed s:

    * leg_1 at 600: 2 + s/10; at 400: 1 + s/10 for the 40 episodes the late fault has, then 9.8;
    * leg_2 at 600: 8 + s/10; at 400: 5 + s/10 for 40 episodes, then 9.2;
    * from the start: leg_1 7 for 40 episodes then 1 + s/10; leg_2 3 + s/10.

    So at the last fault the hind leg ends higher (front-left worse: supported), at the first the
    front-left does; over the equal span the later fault keeps more of its return (supported), over
    the whole run the earlier ends higher; healthy pre-training ends above the fault from the start."""
    T, steps = 1000, _steps(1000)
    parts, hist = [], {}
    after = {("leg_1", 600): lambda k, s: 2 + s / 10, ("leg_1", 400): lambda k, s: 1 + s / 10 if k < 40 else 9.8,
             ("leg_2", 600): lambda k, s: 8 + s / 10, ("leg_2", 400): lambda k, s: 5 + s / 10 if k < 40 else 9.2}
    start = {"leg_1": lambda k, s: 7.0 if k < 40 else 1 + s / 10, "leg_2": lambda k, s: 3 + s / 10}
    for s in seeds:
        parts.append({"trial": f"h{s}", "algo": "a", "seed": s, "arm": "healthy"})
        hist[f"h{s}"] = (steps, np.full(steps.size, 10.0))
        for (leg, at), f in after.items():
            tid = f"m-{leg}-{at}-{s}"
            parts.append({"trial": tid, "algo": "a", "seed": s, "arm": "malfunction", "leg": leg, "fault_step": at})
            hist[tid] = (steps, [10.0 if n <= at else f((n - at) // 10 - 1, s) for n in steps])
        for leg, f in start.items():
            tid = f"f-{leg}-{s}"
            parts.append({"trial": tid, "algo": "a", "seed": s, "arm": "from_start", "leg": leg})
            hist[tid] = (steps, [f(k, s) for k in range(steps.size)])
    return _fake(tmp_path, "malfunction", parts, hist, {"steps": T, "fault_steps": [400, 600], "transfer_steps": 400},
                 seeds=seeds)


#: the malfunction family of one learner, every claim supported
ALL_MALFUNCTION_CLAIMS_SUPPORTED = {
    "front-left worse than hind leg (a)": "supported",
    "later fault adapts better (a, leg_1)": "supported",
    "later fault adapts better (a, leg_2)": "supported",
    "healthy pre-training beats training with the fault (a, leg_1)": "supported",
    "healthy pre-training beats training with the fault (a, leg_2)": "supported"}


def test_malfunction_claims(tmp_path):
    text, verdicts = R.malfunction_section(_malfunction(tmp_path), window=WINDOW)
    assert {name: v.verdict for name, v in verdicts.items()} == ALL_MALFUNCTION_CLAIMS_SUPPORTED
    assert "return / pre-fault return 400 env steps after the fault" in text
    # the front-left claim: final returns 8 + s/10 minus 2 + s/10, paired by seed: d = 6 on all 10
    line = _line(text, "**a**: final return after the back-left fault")
    assert (line["effect"], line["low"], line["high"], line["poi"]) == (6.0, 6.0, 6.0, 1.0)
    assert line["seeds"] == "10 paired seeds" and line["p"] == pytest.approx(_sign_flip_p([6.0] * 10), rel=1e-2)
    # Holm over the family of 5: the two unpaired claims (p near 1e-4) take the multipliers 5 and
    # 4, the three paired ones (2/1024 each) 3, 2 and 1, made non-decreasing: 3 x 2/1024 for all three
    assert line["holm"] == pytest.approx(3 * 2 / 1024, rel=1e-2)
    # the later fault over the equal span: ratios (2 + s/10)/10 - (1 + s/10)/10 on leg_1
    line = _line(text, "**a**, dead leg_1: return / pre-fault return")
    assert line["effect"] == pytest.approx(0.1, abs=0.005) and line["holm"] == pytest.approx(3 * 2 / 1024, rel=1e-2)
    assert line["text"].endswith("**supported**; longer healthy training helps adaptation.")
    line = _line(text, "**a**, dead leg_2: final return, fault at 600 minus leg dead from the start")
    assert line["effect"] == pytest.approx(5.0, abs=0.005) and line["seeds"] == "10 vs 10 seeds"
    assert line["p"] < 2 * 2 / 1024 and line["verdict"] == "supported"
    # the table: leg_1 at 600 dropped from 10 to 2 + s/10 and never came back to 9
    row = _cells(text, "a", "leg_1 (front-left)", "600")
    assert row[4].startswith(f"{_trimmed([8 - s / 10 for s in SEEDS]):.2f} [")
    assert row[5].startswith("40.00 [40.00, 40.00] (0/10 recovered)")


def test_five_paired_seeds_decide_no_paired_claim(tmp_path):
    """With 5 seeds the least sign-flip p is 2/32 = 0.0625: the paired claims are too few seeds to
    decide and stay out of the family; the two unpaired claims (5 vs 5, p = 2/252 each, perfectly
    separated) are corrected as a family of two."""
    text, verdicts = R.malfunction_section(_malfunction(tmp_path, seeds=range(5)), window=WINDOW)
    assert {name: v.verdict for name, v in verdicts.items()} == {
        "front-left worse than hind leg (a)": "too few seeds to decide (n = 5)",
        "later fault adapts better (a, leg_1)": "too few seeds to decide (n = 5)",
        "later fault adapts better (a, leg_2)": "too few seeds to decide (n = 5)",
        "healthy pre-training beats training with the fault (a, leg_1)": "supported",
        "healthy pre-training beats training with the fault (a, leg_2)": "supported"}
    line = _line(text, "**a**: final return after the back-left fault")
    assert line["holm"] is None and line["p"] == pytest.approx(2 / 32, rel=1e-2) and line["seeds"] == "5 paired seeds"
    line = _line(text, "**a**, dead leg_1: final return, fault at 600")
    exact = _split_p([2 + s / 10 for s in range(5)], [1 + s / 10 for s in range(5)])
    assert exact == pytest.approx(2 / 252) and line["p"] == pytest.approx(exact, rel=1e-2) and line["seeds"] == "5 vs 5 seeds"
    assert line["holm"] == pytest.approx(2 * exact, rel=1e-2)


def _sensors(tmp_path, differences):
    """Healthy (return 10) until the sensor fault at 600 (the last fault time), then per learner
    and seed s: noise 9 + s/10 (a drop of 1 - s/10), dropout that minus ``differences[algo][s]``
    (so the drop after dropout exceeds the drop after noise by it); before 600 both are healthy."""
    steps = _steps(1000)
    parts, hist = [], {}
    for algo, d in differences.items():
        for s in SEEDS:
            tid = f"h-{algo}-{s}"
            parts.append({"trial": tid, "algo": algo, "seed": s, "arm": "healthy"})
            hist[tid] = (steps, np.full(steps.size, 10.0))
            for kind, level in (("sensor_dropout", 9 + s / 10 - d[s]), ("sensor_noise", 9 + s / 10)):
                tid = f"{kind}-{algo}-{s}"
                parts.append({"trial": tid, "algo": algo, "seed": s, "arm": kind, "leg": "leg_1", "fault_step": 600})
                hist[tid] = (steps, [10.0 if n <= 600 else level for n in steps])
    return _fake(tmp_path, "sensors", parts, hist, {"steps": 1000, "fault_steps": [400, 600], "transfer_steps": 400},
                 algos=tuple(differences))


def test_sensor_claims(tmp_path):
    text, verdicts = R.sensors_section(_sensors(tmp_path, {"a": np.full(10, 7.0)}), window=WINDOW)
    assert {n: v.verdict for n, v in verdicts.items()} == {"dropout hurts more than noise (a)": "supported"}
    line = _line(text, "**a**: return drop right after sensor dropout minus after sensor noise")
    assert line["effect"] == 7.0 and line["poi"] == 1.0 and line["holm"] == pytest.approx(2 / 1024, rel=1e-2)
    assert _cells(text, "a", "sensor_dropout(leg_1)")[3].startswith(f"{_trimmed([8 - s / 10 for s in SEEDS]):.2f} [")


def test_holm_leaves_undecided_what_each_claim_alone_would_decide(tmp_path):
    """One learner whose paired differences give p = 0.041 is supported (a family of one); two
    such learners in one family are each multiplied by 2 (0.082 > 0.05): undecided."""
    p = _sign_flip_p(BORDER)
    assert 0.025 < p <= 0.05  # the data decide alone, not in a family of two
    text, verdicts = R.sensors_section(_sensors(tmp_path, {"a": BORDER}), window=WINDOW)
    line = _line(text, "**a**: return drop")
    assert verdicts["dropout hurts more than noise (a)"].verdict == "supported"
    assert line["p"] == pytest.approx(p, rel=1e-2) and line["holm"] == pytest.approx(p, rel=1e-2)
    text, verdicts = R.sensors_section(_sensors(tmp_path, {"a": BORDER, "b": BORDER[::-1]}), window=WINDOW)
    assert {n: v.verdict for n, v in verdicts.items()} == {"dropout hurts more than noise (a)": "undecided at this budget",
                                                           "dropout hurts more than noise (b)": "undecided at this budget"}
    for algo in ("a", "b"):
        line = _line(text, f"**{algo}**: return drop")
        assert line["p"] == pytest.approx(p, rel=1e-2) and line["holm"] == pytest.approx(2 * p, rel=1e-2)
        assert line["effect"] == pytest.approx(BORDER.mean()) and line["poi"] == 0.9


def _rewards(tmp_path):
    """Learner a: under R2 3 + s/10 m per episode, under R1 0-0.6 m: it moves, it stands still.
    Learner b: IQMs 1.6 m and about 0.63 m, but some seeds far off, so neither interval clears 1 m."""
    steps = _steps(1000)
    dist = {("a", "PAPER_R2"): [3 + s / 10 for s in SEEDS],
            ("a", "PAPER_R1"): [0.0, 0.1, 0.2, 0.3, 0.3, 0.3, 0.3, 0.4, 0.5, 0.6],
            ("b", "PAPER_R2"): [0.0, 0.1, 0.2, 1.5, 1.6, 1.6, 1.7, 3.0, 3.1, 3.2],
            ("b", "PAPER_R1"): [0.0, 0.1, 0.2, 0.3, 0.4, 0.4, 0.5, 2.0, 2.5, 3.0]}
    parts, hist, results = [], {}, {}
    for (algo, preset), ds in dist.items():
        for s, d in zip(SEEDS, ds):
            tid = f"{algo}-{preset}-{s}"
            parts.append({"trial": tid, "algo": algo, "seed": s, "arm": preset})
            hist[tid] = (steps, np.full(steps.size, 5.0))
            results[tid] = _result(d, algo)
    return _fake(tmp_path, "rewards", parts, hist, {"steps": 1000, "fault_steps": [400, 600], "transfer_steps": 400},
                 results, algos=("a", "b"))


def test_reward_claims(tmp_path):
    text, verdicts = R.rewards_section(_rewards(tmp_path), window=WINDOW)
    assert verdicts["R2 moves farther than R1 (a)"].verdict == "supported"
    assert verdicts["R2 moves farther than R1 (b)"].verdict == "undecided at this budget"
    line = _line(text, "**a**")
    assert line["effect"] == pytest.approx(3.45 - 0.3) and line["seeds"] == "10 vs 10 seeds"
    assert "under R1 the torso travels 0.30 [" in line["text"] and "m per episode: it stands still" in line["text"]
    assert "under R2 the torso travels 3.45 [" in line["text"] and line["text"].count(": it moves") == 1
    line = _line(text, "**b**")
    assert "under R1 the torso travels 0.63 [" in line["text"] and "under R2 the torso travels 1.60 [" in line["text"]
    assert line["text"].count("moving or standing still is undecided") == 2


def _transfer(tmp_path):
    """Transfer runs of 400 env steps (40 episodes) on leg_4 after leg_1, the continued ones after
    a parent ending at 1000 (returns 50 there, none of them the trial's own). Per seed s:

    * from the malfunction model: 5 + s/10 for 4 episodes, then 8.5 (reaches 8 at episode 8);
    * from the healthy model: that minus BORDER[s] for 4 episodes, then 9 for seeds 0-2 (reached at
      8) and 3 for the others (never);
    * scratch: 5.2 + s/50 for 4 episodes, 0 to episode 20, then 10 (final 10: the threshold is
      0.8 x 10 = 8, reached at episode 24).

    Against the healthy model the malfunction model's start is better with p = 0.041: supported
    in a family of one, undecided were the scratch reference (p about 0.12) a claim beside it."""
    parent = _steps(1000)
    own = _steps(1400, 1000)
    curves = {"scratch": lambda k, s: 5.2 + s / 50 if k < 4 else (0.0 if k < 20 else 10.0),
              "from_malfunction": lambda k, s: 5 + s / 10 if k < 4 else 8.5,
              "from_healthy": lambda k, s: 5 + s / 10 - BORDER[s] if k < 4 else (9.0 if s < 3 else 3.0)}
    parts, hist, begun = [], {}, {}
    for s in SEEDS:
        for arm, f in curves.items():
            tid = f"{arm}-{s}"
            parts.append({"trial": tid, "algo": "a", "seed": s, "arm": arm, "leg": "leg_4", "after": "leg_1"})
            returns = [f(k, s) for k in range(own.size)]
            if arm == "scratch":
                hist[tid] = (own - 1000, returns)
            else:
                hist[tid] = (np.concatenate([parent, own]), np.concatenate([np.full(parent.size, 50.0), returns]))
                begun[tid] = 1000
    return _fake(tmp_path, "transfer", parts, hist, {"steps": 1000, "fault_steps": [400, 600], "transfer_steps": 400},
                 begun=begun)


def test_transfer_is_judged_against_the_healthy_model_with_scratch_as_a_reference(tmp_path):
    text, verdicts = R.transfer_section(_transfer(tmp_path), window=WINDOW)
    assert {n: v.verdict for n, v in verdicts.items()} == {
        "malfunction experience helps transfer vs from healthy (a, leg_4)": "supported"}
    line = _line(text, "**a**, leg_4 dead after leg_1: first-4-episode return from the malfunction model minus from healthy")
    p = _sign_flip_p(BORDER)
    assert line["p"] == pytest.approx(p, rel=1e-2) and line["holm"] == pytest.approx(p, rel=1e-2)  # a family of one
    assert line["effect"] == pytest.approx(BORDER.mean()) and line["seeds"] == "10 paired seeds"
    ref = _line(text, "**a**, leg_4 dead after leg_1: first-4-episode return from the malfunction model minus scratch")
    malfunction, scratch = [5 + s / 10 for s in SEEDS], [5.2 + s / 50 for s in SEEDS]
    assert ref["verdict"] is None and ref["holm"] is None and "a reference, not a claim" in ref["reference"]
    assert ref["effect"] == pytest.approx(np.mean(malfunction) - np.mean(scratch), abs=0.005)
    assert ref["seeds"] == "10 vs 10 seeds" and ref["p"] == pytest.approx(_split_p(malfunction, scratch), abs=0.02)
    assert ref["p"] > p  # so that, counted in the family, it would double the claim's p
    row = _cells(text, "a", "leg_4 after leg_1", "from malfunction")
    assert row[3].startswith(f"{_trimmed(np.subtract(malfunction, scratch)):.2f} [")  # jumpstart: same seed's scratch
    assert row[4] == "8.00 [8.00, 8.00] (10/10 reached)"
    row = _cells(text, "a", "leg_4 after leg_1", "from healthy")
    assert row[4].startswith(f"{_trimmed([8] * 3 + [40] * 7):.2f} [") and row[4].endswith("(3/10 reached)")
    assert _cells(text, "a", "leg_4 after leg_1", "scratch")[4] == "24.00 [24.00, 24.00] (10/10 reached)"


def _scaling(tmp_path):
    """100 episodes per run; first 50 / last 50 per seed s: 4x2 1 / 8 + s/10, 2x4 6 / 5 + s/10,
    8x1 0 / 9 + s/10: 4x2 beats 2x4 and 8x1 beats 4x2 at the end (not at the start)."""
    steps = _steps(1000)
    level = {"4x2": (1.0, 8.0), "2x4": (6.0, 5.0), "8x1": (0.0, 9.0)}
    parts, hist = [], {}
    for s in SEEDS:
        for part, (early, late) in level.items():
            tid = f"{part}-{s}"
            parts.append({"trial": tid, "algo": "a", "seed": s, "arm": part})
            hist[tid] = (steps, [early if k < 50 else late + s / 10 for k in range(steps.size)])
    return _fake(tmp_path, "scaling", parts, hist, {"steps": 1000, "fault_steps": [400, 600], "transfer_steps": 400})


def test_scaling_claims(tmp_path):
    text, verdicts = R.scaling_section(_scaling(tmp_path), window=WINDOW)
    assert {n: v.verdict for n, v in verdicts.items()} == {"4x2 beats 2x4 (a)": "supported",
                                                           "8x1 beats 4x2 (a)": "supported"}
    line = _line(text, "**a**: final return on 4x2 minus on 2x4")
    assert line["effect"] == pytest.approx(3.0) and line["seeds"] == "10 vs 10 seeds" and line["poi"] == 1.0
    assert _cells(text, "a", "4x2")[2].startswith(f"{_trimmed([8 + s / 10 for s in SEEDS]):.2f} [")


def test_a_claim_s_direction_comes_from_the_registry(monkeypatch, tmp_path):
    """Were "4x2 beats 2x4" a claim that 4x2 ends *below* 2x4 (direction -1), the same data would
    contradict it; the other claim of the family keeps its verdict."""
    text = "4x2 beats 2x4"
    monkeypatch.setitem(C._BY_TEXT, text, dataclasses.replace(C._BY_TEXT[text], direction=-1))
    _, verdicts = R.scaling_section(_scaling(tmp_path), window=WINDOW)
    assert {n: v.verdict for n, v in verdicts.items()} == {"4x2 beats 2x4 (a)": "contradicted",
                                                           "8x1 beats 4x2 (a)": "supported"}


def test_the_report_gives_each_claim_s_source_and_report_001_s_sentence(monkeypatch, tmp_path):
    """Two experiments written by ``write_report``: the verdict table and the summary name each
    claim's source; the page quotes report 001's sentence for its claims, and only for the claims
    on it (no reward claim here)."""
    root = tmp_path / "root"
    fakes = {}
    for name, build in (("malfunction", _malfunction), ("scaling", _scaling)):
        (root / name).mkdir(parents=True)
        (root / name / "plan.json").write_text("{}")
        fakes[str(root / name)] = build(root / name)
    monkeypatch.setattr(R, "Experiment", lambda d: fakes[d])
    page = open(R.write_report(str(root))).read()
    summary = page.split("## Verdicts\n\n")[1].split("\n\n")[0].splitlines()
    assert summary == [
        "- malfunction, **front-left worse than hind leg** (report 001's statement): supported in 1 of 1 (a).",
        "- malfunction, **later fault adapts better** (report 001's open question): supported in 2 of 2 "
        "(a, leg_1; a, leg_2).",
        "- malfunction, **healthy pre-training beats training with the fault** (the project's hypothesis): "
        "supported in 2 of 2 (a, leg_1; a, leg_2).",
        "- scaling, **4x2 beats 2x4** (the project's hypothesis): supported in 1 of 1 (a).",
        "- scaling, **8x1 beats 4x2** (the project's hypothesis): supported in 1 of 1 (a)."]
    row = _cells(page, "malfunction", "front-left worse than hind leg (a)")
    assert row[2:] == ["report 001's statement", "6.00 [6.00, 6.00]", "1.00", f"{2 / 1024:.3g}", f"{6 / 1024:.3g}",
                       "10 paired seeds", "supported"]
    assert _cells(page, "scaling", "8x1 beats 4x2 (a)")[2] == "the project's hypothesis"
    sources = page.split("## Where the claims come from\n\n")[1].split("\n\n")[0].splitlines()
    assert len(sources) == 5 and sum("Report 001:" in x for x in sources) == 2
    front, later = (next(x for x in sources if x.startswith(f"- **{t}**"))
                    for t in ("front-left worse than hind leg", "later fault adapts better"))
    assert "report 001's statement" in front and "much less optimal compared to that of the hind leg" in front
    assert "does the length of training affect the capacity to adapt?" in later
    assert "MADDPG" not in page.split("## Where the claims come from")[1].split("## Malfunction")[0]
    own = (root / "malfunction" / "report.md").read_text()
    assert "## Where the claims come from" in own and "much less optimal" in own
    assert "4x2 beats 2x4" in (root / "scaling" / "report.md").read_text().split("## Where the claims come from")[1]


# -- matched evaluations: each fault run against its healthy continuation -------------------------
def _matched_malfunction(tmp_path, early_end=None):
    """A malfunction experiment evaluated every 400 env steps (T = 1200, faults at 400 and 800),
    10 seeds. Seed ``s``: the healthy run scores 10 + s, 20 + s, 30 + s at 400, 800, 1200, and
    with leg_1 dead 5, 8, 9, with leg_2 dead 4, 7, 8. The leg_1 run from 800 scores 20 + s at 1200, the leg_2 run
    from 800 23 + s; the runs from 400 score 10 (leg_1) and 12 (leg_2) at 800 and ``early_end``
    (default 26.55 + s) at 1200; the legs dead from the start score 5 at 1200."""
    parts, evals = [], {}

    def trial(tid, curve, **part):
        parts.append({"trial": tid, "algo": "a", **part})
        evals[tid] = curve

    for s in SEEDS:
        trial(f"h{s}", {"current": {400: 10.0 + s, 800: 20.0 + s, 1200: 30.0 + s},
                        "dead(leg_1)": {400: 5.0, 800: 8.0, 1200: 9.0}, "dead(leg_2)": {400: 4.0, 800: 7.0, 1200: 8.0}},
              arm="healthy", seed=s)
        for leg, late, early in (("leg_1", 20.0, 10.0), ("leg_2", 23.0, 12.0)):
            trial(f"{leg}@800s{s}", {"current": {1200: late + s}}, arm="malfunction", leg=leg, fault_step=800, seed=s)
            end = early_end(s) if early_end else 26.55 + s
            trial(f"{leg}@400s{s}", {"current": {800: early, 1200: end}}, arm="malfunction", leg=leg,
                  fault_step=400, seed=s)
            trial(f"{leg}@0s{s}", {"current": {400: 1.0, 800: 3.0, 1200: 5.0}}, arm="from_start", leg=leg, seed=s)
    histories = {p["trial"]: (_steps(1200), np.ones(120)) for p in parts}
    exp = _fake(tmp_path, "malfunction", parts, histories,
                {"steps": 1200, "fault_steps": [400, 800], "eval_every": 400, "eval_episodes": 20})
    exp.evaluations = lambda tid: evals[tid]
    return exp


def test_malfunction_against_the_healthy_continuation(tmp_path):
    text, verdicts = R.malfunction_section(_matched_malfunction(tmp_path), window=WINDOW)
    assert {name: v.verdict for name, v in verdicts.items()} == ALL_MALFUNCTION_CLAIMS_SUPPORTED
    assert "measured against its own healthy continuation" in text
    # the legs at 800, evaluated at T = 1200: (23 + s) - (20 + s) = 3 on every seed
    line = _line(text, "**a**: evaluation return at T after the back-left fault")
    assert (line["effect"], line["poi"], line["seeds"]) == (3.0, 1.0, "10 paired seeds")
    # the later fault 400 env steps after it, each against its own healthy continuation then:
    # (20 + s) / (30 + s) at 1200 minus 10 / (20 + s) at 800 (not the early run's return at 1200)
    line = _line(text, "**a**, dead leg_1: evaluation return / the healthy continuation's 400 env steps")
    want = np.mean([(20 + s) / (30 + s) - 10 / (20 + s) for s in SEEDS])
    assert line["effect"] == pytest.approx(want, abs=0.005) and line["seeds"] == "10 paired seeds"
    line = _line(text, "**a**, dead leg_2: evaluation return at T, fault at 800 minus leg dead from the start")
    assert line["effect"] == pytest.approx(np.mean([23 + s - 5 for s in SEEDS]), abs=0.005)
    assert line["seeds"] == "10 vs 10 seeds"
    # the table's row of leg_1 at 800: the healthy policy at 800 with the leg dead loses (20 + s) - 8;
    # at T the fault run is 10 short of the healthy continuation, 11 + s above the unadapted policy,
    # 2/3 of the healthy return never reached within the run: no seed recovers
    row = _cells(text, "a", "leg_1 (front-left)", "800")
    assert row[3].startswith(f"{_trimmed([12.0 + s for s in SEEDS]):.2f} [")
    assert row[4].startswith("10.00 [10.00, 10.00]")
    assert row[5].startswith(f"{_trimmed([(20 + s) / (30 + s) for s in SEEDS]):.2f} [")
    assert row[6].startswith(f"{_trimmed([11.0 + s for s in SEEDS]):.2f} [")
    assert row[7] == "n/a (0/10 recovered)"
    # the early run at 400 recovers at 1200 where 26.55 + s >= 0.9 (30 + s), from s = 5 on: 800 steps after
    # its fault, on 5 of the 10 seeds
    row = _cells(text, "a", "leg_1 (front-left)", "400")
    assert row[7] == "800.00 [800.00, 800.00] (5/10 recovered)"
    assert row[4].startswith("3.45 [3.45, 3.45]")  # at T: (30 + s) - (26.55 + s), not 400 steps after the fault
    # leg_2 against the healthy policy with leg_2 dead (7 at 800, 8 at T), not leg_1's
    row = _cells(text, "a", "leg_2 (back-left)", "800")
    assert row[3].startswith(f"{_trimmed([13.0 + s for s in SEEDS]):.2f} [")
    assert row[6].startswith(f"{_trimmed([15.0 + s for s in SEEDS]):.2f} [")


def test_the_later_fault_is_read_the_same_steps_after_each_fault(tmp_path):
    """The early runs far ahead at T (29 + s of the healthy 30 + s) do not count: the claim reads
    each fault time 400 env steps after it, where the early runs are at 10 of 20 + s."""
    exp = _matched_malfunction(tmp_path, early_end=lambda s: 29.0 + s)
    _, verdicts = R.malfunction_section(exp, window=WINDOW)
    assert verdicts["later fault adapts better (a, leg_1)"].verdict == "supported"


def test_sensor_faults_against_the_healthy_policy_at_the_fault_time(tmp_path):
    """Matched: the healthy policy at 800 scores 20 + s healthy, 15 with noisy readings and 12 + s/2
    with dark ones; so dropout costs (20 + s) - (12 + s/2) = 8 + s/2 and noise 5 + s, the
    difference 3 - s/2: above 0 for s < 6, below for s > 6 -- undecided; the fault runs themselves
    (far apart at T) do not enter the claim."""
    parts, evals = [], {}
    for s in SEEDS:
        evals[f"h{s}"] = {"current": {400: 10.0 + s, 800: 20.0 + s, 1200: 30.0 + s},
                          "sensor_noise(leg_1)": {400: 8.0, 800: 15.0, 1200: 25.0},
                          "sensor_dropout(leg_1)": {400: 6.0, 800: 12.0 + s / 2, 1200: 20.0}}
        parts.append({"trial": f"h{s}", "algo": "a", "arm": "healthy", "seed": s})
        for kind, end in (("sensor_noise", 29.0), ("sensor_dropout", 1.0)):
            evals[f"{kind}{s}"] = {"current": {1200: end + s}}
            parts.append({"trial": f"{kind}{s}", "algo": "a", "arm": kind, "leg": "leg_1", "fault_step": 800, "seed": s})
    exp = _fake(tmp_path, "sensors", parts, {p["trial"]: (_steps(1200), np.ones(120)) for p in parts},
                {"steps": 1200, "fault_steps": [400, 800], "eval_every": 400, "eval_episodes": 20})
    exp.evaluations = lambda tid: evals[tid]
    text, verdicts = R.sensors_section(exp, window=WINDOW)
    line = _line(text, "**a**: immediate cost (the healthy policy at the fault time")
    assert line["effect"] == pytest.approx(np.mean([3 - s / 2 for s in SEEDS]))
    assert line["p"] == pytest.approx(_sign_flip_p([3 - s / 2 for s in SEEDS]), rel=1e-2)
    assert verdicts["dropout hurts more than noise (a)"].verdict == "undecided at this budget"
    row = _cells(text, "a", "sensor_dropout(leg_1)")
    assert row[2].startswith(f"{_trimmed([8 + s / 2 for s in SEEDS]):.2f} [")
    assert row[3].startswith(f"{_trimmed([29.0 for s in SEEDS]):.2f} [")  # shortfall at T: 30 + s - (1 + s)
    assert row[4].startswith(f"{_trimmed([1 + s - 20.0 for s in SEEDS]):.2f} [")  # adaptation at T: (1 + s) - 20


def test_transfer_on_the_first_matched_evaluation(tmp_path):
    """Matched: every arm's first evaluation after its start. From the malfunction model 10 + s,
    from the healthy one 9 + s (1 lower on every seed: supported, paired), from scratch 2; the
    last evaluations, where the healthy model is far ahead, do not enter the claim."""
    parts, evals = [], {}
    for s in SEEDS:
        for arm, first, last, start in (("from_malfunction", 10.0, 11.0, 1200), ("from_healthy", 9.0, 50.0, 1200),
                                        ("scratch", 2.0, 5.0, 0)):
            tid = f"{arm}{s}"
            evals[tid] = {"current": {start + 400: first + (s if arm != "scratch" else 0),
                                      start + 800: last + (s if arm != "scratch" else 0)}}
            parts.append({"trial": tid, "algo": "a", "arm": arm, "leg": "leg_4", "after": "leg_1", "seed": s})
    exp = _fake(tmp_path, "transfer", parts, {p["trial"]: (_steps(800), np.ones(80)) for p in parts},
                {"steps": 1200, "fault_steps": [400, 800], "transfer_steps": 800, "eval_every": 400,
                 "eval_episodes": 20})
    exp.evaluations = lambda tid: evals[tid]
    text, verdicts = R.transfer_section(exp, window=WINDOW)
    assert verdicts["malfunction experience helps transfer vs from healthy (a, leg_4)"].verdict == "supported"
    line = _line(text, "**a**, leg_4 dead after leg_1: first matched evaluation from the malfunction model minus "
                       "from healthy")
    assert (line["effect"], line["seeds"]) == (1.0, "10 paired seeds")
    row = _cells(text, "a", "leg_4 after leg_1", "from healthy")
    assert row[3].startswith(f"{_trimmed([7.0 + s for s in SEEDS]):.2f} [")  # jumpstart: minus scratch's 2
    assert row[5].startswith(f"{_trimmed([50.0 + s for s in SEEDS]):.2f} [")


def test_each_claim_is_tested_again_on_each_half_of_its_seeds():
    """Seeds 0-4 and 5-9: x = s against y = 0 on the lower half and 20 on the upper; the lower
    half's mean difference is 2 (all positive: the least p of 5 pairs, 2/32, decides nothing), the
    upper's 7 - 20 = -13: the sign flips, which the stability table says."""
    claims = R.Claims()
    x = {s: float(s) + 1 for s in SEEDS}
    y = {s: 0.0 if s < 5 else 20.0 for s in SEEDS}
    name = R._claim(claims, "front-left worse than hind leg (a)", x, y)
    lower, upper = claims.halves[name]
    assert (lower.n, upper.n) == (5, 5)
    assert lower.effect == pytest.approx(3.0) and upper.effect == pytest.approx(8.0 - 20.0)
    lines, decided = R._decide(claims, [(name, "**a**: x minus y", "")])
    assert [v.verdict for v in decided.halves[name]] == ["too few seeds to decide (n = 5)"] * 2
    text = R.stability_section([["malfunction", name, decided[name].verdict, *decided.halves[name]]])
    assert "1 of 1 claims change sign or verdict between the halves: malfunction: front-left worse" in text
    assert _cells(text, "malfunction", name)[-1] == "yes"
    # the same sign on both halves: no flip
    y = {s: 0.0 for s in SEEDS}
    claims = R.Claims()
    R._claim(claims, name, x, y)
    _, decided = R._decide(claims, [])
    text = R.stability_section([["malfunction", name, decided[name].verdict, *decided.halves[name]]])
    assert "0 of 1 claims change sign" in text and _cells(text, "malfunction", name)[-1] == "no"


def test_maddpgs_control_cost_against_every_other_learner(tmp_path):
    """Report 001's statement: MADDPG's applied control cost under R2 (300 + s) against learner
    a's (30 + s; supported, unpaired) and b's (295 + 2s: as high; undecided); R1's costs (0)
    do not enter."""
    parts, hist, results = [], {}, {}
    costs = {"maddpg": lambda s: 300.0 + s, "a": lambda s: 30.0 + s, "b": lambda s: 295.0 + 2 * s}
    for algo, cost in costs.items():
        for preset in ("PAPER_R1", "PAPER_R2"):
            for s in SEEDS:
                tid = f"{algo}-{preset}-{s}"
                parts.append({"trial": tid, "algo": algo, "seed": s, "arm": preset})
                hist[tid] = (_steps(1000), np.full(100, 5.0))
                results[tid] = _result(1.0, algo)
                results[tid]["evaluation"]["end"] = {**results[tid]["evaluation"]["end"],
                                                     "ctrl_costs": [cost(s) if preset == "PAPER_R2" else 0.0]}
    exp = _fake(tmp_path, "rewards", parts, hist, {"steps": 1000, "fault_steps": [400, 600], "transfer_steps": 400},
                results, algos=("maddpg", "a", "b"))
    text, verdicts = R.rewards_section(exp, window=WINDOW)
    assert verdicts["MADDPG's control cost is high (a)"].verdict == "supported"
    assert verdicts["MADDPG's control cost is high (b)"].verdict == "undecided at this budget"
    assert "MADDPG's control cost is high (maddpg)" not in verdicts
    line = _line(text, "**maddpg** against **a**")
    assert line["effect"] == pytest.approx(270.0) and line["seeds"] == "10 vs 10 seeds"
    line = _line(text, "**maddpg** against **b**")
    assert line["effect"] == pytest.approx(np.mean([300.0 + s - 295.0 - 2 * s for s in SEEDS]))

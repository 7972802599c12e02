"""The experiment report's metrics, statistics and claim wiring against answers known by hand.

Every section's claims are checked on hand-made trial tables (a fake experiment whose curves are
built so that the right verdict is known, and so that the plausible wrong wirings — the arguments
of a claim swapped, the earlier fault read for the later, the first window for the last, the
before/after windows of unequal span — give another verdict); the statistics against counting and
trimming by hand; the trial reading against a tiny directory. No training, no env runs."""

import csv
import functools
import json
import os

import numpy as np
import pytest

from baselines import report as R

pytest.importorskip("rliable", reason="the experiments extra (rliable) is not installed")

WINDOW = 4
SEEDS = range(5)  # MIN_SEEDS paired seeds: the verdicts decide


@pytest.fixture(autouse=True)
def _fast(monkeypatch, tmp_path):
    """Fewer bootstrap draws for the table cells, and no figures (the claims do not read them)."""
    monkeypatch.setattr(R, "iqm_ci", functools.partial(R.iqm_ci, reps=200))
    monkeypatch.setattr(R, "improvement", functools.partial(R.improvement, reps=500))
    for name in ("_curves_figure", "_paths_figure", "_profile_figure", "_bars_figure"):
        monkeypatch.setattr(R, name, lambda path, *a, **k: path)


def _fake(tmp_path, name, parts, histories, budget, results=None, begun=None, algos=("a",)):
    """An :class:`Experiment` without a directory: its plan's parts, each trial's whole training
    history ``(env steps, returns)`` and evaluation, and the step each trial began at."""
    exp = object.__new__(R.Experiment)
    exp.path, exp.root = str(tmp_path), str(tmp_path)
    exp.plan = {"experiment": name, "parts": parts, "trials": {p["trial"]: {} for p in parts}}
    exp.name, exp.algos, exp.seeds, exp.missing = name, list(algos), list(SEEDS), []
    exp.budget = {"name": "hand", "eval_episodes": 1, **budget}
    exp.results = results or {p["trial"]: _result() for p in parts}
    exp._history = {t: (np.asarray(s, dtype=float), np.asarray(r, dtype=float)) for t, (s, r) in histories.items()}
    begun = begun or {}
    exp.begun = lambda tid: begun.get(tid, 0)
    return exp


def _result(distance=1.0):
    end = {"distances": [distance], "ctrl_costs": [0.1], "returns": [1.0], "paths": [None]}
    return {"evaluation": {"end": end, "before": end, "after": end}, "env_steps_per_s": 100.0, "wall_s": 1.0}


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


def test_probability_of_improvement_counts_pairs_and_half_the_ties():
    x, y = [1.0, 2.0, 3.0], [2.0, 2.0, 0.0]
    # x=1 beats 0; x=2 beats 0 and ties both 2s; x=3 beats all three: 5 wins and 2 ties of 9 pairs
    assert R.poi(x, y) == pytest.approx((5 + 0.5 * 2) / 9)
    assert R.poi(y, x) == pytest.approx(1 - (5 + 0.5 * 2) / 9)


def test_bootstrap_intervals_contain_the_estimate_and_exclude_what_the_seeds_rule_out():
    point, low, high = R.iqm_ci([1.0, 2.0, 3.0, 4.0, 100.0], reps=500)
    assert low < point == 3.0 < high < 100  # resampling the seeds moves the IQM both ways
    point, low, high = R.iqm_ci([10.0, 11.0, 12.0, 13.0, 14.0], reps=500)
    assert 10.0 <= low < 12.0 == point < high <= 14.0
    x, y = [1.0, 3.0, 5.0, 7.0, 9.0], [2.0, 4.0, 6.0, 8.0, 10.0]
    p = R.improvement(x, y, reps=500)  # 0+1+2+3+4 of 25 pairs
    assert p[0] == pytest.approx(10 / 25) and p[1] < 0.5 < p[2] and R.verdict(p, 5) == "undecided at this budget"


def test_a_verdict_is_read_from_the_interval_not_the_point():
    """The rule: the interval above 0.5 supports, below contradicts; an interval reaching 0.5 (or
    containing it) decides nothing however far the point is from 0.5."""
    assert R.verdict((0.7, 0.4, 0.9), 5) == "undecided at this budget"
    assert R.verdict((0.3, 0.1, 0.6), 5) == "undecided at this budget"
    assert R.verdict((0.7, 0.5, 0.9), 5) == "undecided at this budget"
    assert R.verdict((0.3, 0.1, 0.5), 5) == "undecided at this budget"
    assert R.verdict((0.6, 0.51, 0.7), 5) == "supported" and R.verdict((0.4, 0.3, 0.49), 5) == "contradicted"


def test_a_verdict_needs_five_paired_seeds():
    assert R.MIN_SEEDS == 5
    assert R.verdict((1.0, 1.0, 1.0), 4) == "too few seeds to decide (4 < 5)"
    assert R.verdict((1.0, 1.0, 1.0), 5) == "supported"


def test_a_claim_pairs_the_seeds_both_sides_have_and_counts_them():
    claims = {}
    x = {0: 1.0, 1: 2.0, 2: 3.0, 3: None}
    y = {0: 0.5, 1: 2.5, 2: 2.5, 3: 0.0, 7: 100.0}  # seed 3's x is missing, seed 7 has no x
    p, v, n = R._claim(claims, "c (a)", x, y)
    # over seeds 0-2: x=1 beats 0.5; x=2 beats 0.5; x=3 beats all three: 5 of 9 pairs
    assert n == 3 and p[0] == pytest.approx(5 / 9) and v == "too few seeds to decide (3 < 5)"
    assert claims["c (a)"] == (p, v)
    two = {}
    assert R._claim(two, "d (a)", {0: 1.0, 1: 2.0}, {0: 0.0, 1: 0.0})[1] == "too few seeds to decide (2 < 5)"
    assert "d (a)" in two and R._claim({}, "e", {0: 1.0}, {0: 0.0}) is None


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
def _malfunction(tmp_path):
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
    for s in SEEDS:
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
    return _fake(tmp_path, "malfunction", parts, hist, {"steps": T, "fault_steps": [400, 600], "transfer_steps": 400})


def test_malfunction_claims(tmp_path):
    text, claims = R.malfunction_section(_malfunction(tmp_path), window=WINDOW)
    verdicts = {name: v for name, (_, v) in claims.items()}
    assert verdicts == {
        "front-left worse than hind leg (a)": "supported",
        "later fault adapts better (a, leg_1)": "supported",
        "later fault adapts better (a, leg_2)": "supported",
        "healthy pre-training beats training with the fault (a, leg_1)": "supported",
        "healthy pre-training beats training with the fault (a, leg_2)": "supported"}
    assert "return / pre-fault return 400 env steps after the fault" in text
    assert "longer healthy training helps adaptation" in text
    # the table: leg_1 at 600 dropped from 10 to 2 + s/10 and never came back to 9
    row = _cells(text, "a", "leg_1 (front-left)", "600")
    assert row[4].startswith("7.80 [") and row[5].startswith("40.00 [40.00, 40.00] (0/5 recovered)")


def _sensors(tmp_path):
    """Healthy (return 10) until the sensor fault at 600 (the last fault time), then per seed
    dropout 2 + s/10, noise 9 + s/10; before 600 both are the healthy curve."""
    steps = _steps(1000)
    parts, hist = [], {}
    for s in SEEDS:
        parts.append({"trial": f"h{s}", "algo": "a", "seed": s, "arm": "healthy"})
        hist[f"h{s}"] = (steps, np.full(steps.size, 10.0))
        for kind, level in (("sensor_dropout", 2.0), ("sensor_noise", 9.0)):
            tid = f"{kind}-{s}"
            parts.append({"trial": tid, "algo": "a", "seed": s, "arm": kind, "leg": "leg_1", "fault_step": 600})
            hist[tid] = (steps, [10.0 if n <= 600 else level + s / 10 for n in steps])
    return _fake(tmp_path, "sensors", parts, hist, {"steps": 1000, "fault_steps": [400, 600], "transfer_steps": 400})


def test_sensor_claims(tmp_path):
    text, claims = R.sensors_section(_sensors(tmp_path), window=WINDOW)
    assert {n: v for n, (_, v) in claims.items()} == {"dropout hurts more than noise (a)": "supported"}
    assert claims["dropout hurts more than noise (a)"][0][0] == 1.0
    assert _cells(text, "a", "sensor_dropout(leg_1)")[3].startswith("7.80 [")  # drop 10 - (2 + s/10)


def _rewards(tmp_path):
    """Learner a: under R2 3 + s/10 m per episode, under R1 (s + 1)/10: it moves, it stands still.
    Learner b: IQMs 1.6 m and 0.4 m, but one seed each far off, so neither interval clears 1 m."""
    steps = _steps(1000)
    dist = {("a", "PAPER_R2"): [3.0, 3.1, 3.2, 3.3, 3.4], ("a", "PAPER_R1"): [0.1, 0.2, 0.3, 0.4, 0.5],
            ("b", "PAPER_R2"): [0.2, 1.5, 1.6, 1.7, 3.0], ("b", "PAPER_R1"): [0.0, 0.3, 0.4, 0.5, 2.5]}
    parts, hist, results = [], {}, {}
    for (algo, preset), ds in dist.items():
        for s, d in zip(SEEDS, ds):
            tid = f"{algo}-{preset}-{s}"
            parts.append({"trial": tid, "algo": algo, "seed": s, "arm": preset})
            hist[tid] = (steps, np.full(steps.size, 5.0))
            results[tid] = _result(d)
    return _fake(tmp_path, "rewards", parts, hist, {"steps": 1000, "fault_steps": [400, 600], "transfer_steps": 400},
                 results, algos=("a", "b"))


def test_reward_claims(tmp_path):
    text, claims = R.rewards_section(_rewards(tmp_path), window=WINDOW)
    assert claims["R2 moves farther than R1 (a)"][1] == "supported"
    line = next(x for x in text.splitlines() if x.startswith("- **a**"))
    assert "under R1 the torso travels 0.30 [" in line and "m per episode: it stands still" in line
    assert "under R2 the torso travels 3.20 [" in line and line.count(": it moves") == 1
    line = next(x for x in text.splitlines() if x.startswith("- **b**"))
    assert "under R1 the torso travels 0.40 [" in line and "under R2 the torso travels 1.60 [" in line
    assert line.count("moving or standing still is undecided") == 2


def _transfer(tmp_path):
    """Transfer runs of 400 env steps (40 episodes) on leg_4 after leg_1, the continued ones after
    a parent ending at 1000 (returns 50 there, none of them the trial's own). Per seed s:

    * scratch: 0 for 20 episodes, then 10 (final 10: the threshold is 0.8 x 10 = 8);
    * from the malfunction model: 6 + s/10 for 4 episodes, then 8.5 (reaches 8 at episode 8);
    * from the healthy model: 3 + s/10 for 4, then 9.5 for seeds 0-2 (reached at 8), 3 for 3-4 (never).

    The malfunction model starts best (supported against both) though it ends lowest."""
    parent = _steps(1000)
    own = _steps(1400, 1000)
    curves = {"scratch": lambda k, s: 0.0 if k < 20 else 10.0,
              "from_malfunction": lambda k, s: 6 + s / 10 if k < 4 else 8.5,
              "from_healthy": lambda k, s: 3 + s / 10 if k < 4 else (9.5 if s < 3 else 3.0)}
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


def test_transfer_claims(tmp_path):
    text, claims = R.transfer_section(_transfer(tmp_path), window=WINDOW)
    assert {n: v for n, (_, v) in claims.items()} == {
        "malfunction experience helps transfer vs scratch (a, leg_4)": "supported",
        "malfunction experience helps transfer vs from healthy (a, leg_4)": "supported"}
    row = _cells(text, "a", "leg_4 after leg_1", "from malfunction")
    assert row[3].startswith("6.20 [")  # jumpstart: (6 + s/10) - 0, IQM over the seeds
    assert row[4] == "8.00 [8.00, 8.00] (5/5 reached)"
    row = _cells(text, "a", "leg_4 after leg_1", "from healthy")
    assert row[3].startswith("3.20 [") and row[4].startswith(f"{(8 + 8 + 40) / 3:.2f} [") and row[4].endswith("(3/5 reached)")
    assert _cells(text, "a", "leg_4 after leg_1", "scratch")[4] == "24.00 [24.00, 24.00] (5/5 reached)"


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
    text, claims = R.scaling_section(_scaling(tmp_path), window=WINDOW)
    assert {n: v for n, (_, v) in claims.items()} == {"4x2 beats 2x4 (a)": "supported", "8x1 beats 4x2 (a)": "supported"}
    assert _cells(text, "a", "4x2")[2].startswith("8.20 [")

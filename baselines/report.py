"""``python -m baselines report DIR``: an experiment's ``report.md``, its figures and its verdicts.

``DIR`` is an experiment's directory (``<root>/<experiment>/``, with the ``plan.json`` that
``python -m baselines experiment`` wrote) or the root holding several. For each experiment the
report reads its trials (training episodes, chained through the trials they continue, and the
evaluation rollouts of :func:`baselines.experiment.rollouts`), computes the metrics below per
trial, aggregates them over seeds with **rliable** (Agarwal et al. 2021): interquartile mean
(IQM) with 95% stratified-bootstrap confidence intervals, and performance profiles; and decides
the experiment's claims with the tests of :mod:`baselines.stats`.

Metrics (pure functions, on per-episode training returns in the order the episodes ended):

* :func:`fault_metrics` — pre-fault return (mean of the last ``window`` episodes before the
  fault), the drop right after (pre minus the mean of the first ``window`` after), the recovery
  time (episodes after the fault until the mean of the last ``window`` episodes first reaches
  ``fraction`` × pre; ``None``: never), the final/pre-fault ratio;
* :func:`episodes_to_threshold` — episodes until the mean of the last ``window`` reaches a
  threshold (``None``: never); :func:`jumpstart` — mean of the first ``window`` episodes of one
  curve minus another's;
* from the rollouts: forward distance travelled and control cost actually applied
  (``0.5 · Σ applied²`` per episode), torso x–y paths.

Fault times compare at equal training after the fault: the claim "a later fault adapts better"
compares the return / pre-fault return ratio ``T`` − (the latest fault time) env steps after each
fault time (the final ratio of the latest), not the final ratios, which would give an earlier
fault more steps to recover.

A "never" recovery counts as the number of episodes the trial had after its fault (a censored
value) in the IQM, and the share of seeds that recovered is given beside it.

**Matched evaluations.** Where the budget has ``eval_every`` (every trial evaluated at the same
env steps, the healthy runs also under each fault its continuations train with), the malfunction
page measures each fault run against its own healthy continuation of the same checkpoint at
those steps (:mod:`baselines.counterfactual`: immediate cost, shortfall, relative return,
adaptation, recovery) instead of training returns, and decides its claims on the evaluations;
the sensors page decides on the healthy policy's immediate cost under each sensor fault (no
training between), transfer on every arm's first matched evaluation. Learning that goes on after
a fault then counts for the fault run and its counterfactual alike.

Verdicts. Each claim (:mod:`baselines.claims`: its text, where it comes from, which way it
points) compares two arms over seeds with an exact permutation test (:mod:`baselines.stats`):
where one seed's two runs continue the same checkpoint, the sign-flip test of the mean paired
difference over the seeds both arms have (Fisher 1935; Pitman 1937); otherwise the two-sample
permutation test of the difference in means over each arm's own seeds (Good 2005, *Permutation,
Parametric and Bootstrap Tests of Hypotheses*). Each experiment's claims are one family,
corrected with Holm's step-down procedure (Holm 1979, *A simple sequentially rejective multiple
test procedure*, Scand. J. Statist. 6: 65–70): a claim whose adjusted p-value is at most
:data:`ALPHA` is supported if its effect has the claimed sign and contradicted otherwise; the rest
are undecided at this budget. The tests are discrete: with ``n`` paired seeds the smallest p-value
is ``2 / 2^n``, so 5 paired seeds (0.0625) decide nothing (such a claim is "too few seeds to
decide" and is left out of its family), and 10 are the least that can decide the malfunction
experiment's family (20 claims at 4 learners: 20 × 2/2^10 = 0.039; 9 seeds give 0.078). Each
claim's line gives the mean difference with its 95% percentile-bootstrap interval (Efron &
Tibshirani 1993), the probability of improvement (Agarwal et al. 2021), the raw and the
Holm-adjusted p-values and the seeds; only the adjusted p-value decides. Transfer is judged
against the healthy-pretrained model at equal total steps (issue 33): the comparison with
training from scratch is shown, with its test, as a reference line outside the family.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import re
import shutil

import numpy as np

from baselines import claims as registry
from baselines import stats
from baselines.counterfactual import RECOVERY_FRACTION as MATCHED_RECOVERY
from baselines.counterfactual import at_step, evaluations_of_rows, fault_effects

WINDOW = 40  # episodes: 10 per env copy
RECOVERY_FRACTION = 0.9
TRANSFER_FRACTION = 0.8
REPS = 2000  # bootstrap samples of a table entry
CURVE_REPS = 200  # of a curve point
BINS = 30
#: a claim is decided where its Holm-adjusted p-value is at most this
ALPHA = 0.05


# -- metrics ---------------------------------------------------------------------------------------
def _mean(values) -> float:
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        raise ValueError("a window of no episodes has no mean")
    return float(values.mean())


def rolling_reach(returns, threshold: float, window: int) -> int | None:
    """Episodes until the mean of the last ``window`` returns first reaches ``threshold``: the
    smallest ``j + 1`` with ``mean(returns[j - window + 1 : j + 1]) >= threshold`` (``j >= window -
    1``); ``None`` if it never does."""
    returns = np.asarray(returns, dtype=float)
    if returns.size < window:
        return None
    means = np.convolve(returns, np.ones(window) / window, mode="valid")
    hits = np.flatnonzero(means >= threshold - 1e-12)
    return int(hits[0] + window) if hits.size else None


def fault_metrics(before, after, window: int = WINDOW, fraction: float = RECOVERY_FRACTION) -> dict:
    """Pre-fault return, drop, recovery time (episodes; ``None``: never, or undefined when the
    pre-fault return is not positive), final return and final/pre ratio (``None`` when pre ≤ 0)."""
    before, after = np.asarray(before, dtype=float), np.asarray(after, dtype=float)
    if before.size < window or after.size < window:
        raise ValueError(f"fault metrics need at least {window} episodes on each side of the fault, "
                         f"got {before.size} before and {after.size} after")
    pre = _mean(before[-window:])
    first = _mean(after[:window])
    final = _mean(after[-window:])
    positive = pre > 0
    return {"pre": pre, "drop": pre - first, "first": first, "final": final,
            "recovery": rolling_reach(after, fraction * pre, window) if positive else None,
            "recovery_defined": bool(positive), "episodes_after": int(after.size),
            "final_ratio": final / pre if positive else None}


def episodes_to_threshold(returns, threshold: float, window: int = WINDOW) -> int | None:
    """Episodes until the mean of the last ``window`` episodes reaches ``threshold``."""
    return rolling_reach(returns, threshold, window)


def jumpstart(curve, reference, window: int = WINDOW) -> float:
    """Mean of ``curve``'s first ``window`` episodes minus ``reference``'s."""
    return _mean(np.asarray(curve, dtype=float)[:window]) - _mean(np.asarray(reference, dtype=float)[:window])


# -- reading trials --------------------------------------------------------------------------------
def _read_rows(run_dir: str) -> list[dict]:
    with open(os.path.join(run_dir, "episodes.csv"), newline="") as f:
        return list(csv.DictReader(f))


def _locate(root: str, checkpoint: str) -> str:
    """The run directory of ``checkpoint`` (``.../<run>/checkpoints/x.zip``), under ``root``'s
    ``trials/`` if the experiment moved since."""
    run = os.path.dirname(os.path.dirname(checkpoint))
    if os.path.isdir(run):
        return run
    return os.path.join(root, "trials", os.path.basename(run))


def history(root: str, run_dir: str) -> tuple[np.ndarray, np.ndarray]:
    """``(env_steps, returns)`` of every training episode that led to ``run_dir``'s policy: the
    episodes of the runs it continues (up to the step it continued from), then its own."""
    with open(os.path.join(run_dir, "config.json")) as f:
        config = json.load(f)
    steps, returns = [], []
    if config.get("resumed_from"):
        start = int(config.get("resumed_counters", {}).get("env_step", 0))
        s, r = history(root, _locate(root, config["resumed_from"]))
        keep = s <= start
        steps, returns = list(s[keep]), list(r[keep])
    for row in _read_rows(run_dir):
        steps.append(int(row["env_step"]))
        returns.append(float(row["return"]))
    return np.asarray(steps, dtype=float), np.asarray(returns, dtype=float)


def trial_evaluation_rows(root: str, run_dir: str, trial_id: str) -> list[dict]:
    """The rows of trial ``trial_id``'s matched evaluations, ``run_dir`` being its directory: where
    it continues a killed attempt of itself (``<id>.part<k>``), that attempt's rows up to the step it
    continued from (the evaluation at a checkpoint's step comes before the checkpoint), then its
    own ``evaluations.csv``'s, as they are. A continuation of another trial has only its own."""
    from baselines.experiment import trial_of_dir

    with open(os.path.join(run_dir, "evaluations.csv"), newline="") as f:
        own = list(csv.DictReader(f))
    with open(os.path.join(run_dir, "config.json")) as f:
        config = json.load(f)
    if not config.get("resumed_from"):
        return own
    before = _locate(root, config["resumed_from"])
    name = os.path.basename(before)
    if name == trial_id or trial_of_dir(name) != trial_id:
        return own  # it continues another trial
    start = int(config.get("resumed_counters", {}).get("env_step", 0))
    return [row for row in trial_evaluation_rows(root, before, trial_id) if int(row["env_step"]) <= start] + own


def trial_evaluations(root: str, run_dir: str, trial_id: str) -> dict:
    """The matched evaluations of trial ``trial_id`` (as :func:`baselines.counterfactual.read_evaluations`)
    across its killed attempts: :func:`trial_evaluation_rows`."""
    rows = trial_evaluation_rows(root, run_dir, trial_id)
    merged = evaluations_of_rows(rows, os.path.join(run_dir, "evaluations.csv"))
    return {condition: dict(sorted(curve.items())) for condition, curve in merged.items()}


def fault_step(run_dir: str) -> int | None:
    """The env step at which the trial's own (last) trainer fault fired, ``run_dir`` being one of
    its run directories (``<root>/trials/<id>``): the faults its ``trainer_faults.csv`` lists from the
    step the trial began on (:func:`baselines.experiment.trial_start`). Earlier ones are its parent's,
    carried over; a fault fired by a killed attempt that this run continues is the trial's own."""
    from baselines.experiment import trial_of_dir, trial_start

    run_dir = os.path.abspath(run_dir)
    path = os.path.join(run_dir, "trainer_faults.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    begun = trial_start(os.path.dirname(os.path.dirname(run_dir)), run_dir, trial_of_dir(os.path.basename(run_dir)))
    own = [int(r["env_step"]) for r in rows if int(r["env_step"]) >= begun]
    return own[-1] if own else None


class Experiment:
    """An experiment directory, read: its plan, and per part the trial's result and curves."""

    def __init__(self, path: str):
        self.path = os.path.abspath(path)
        self.root = os.path.dirname(self.path)
        with open(os.path.join(self.path, "plan.json")) as f:
            self.plan = json.load(f)
        self.name = self.plan["experiment"]
        self.budget = self.plan["budget"]
        self.algos = self.plan["algos"]
        self.seeds = self.plan["seeds"]
        self.results: dict[str, dict] = {}
        self.missing: list[str] = []
        for tid in self.plan["trials"]:
            path = os.path.join(self.root, "trials", tid, "trial.json")
            if os.path.exists(path):
                with open(path) as f:
                    self.results[tid] = json.load(f)
            else:
                self.missing.append(tid)
        self._history: dict[str, tuple] = {}

    def parts(self, **where) -> list[dict]:
        return [p for p in self.plan["parts"] if p["trial"] in self.results
                and all(p.get(k) == v for k, v in where.items())]

    def run_dir(self, tid: str) -> str:
        return os.path.join(self.root, "trials", tid)

    def history(self, tid: str):
        if tid not in self._history:
            self._history[tid] = history(self.root, self.run_dir(tid))
        return self._history[tid]

    def begun(self, tid: str) -> int:
        """The env step the trial started at (:func:`baselines.experiment.trial_start`)."""
        from baselines.experiment import trial_start

        return trial_start(self.root, self.run_dir(tid), tid)

    def own_curve(self, tid: str) -> tuple[np.ndarray, np.ndarray]:
        """``(env steps since the trial began, returns)`` of the trial's own episodes."""
        steps, returns = self.history(tid)
        begun = self.begun(tid)
        keep = steps > begun
        return steps[keep] - begun, returns[keep]

    def own_returns(self, tid: str) -> np.ndarray:
        """The trial's own episodes' returns (after the step it continued from)."""
        return self.own_curve(tid)[1]

    def evaluations(self, tid: str) -> dict:
        """The trial's matched evaluations (a budget with ``eval_every``): :func:`trial_evaluations`
        (its ``evaluations.csv``, with those of a killed attempt it continues)."""
        cache = self.__dict__.setdefault("_evaluations", {})
        if tid not in cache:
            cache[tid] = trial_evaluations(self.root, self.run_dir(tid), tid)
        return cache[tid]

    @property
    def matched(self) -> bool:
        """Whether the trials were evaluated at matched env steps (``eval_every`` in the budget)."""
        return bool(self.budget.get("eval_every"))


# -- statistics ------------------------------------------------------------------------------------
def _quiet():
    """arch (rliable's bootstrap) warns that the ``RandomState`` rliable hands it is deprecated."""
    import warnings

    warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)


@contextlib.contextmanager
def _seeded(seed: int):
    """rliable's bootstraps draw their resampling indices from NumPy's global generator
    (``np.random.choice`` in ``StratifiedBootstrap.update_indices``), whatever ``random_state`` it
    is given: seed that generator for the call and put its state back after, so an interval is the
    same in every process and leaves the caller's random stream alone."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def iqm(scores) -> float:
    """rliable's interquartile mean (``metrics.aggregate_iqm``: scipy's 25% trimmed mean over all
    entries), computed without scipy's per-call overhead — the bootstrap calls it thousands of times."""
    values = np.sort(np.asarray(scores, dtype=float).ravel())
    cut = int(0.25 * values.size)
    return float(values[cut:values.size - cut].mean())


def iqm_ci(values, reps: int = REPS, seed: int = 0) -> tuple[float, float, float]:
    """IQM over seeds and its 95% stratified-bootstrap interval (rliable's bootstrap)."""
    from rliable import library as rly

    _quiet()
    scores = np.asarray(values, dtype=float).reshape(-1, 1)
    with _seeded(seed):
        point, interval = rly.get_interval_estimates(
            {"x": scores}, lambda s: np.array([iqm(s)]), reps=reps, random_state=np.random.RandomState(seed))
    return float(point["x"][0]), float(interval["x"][0, 0]), float(interval["x"][1, 0])


def fmt(stat) -> str:
    if stat is None:
        return "n/a"
    point, low, high = stat
    if low is None:
        return f"{point:.2f} (one seed)"
    return f"{point:.2f} [{low:.2f}, {high:.2f}]"


def binned_curves(curves, end: int, bins: int = BINS):
    """Per seed the mean return of the episodes in each of ``bins`` equal env-step bins up to
    ``end``; returns ``(bin centres, array seeds × bins)`` (NaN-free: an empty bin takes the
    previous bin's value)."""
    edges = np.linspace(0, end, bins + 1)
    out = np.zeros((len(curves), bins))
    for i, (steps, returns) in enumerate(curves):
        idx = np.clip(np.searchsorted(edges, steps, side="left") - 1, 0, bins - 1)
        for b in range(bins):
            sel = returns[idx == b]
            out[i, b] = sel.mean() if sel.size else (out[i, b - 1] if b else (returns[0] if returns.size else 0.0))
    return (edges[:-1] + edges[1:]) / 2, out


def curve_band(matrix, reps: int = CURVE_REPS, seed: int = 0):
    """IQM per column and its 95% interval (rliable), for a seeds × points matrix."""
    import scipy.stats
    from rliable import library as rly

    _quiet()
    # per column the statistic of rliable's ``aggregate_iqm`` (a 25% trimmed mean), in one call
    with _seeded(seed):
        point, interval = rly.get_interval_estimates(
            {"c": matrix}, lambda s: scipy.stats.trim_mean(s, proportiontocut=0.25, axis=0),
            reps=reps, random_state=np.random.RandomState(seed))
    return point["c"], interval["c"][0], interval["c"][1]


# -- figures ---------------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def _curves_figure(path: str, title: str, groups: list[tuple[str, list]], end: int, fault_steps=(),
                   start: int = 0) -> str:
    """Learning curves: per group the IQM over seeds of binned training returns and its 95% band."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for label, curves in groups:
        if not curves:
            continue
        shifted = [(s - start, r) for s, r in curves]
        x, matrix = binned_curves(shifted, end - start)
        mid, low, high = curve_band(matrix)
        ax.plot(x + start, mid, label=f"{label} (n={len(curves)})")
        ax.fill_between(x + start, low, high, alpha=0.2)
    for n in fault_steps:
        ax.axvline(n, color="k", linestyle="--", linewidth=1)
    if fault_steps:
        ax.text(fault_steps[0], ax.get_ylim()[1], " fault", va="top", fontsize=8)
    ax.set_xlabel("env steps (one per env copy per step)")
    ax.set_ylabel("training episode return (IQM over seeds, 95% CI)")
    ax.set_title(title)
    ax.legend(fontsize=7)
    return _save(fig, path)


def _paths_figure(path: str, title: str, panels: list[tuple[str, list[tuple[str, list]]]]) -> str:
    """Torso x–y paths: one panel per entry, each with labelled paths."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(4.5 * len(panels), 4), squeeze=False)
    for ax, (name, paths) in zip(axes[0], panels):
        for label, xy in paths:
            if xy:
                xy = np.asarray(xy)
                ax.plot(xy[:, 0], xy[:, 1], label=label)
                ax.plot(xy[-1, 0], xy[-1, 1], "o", color=ax.lines[-1].get_color(), markersize=3)
        ax.plot(0, 0, "k+")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("torso x (m)")
        ax.set_ylabel("torso y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)


def _bars_figure(path: str, title: str, ylabel: str, groups: dict[str, dict[str, tuple]]) -> str:
    """Grouped bars with 95% intervals: ``groups[algo][category] = (point, low, high)``."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    algos = list(groups)
    cats = sorted({c for g in groups.values() for c in g})
    width = 0.8 / max(1, len(cats))
    for k, cat in enumerate(cats):
        xs, ys, err = [], [], [[], []]
        for i, algo in enumerate(algos):
            if cat in groups[algo]:
                point, low, high = groups[algo][cat]
                xs.append(i + k * width)
                ys.append(point)
                err[0].append(point - low)
                err[1].append(high - point)
        ax.bar(xs, ys, width, yerr=err, capsize=3, label=cat)
    ax.set_xticks([i + width * (len(cats) - 1) / 2 for i in range(len(algos))], algos)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _profile_figure(path: str, title: str, scores: dict[str, np.ndarray]) -> str:
    """rliable performance profiles of raw returns (runs × arms per learner)."""
    from rliable import library as rly
    from rliable import plot_utils

    plt = _plt()
    everything = np.concatenate([s.ravel() for s in scores.values()])
    taus = np.linspace(everything.min(), everything.max(), 50)
    with _seeded(0):
        profiles, cis = rly.create_performance_profile(scores, taus, reps=CURVE_REPS)
    fig, ax = plt.subplots(figsize=(7, 4))
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, ax=ax,
                                         xlabel="episode return τ", ylabel="fraction of runs with return > τ")
    ax.legend(list(scores), fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def _table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


_CLAIM = re.compile(r"^(?P<claim>.*?) \((?P<case>[^()]*)\)$")
#: the order the summary lists verdicts in
_VERDICT_ORDER = ("supported", "contradicted", "undecided at this budget")


def claim_summary(verdicts: list[list]) -> str:
    """One line per claim of the verdict table (rows ``[experiment, "claim (case)", source, ...,
    verdict]``: the case is the learner and the leg, the source the claim's
    :attr:`baselines.claims.Claim.label`): where the claim comes from and which cases support it,
    contradict it, or leave it undecided; the plain answer per claim over the learners."""
    claims: dict[tuple[str, str], tuple[str, dict[str, list[str]]]] = {}
    for row in verdicts:
        exp, name, label, v = row[0], row[1], row[2], row[-1]
        m = _CLAIM.match(name)
        claim, case = (m["claim"], m["case"]) if m else (name, "")
        key = "too few seeds" if v.startswith("too few seeds") else v
        claims.setdefault((exp, claim), (label, {}))[1].setdefault(key, []).append(case)
    lines = []
    for (exp, claim), (label, by) in claims.items():
        n = sum(len(c) for c in by.values())
        order = list(_VERDICT_ORDER) + sorted(k for k in by if k not in _VERDICT_ORDER)
        parts = [f"{k} in {len(by[k])} of {n} ({'; '.join(by[k])})" for k in order if k in by]
        lines.append(f"- {exp}, **{claim}** ({label}): " + ", ".join(parts) + ".")
    return "\n".join(lines)


def claim_sources(names) -> str:
    """Where the claims behind ``names`` (a report page's ``"text (case)"``) come from: a section
    with one line per claim, its source, what it compares and, for report 001's claims, report
    001's sentence (:attr:`baselines.claims.Claim.quote`); ``""`` for no names."""
    claims = dict.fromkeys(registry.of_name(n) for n in names)
    lines = []
    for c in claims:
        quote = f' Report 001: "{c.quote}"' if c.quote else ""
        lines.append(f"- **{c.text}** (`{c.id}`): {c.label}; compares {c.compares}.{quote}")
    return "## Where the claims come from\n\n" + "\n".join(lines) + "\n" if lines else ""


def _img(path: str, base: str, alt: str) -> str:
    return f"![{alt}]({os.path.relpath(path, base)})"


# -- the sections ----------------------------------------------------------------------------------
def _by_seed(exp: Experiment, **where) -> dict[int, str]:
    return {p["seed"]: p["trial"] for p in exp.parts(**where)}


def _eval(exp: Experiment, tid: str, key: str = "end") -> dict:
    return exp.results[tid]["evaluation"].get(key, {})


class Claims(dict):
    """A section's claims, ``{name: Test}`` over all its seeds, and in :attr:`halves` each claim's
    tests on the lower and the upper half of its seeds (the stability check of issue 33: does a
    verdict hold on both halves?)."""

    def __init__(self):
        super().__init__()
        self.halves: dict[str, tuple] = {}


class Decided(dict):
    """A section's ``{name: Verdict}``; :attr:`halves` holds each claim's verdicts on the two
    halves of its seeds (each half its own family, as the whole)."""

    def __init__(self, verdicts: dict, halves: dict):
        super().__init__(verdicts)
        self.halves = halves


def _test(paired: bool, x: dict, y: dict, seeds=None):
    """The claim's test on ``seeds`` (all the arms have by default); ``None`` below 2 seeds."""
    if paired:
        common = sorted((set(x) & set(y)) if seeds is None else (set(x) & set(y) & set(seeds)))
        return stats.paired([x[s] for s in common], [y[s] for s in common]) if len(common) >= 2 else None
    xs = sorted(x if seeds is None else set(x) & set(seeds))
    ys = sorted(y if seeds is None else set(y) & set(seeds))
    return stats.unpaired([x[s] for s in xs], [y[s] for s in ys]) if min(len(xs), len(ys)) >= 2 else None


def _claim(claims: dict, name: str, x: dict, y: dict) -> str | None:
    """Enter claim ``name`` (``"text (case)"``, its text one of :data:`baselines.claims.CLAIMS`)
    in ``claims`` with its test of ``x`` against ``y`` (``{seed: value}``, ``None`` values left
    out): :func:`baselines.stats.paired` over the seeds both arms have where the claim's arms are
    paired, else :func:`baselines.stats.unpaired` over each arm's own seeds. Returns ``name`` once
    entered, ``None`` (nothing entered) below 2 seeds (pairs, or in either arm)."""
    x = {s: v for s, v in x.items() if v is not None}
    y = {s: v for s, v in y.items() if v is not None}
    paired = registry.of_name(name).paired
    test = _test(paired, x, y)
    if test is None:
        return None
    claims[name] = test
    if isinstance(claims, Claims):
        seeds = sorted(set(x) | set(y))
        low, high = seeds[:len(seeds) // 2], seeds[len(seeds) // 2:]
        claims.halves[name] = (_test(paired, x, y, low), _test(paired, x, y, high))
    return name


def _p(p: float) -> str:
    return f"{p:.3g}"


def _seeds(test: stats.Test) -> str:
    return f"{test.n} paired seeds" if test.kind == "paired" else f"{test.n} vs {test.m} seeds"


def _effect(test: stats.Test) -> str:
    return f"{test.effect:.2f} [{test.low:.2f}, {test.high:.2f}]"


def _holm_p(verdict: stats.Verdict) -> str:
    """The Holm-adjusted p-value; ``n/a`` for a claim left out of its family (too few seeds)."""
    return "n/a" if verdict.adjusted_p is None else _p(verdict.adjusted_p)


def _decide(claims: dict, lines: list, references=()) -> tuple[list[str], dict]:
    """Decide a section's family and write its lines. ``claims``: the section's ``{name: Test}``
    (:func:`_claim`); the names in ``references`` are reference lines, shown with their test but
    not claims: they stay out of the family. The others are decided together (:func:`baselines.stats.decide`, each claim's
    direction from :mod:`baselines.claims`). ``lines``: the section's text, a claim's line given
    as ``(name, what, after)`` and written ``- what: <test and verdict>`` followed by ``after``
    (text, or a function of the verdict text). Returns the lines and ``{name: Verdict}``."""
    family = {n: t for n, t in claims.items() if n not in references}
    direction = {n: registry.of_name(n).direction for n in family}
    verdicts = stats.decide(family, ALPHA, direction)
    halves = {}
    for k in (0, 1):  # each half of the seeds decided as a family of its own
        half = {n: claims.halves[n][k] for n in family if n in getattr(claims, "halves", {})
                and claims.halves[n][k] is not None}
        for n, v in stats.decide(half, ALPHA, {n: direction[n] for n in half}).items():
            halves.setdefault(n, [None, None])[k] = v
    out = []
    for line in lines:
        if isinstance(line, str):
            out.append(line)
            continue
        name, what, after = line
        t = claims[name]
        result = f"mean difference {_effect(t)}, P(improvement) {t.poi:.2f}, p = {_p(t.p)}"
        if name in verdicts:
            v = verdicts[name]
            result += f", Holm p = {_holm_p(v)}, {_seeds(t)}: **{v.verdict}**"
            after = after(v.verdict) if callable(after) else after
        else:
            result += f", {_seeds(t)} (a reference, not a claim: no verdict)"
        out.append(f"- {what}: {result}{after or ''}.")
    return out, Decided(verdicts, halves)


def _stat_or_none(values):
    """IQM and interval of the values given (``None`` entries left out), the value alone for one
    seed (no interval), ``None`` for none."""
    values = [v for v in values if v is not None]
    if len(values) == 1:
        return (float(values[0]), None, None)
    return iqm_ci(values) if values else None


def _recovery_cell(metrics: list[dict]) -> str:
    defined = [m for m in metrics if m["recovery_defined"]]
    if not defined:
        return "n/a"
    censored = [m["recovery"] if m["recovery"] is not None else m["episodes_after"] for m in defined]
    recovered = sum(m["recovery"] is not None for m in defined)
    return f"{fmt(_stat_or_none(censored))} ({recovered}/{len(defined)} recovered)"


def _fault_metrics_by_seed(exp: Experiment, trials: dict, at: int, window: int, span: int | None = None) -> dict:
    """:func:`fault_metrics` of each seed's trial, split at env step ``at`` (with ``span``, only the
    episodes up to ``span`` env steps after the fault count as after it); a trial with fewer than
    ``window`` episodes on a side (a tiny budget) is left out."""
    out = {}
    for seed, tid in trials.items():
        steps, returns = exp.history(tid)
        after = (steps > at) & (steps <= at + span) if span is not None else steps > at
        if (steps <= at).sum() >= window and after.sum() >= window:
            out[seed] = fault_metrics(returns[steps <= at], returns[after], window)
    return out


def _effects_by_seed(exp: Experiment, trials: dict, healthy: dict, at: int, fault: str | None) -> dict:
    """:func:`baselines.counterfactual.fault_effects` of each seed's fault trial against that
    seed's healthy run (its continuation of the same checkpoint), at matched evaluation steps."""
    return {seed: fault_effects(exp.evaluations(tid), exp.evaluations(healthy[seed]), at, fault)
            for seed, tid in trials.items() if seed in healthy}


def _at_end(exp: Experiment, trials: dict, step: int) -> dict:
    """Each seed's matched evaluation return at env step ``step`` (``None`` where missing)."""
    return {seed: exp.evaluations(tid).get("current", {}).get(step) for seed, tid in trials.items()}


def _matched_malfunction(exp: Experiment, algo: str, healthy: dict, finals: dict, ratio: dict, rows: list,
                         span: int, groups: list) -> None:
    """The malfunction measures against the counterfactual (a budget with ``eval_every``): for each
    leg and fault time, each seed's fault run against its own healthy continuation at matched
    evaluation steps (:mod:`baselines.counterfactual`). Fills ``finals`` (the evaluation return at
    ``T``, under the fault), ``ratio`` (the return relative to the healthy continuation's,
    ``span`` env steps after every fault time), the table ``rows`` and the figure's training-curve
    ``groups``."""
    T, fault_steps = exp.budget["steps"], exp.budget["fault_steps"]
    for leg in ("leg_1", "leg_2"):
        for at in fault_steps:
            trials = _by_seed(exp, arm="malfunction", algo=algo, leg=leg, fault_step=at)
            groups.append((f"dead({leg}) at {at}", [exp.history(t) for t in trials.values()]))
            effects = _effects_by_seed(exp, trials, healthy, at, f"dead({leg})")
            finals[(algo, leg, at)] = _at_end(exp, trials, T)
            ratio[(algo, leg, at)] = {s: at_step(e, "relative", at + span) for s, e in effects.items()}
            es = list(effects.values())
            recovered = [e for e in es if e["recovered"]]
            recovery = (f"{fmt(_stat_or_none([e['recovery'] for e in recovered]))} ({len(recovered)}/{len(es)} "
                        f"recovered)") if es else "n/a"
            rows.append([algo, f"{leg} ({_leg_name(leg)})", at,
                         fmt(_stat_or_none([e["immediate_cost"] for e in es])),
                         fmt(_stat_or_none([at_step(e, "shortfall", T) for e in es])),
                         fmt(_stat_or_none([at_step(e, "relative", at + span) for e in es])),
                         fmt(_stat_or_none([at_step(e, "adaptation", T) for e in es])), recovery,
                         fmt(_stat_or_none(list(finals[(algo, leg, at)].values())))])
        start = _by_seed(exp, arm="from_start", algo=algo, leg=leg)
        groups.append((f"dead({leg}) from the start", [exp.history(t) for t in start.values()]))
        finals[(algo, leg, "from_start")] = _at_end(exp, start, T)
        rows.append([algo, f"{leg} ({_leg_name(leg)})", "start", "", "", "", "", "",
                     fmt(_stat_or_none(list(finals[(algo, leg, "from_start")].values())))])


MATCHED_HEADER = ["algo", "dead leg", "fault at (env step)", "immediate cost (healthy policy, leg dead)",
                  "shortfall at T (healthy continuation minus fault run)",
                  "relative return, equal steps after the fault", "adaptation at T (fault run minus healthy policy "
                  "under the fault)", f"recovery (env steps to {MATCHED_RECOVERY:.0%} of the healthy continuation)",
                  "evaluation return at T"]


def malfunction_section(exp: Experiment, window: int = WINDOW) -> tuple[str, dict]:
    out, claims = [], Claims()
    T = exp.budget["steps"]
    fault_steps = exp.budget["fault_steps"]
    rows, finals = [], {}
    # (algo, leg, N) -> {seed: return / pre-fault return, the same env steps after every fault time
    # (the span the latest fault leaves): the fault times compare at equal training after the fault
    ratio = {}
    span = T - max(fault_steps)
    for algo in exp.algos:
        healthy = _by_seed(exp, arm="healthy", algo=algo)
        groups = [("healthy", [exp.history(t) for t in healthy.values()])]
        if exp.matched:
            _matched_malfunction(exp, algo, healthy, finals, ratio, rows, span, groups)
        for leg in ("leg_1", "leg_2") if not exp.matched else ():
            start = _by_seed(exp, arm="from_start", algo=algo, leg=leg)
            for at in fault_steps:
                trials = _by_seed(exp, arm="malfunction", algo=algo, leg=leg, fault_step=at)
                metrics = _fault_metrics_by_seed(exp, trials, at, window)
                ratio[(algo, leg, at)] = {s: m["final_ratio"] for s, m in
                                          _fault_metrics_by_seed(exp, trials, at, window, span).items()}
                finals[(algo, leg, at)] = {s: m["final"] for s, m in metrics.items()}
                groups.append((f"dead({leg}) at {at}", [exp.history(t) for t in trials.values()]))
                ms = list(metrics.values())
                rows.append([algo, f"{leg} ({_leg_name(leg)})", at, fmt(_stat_or_none([m["pre"] for m in ms])),
                             fmt(_stat_or_none([m["drop"] for m in ms])), _recovery_cell(ms),
                             fmt(_stat_or_none([m["final_ratio"] for m in ms])),
                             fmt(_stat_or_none([np.mean(_eval(exp, t)["distances"]) for t in trials.values()])),
                             fmt(_stat_or_none([np.mean(_eval(exp, t)["ctrl_costs"]) for t in trials.values()]))])
            from_start = {s: float(np.mean(exp.own_returns(t)[-window:])) for s, t in start.items()}
            finals[(algo, leg, "from_start")] = from_start
            groups.append((f"dead({leg}) from the start", [exp.history(t) for t in start.values()]))
            rows.append([algo, f"{leg} ({_leg_name(leg)})", "start", "", "", "", "",
                         fmt(_stat_or_none([np.mean(_eval(exp, t)["distances"]) for t in start.values()])),
                         fmt(_stat_or_none([np.mean(_eval(exp, t)["ctrl_costs"]) for t in start.values()]))])
        if any(c for _, c in groups):
            fig = _curves_figure(os.path.join(exp.path, f"curves_{algo}.png"),
                                 f"malfunction: {algo}, faulty ant 4x2", groups, T, fault_steps)
            out.append(_img(fig, exp.path, f"malfunction curves {algo}"))
        paths = []
        for leg in ("leg_1", "leg_2"):
            trials = _by_seed(exp, arm="malfunction", algo=algo, leg=leg, fault_step=max(fault_steps))
            if trials:
                tid = trials[min(trials)]
                ev = exp.results[tid]["evaluation"]
                h = healthy.get(min(trials))
                panel = [("before the fault (healthy)", (ev.get("before", {}).get("paths") or [None])[0]),
                         ("right after (same policy, faulty)", (ev.get("after", {}).get("paths") or [None])[0]),
                         ("end (faulty)", (ev["end"].get("paths") or [None])[0])]
                if h is not None:
                    panel.append(("healthy run's end", (_eval(exp, h).get("paths") or [None])[0]))
                paths.append((f"dead({leg}) at {max(fault_steps)}, seed {min(trials)}", panel))
        if paths:
            fig = _paths_figure(os.path.join(exp.path, f"paths_{algo}.png"), f"torso paths: {algo}", paths)
            out.append(_img(fig, exp.path, f"torso paths {algo}"))
    table = _table(MATCHED_HEADER if exp.matched else
                   ["algo", "dead leg", "fault at (env step)", "pre-fault return", "drop right after",
                    f"recovery (episodes to {RECOVERY_FRACTION:.0%} of pre)", "final / pre",
                    "distance (m, eval)", "control cost applied (eval)"], rows)
    scores = {algo: np.array([[finals.get((algo, leg, at), {}).get(s, np.nan) for leg in ("leg_1", "leg_2")
                               for at in fault_steps] for s in exp.seeds]) for algo in exp.algos}
    scores = {a: s[~np.isnan(s).any(axis=1)] for a, s in scores.items()}
    scores = {a: s for a, s in scores.items() if len(s)}
    if scores:
        what = "evaluation return at T" if exp.matched else "final training return"
        fig = _profile_figure(os.path.join(exp.path, "profile_final.png"),
                              f"{what} after the malfunction (all legs and fault times)", scores)
        out.append(_img(fig, exp.path, "performance profile"))
    # claims: the front-left malfunction is worse than the hind leg's; fault time
    lines = []
    last = max(fault_steps)
    for algo in exp.algos:
        # both legs' runs continue the same healthy checkpoint: their final returns compare directly
        c = _claim(claims, f"front-left worse than hind leg ({algo})", finals.get((algo, "leg_2", last), {}),
                   finals.get((algo, "leg_1", last), {}))
        final = "evaluation return at T" if exp.matched else "final return"
        if c:
            lines.append((c, f"**{algo}**: {final} after the back-left fault minus after the front-left "
                             f"fault, both from the same healthy model at {last}", ""))
        if len(fault_steps) > 1:
            early, late = min(fault_steps), max(fault_steps)
            for leg in ("leg_1", "leg_2"):
                c = _claim(claims, f"later fault adapts better ({algo}, {leg})", ratio.get((algo, leg, late), {}),
                           ratio.get((algo, leg, early), {}))
                measure = ("evaluation return / the healthy continuation's" if exp.matched
                           else "return / pre-fault return")
                if c:
                    lines.append((c, f"**{algo}**, dead {leg}: {measure} {span} env steps after "
                                     f"the fault, fault at {late} minus at {early}", _adaptation))
        for leg in ("leg_1", "leg_2"):
            c = _claim(claims, f"healthy pre-training beats training with the fault ({algo}, {leg})",
                       finals.get((algo, leg, last), {}), finals.get((algo, leg, "from_start"), {}))
            if c:
                lines.append((c, f"**{algo}**, dead {leg}: {final}, fault at {last} minus leg dead from the "
                                 f"start", ""))
    lines, verdicts = _decide(claims, lines)
    if exp.matched:
        measured = (f"Every trial is evaluated every {exp.budget['eval_every']} env steps ({exp.budget['eval_episodes']} "
                    f"deterministic episodes, under its faults; the healthy run also with each leg dead), and each "
                    f"fault run is measured against its own healthy continuation of the same checkpoint at those "
                    f"steps (`baselines/counterfactual.py`): the immediate cost is the healthy policy at the fault "
                    f"time with the leg dead; the shortfall, the healthy continuation's return minus the fault "
                    f"run's; adaptation, the fault run's return minus the healthy continuation's policy under the "
                    f"same fault. IQM over seeds with 95% bootstrap intervals.")
    else:
        measured = (f"Returns are training returns (exploring policies), IQM over seeds with 95% bootstrap "
                    f"intervals; windows of {window} episodes. Distance and control cost: "
                    f"{exp.budget['eval_episodes']} deterministic evaluation episodes of the final policy under its "
                    f"faults.")
    text = [f"## Malfunction\n\nFaulty ant 4x2 `PAPER_R2`, {T} env steps per run; the leg's motors die "
            f"(`dead`) at env step {', '.join(map(str, fault_steps))} (episode {', '.join(str(n // 100) for n in fault_steps)} of "
            f"all copies) and the run continues to {T}; beside it the healthy run and the leg dead from the "
            f"start. {measured}\n", table, "",
            "### Claims and open questions\n", *lines, "", *out]
    return "\n".join(text) + "\n", verdicts


def _adaptation(verdict: str) -> str:
    word = {"supported": "helps", "contradicted": "hurts"}.get(verdict, "neither clearly helps nor hurts")
    return f"; longer healthy training {word} adaptation"


def _leg_name(leg: str) -> str:
    from baselines.experiment import LEG_NAMES

    return LEG_NAMES.get(leg, leg)


#: a policy whose torso moves less than this far forward in an episode of 100 steps (5 s) is
#: standing still (random actions: about 0 ± 0.5 m)
STANDING_STILL_M = 1.0


def rewards_section(exp: Experiment, window: int = WINDOW) -> tuple[str, dict]:
    rows, claims, lines, figs = [], Claims(), [], []
    T = exp.budget["steps"]
    for algo in exp.algos:
        arms = {preset: _by_seed(exp, arm=preset, algo=algo) for preset in ("PAPER_R1", "PAPER_R2")}
        dist = {p: {s: float(np.mean(_eval(exp, t)["distances"])) for s, t in arms[p].items()} for p in arms}
        for preset, trials in arms.items():
            evs = [_eval(exp, t) for t in trials.values()]
            rows.append([algo, preset, fmt(_stat_or_none([np.mean(exp.own_returns(t)[-window:]) for t in trials.values()])),
                         fmt(_stat_or_none([np.mean(e["returns"]) for e in evs])),
                         fmt(_stat_or_none([np.mean(e["distances"]) for e in evs])),
                         fmt(_stat_or_none([np.mean(e["ctrl_costs"]) for e in evs]))])
        c = _claim(claims, f"R2 moves farther than R1 ({algo})", dist["PAPER_R2"], dist["PAPER_R1"])
        if c:
            said = []
            for preset in ("PAPER_R1", "PAPER_R2"):
                moving = iqm_ci(list(dist[preset].values()))
                moves = ("it moves" if moving[1] > STANDING_STILL_M else
                         "it stands still" if moving[2] < STANDING_STILL_M else
                         "moving or standing still is undecided")
                said.append(f"under {preset[-2:]} the torso travels {fmt(moving)} m per episode: {moves}")
            lines.append((c, f"**{algo}**: evaluation distance under R2 minus under R1 (m)",
                          "; " + "; ".join(said) + f" (threshold {STANDING_STILL_M} m)"))
        groups = [(preset, [exp.history(t) for t in arms[preset].values()]) for preset in arms]
        if any(c for _, c in groups):
            figs.append(_img(_curves_figure(os.path.join(exp.path, f"curves_{algo}.png"),
                                            f"rewards: {algo} (each under its own reward)", groups, T),
                             exp.path, f"curves {algo}"))
        panel = []
        for preset in arms:
            if arms[preset]:
                tid = arms[preset][min(arms[preset])]
                panel.append((preset, (_eval(exp, tid).get("paths") or [None])[0]))
        if panel:
            figs.append(_img(_paths_figure(os.path.join(exp.path, f"paths_{algo}.png"),
                                           f"torso paths, R1 vs R2: {algo} (seed {min(arms['PAPER_R2'] or arms['PAPER_R1'])})",
                                           [("final policy", panel)]), exp.path, f"paths {algo}"))
    # report 001: MADDPG "suffers tremendously" in control cost: its applied control under R2 against
    # every other learner's (independent runs: unpaired)
    cost = {algo: {s: float(np.mean(_eval(exp, t)["ctrl_costs"])) for s, t in _by_seed(exp, arm="PAPER_R2", algo=algo).items()}
            for algo in exp.algos}
    for other in (a for a in exp.algos if a != "maddpg") if "maddpg" in exp.algos else ():
        c = _claim(claims, f"MADDPG's control cost is high ({other})", cost["maddpg"], cost[other])
        if c:
            lines.append((c, f"**maddpg** against **{other}**: control cost applied in evaluation under R2, MADDPG's "
                             f"minus {other}'s", ""))
    lines, verdicts = _decide(claims, lines)
    table = _table(["algo", "reward", "final training return", "eval return", "distance (m)",
                    "control cost applied"], rows)
    text = ["## Rewards\n\nReport §5.4.1's two reward settings, healthy 4x2, "
            f"{T} env steps: `PAPER_R1` (contact forces in the observation and their cost) and `PAPER_R2` "
            "(no contact forces, healthy reward 0.1). Returns are each under its own reward (not comparable "
            "across the two); distance and applied control cost are.\n", table, "", "### Claims\n", *lines, "", *figs]
    return "\n".join(text) + "\n", verdicts


def transfer_section(exp: Experiment, window: int = WINDOW) -> tuple[str, dict]:
    rows, claims, lines, figs, references = [], Claims(), [], [], set()
    L = exp.budget["transfer_steps"]
    for algo in exp.algos:
        for after, leg in (("leg_1", "leg_4"), ("leg_2", "leg_3")):
            arms = {arm: _by_seed(exp, arm=arm, algo=algo, leg=leg) for arm in ("from_malfunction", "from_healthy", "scratch")}
            own = {arm: {s: exp.own_returns(t) for s, t in trials.items()} for arm, trials in arms.items()}
            if not own["scratch"]:
                continue
            if exp.matched:  # deterministic evaluations at the same env steps of every arm
                curves = {arm: {s: exp.evaluations(t)["current"] for s, t in trials.items()} for arm, trials in arms.items()}
                first = {arm: {s: c[min(c)] for s, c in cs.items()} for arm, cs in curves.items()}
                for arm, cs in curves.items():
                    rows.append([algo, f"{leg} after {after}", arm.replace("_", " "),
                                 fmt(_stat_or_none([first[arm][s] - first["scratch"][s] for s in cs
                                                    if s in first["scratch"]])) if arm != "scratch" else "0",
                                 fmt(_stat_or_none(list(first[arm].values()))),
                                 fmt(_stat_or_none([c[max(c)] for c in cs.values()]))])
            else:
                _transfer_rows(rows, algo, after, leg, own, window)
                first = {arm: {s: float(np.mean(r[:window])) for s, r in o.items()} for arm, o in own.items()}
            # the claim is against the healthy model at equal total steps; scratch is a reference (issue 33)
            for other in ("from_healthy", "scratch"):
                c = _claim(claims, f"malfunction experience helps transfer vs {other.replace('_', ' ')} ({algo}, {leg})",
                           first["from_malfunction"], first[other])
                if c:
                    if other == "scratch":
                        references.add(c)
                    start = "first matched evaluation" if exp.matched else f"first-{window}-episode return"
                    lines.append((c, f"**{algo}**, {leg} dead after {after}: {start} from the "
                                     f"malfunction model minus {other.replace('_', ' ')}", ""))
            figs.append(_img(_curves_figure(os.path.join(exp.path, f"curves_{algo}_{leg}.png"),
                                            f"transfer: {algo}, dead {leg} (after {after})",
                                            [(arm.replace("_", " "), [exp.own_curve(t) for t in trials.values()])
                                             for arm, trials in arms.items()], int(L)),
                             exp.path, f"transfer {algo} {leg}"))
    lines, verdicts = _decide(claims, lines, references)
    if exp.matched:
        table = _table(["algo", "dead leg", "start", "jumpstart vs scratch (first matched evaluation)",
                        "first matched evaluation", "last evaluation"], rows)
    else:
        table = _table(["algo", "dead leg", "start", "jumpstart vs scratch",
                        f"episodes to {TRANSFER_FRACTION:.0%} of scratch's final", "final return"], rows)
    text = [f"## Transfer\n\n{L} env steps with the adjacent leg dead (front-right after front-left, back-right "
            "after back-left; the first leg repaired), starting from the malfunction run's final model, from the "
            "healthy run's final model, or from scratch. Jumpstart: " +
            ("the first matched evaluation's return" if exp.matched else f"mean return of the first {window} episodes")
            + " minus scratch's (same seed). The claim is judged against the healthy model "
            "at equal total steps (issue 33); the comparison with scratch is a reference line, its test shown "
            "but not decided.\n", table, "", "### Claims\n", *lines, "", *figs]
    return "\n".join(text) + "\n", verdicts


def _transfer_rows(rows: list, algo: str, after: str, leg: str, own: dict, window: int) -> None:
    """The transfer table's rows of one learner and leg from the training returns (no matched
    evaluations): jumpstart vs scratch, episodes to a share of scratch's final, final return."""
    scratch_final = iqm_ci([np.mean(r[-window:]) for r in own["scratch"].values()])[0] \
        if len(own["scratch"]) >= 2 else np.mean([np.mean(r[-window:]) for r in own["scratch"].values()])
    threshold = TRANSFER_FRACTION * scratch_final
    for arm, o in own.items():
        jump = [jumpstart(r, own["scratch"][s], window) for s, r in o.items() if s in own["scratch"]]
        reach = [episodes_to_threshold(r, threshold, window) for r in o.values()]
        reached = sum(x is not None for x in reach)
        censored = [x if x is not None else len(r) for x, r in zip(reach, o.values())]
        rows.append([algo, f"{leg} after {after}", arm.replace("_", " "), fmt(_stat_or_none(jump)) if arm != "scratch" else "0",
                     f"{fmt(_stat_or_none(censored))} ({reached}/{len(reach)} reached)",
                     fmt(_stat_or_none([np.mean(r[-window:]) for r in o.values()]))])


def scaling_section(exp: Experiment, window: int = WINDOW) -> tuple[str, dict]:
    from baselines.experiment import PARTITIONS

    rows, claims, lines = [], Claims(), []
    T = exp.budget["steps"]
    bars = {"final": {}, "sps": {}}
    finals = {}
    for algo in exp.algos:
        for part in PARTITIONS:
            trials = _by_seed(exp, arm=part, algo=algo)
            if not trials:
                continue
            final = {s: float(np.mean(exp.own_returns(t)[-window:])) for s, t in trials.items()}
            finals[(algo, part)] = final
            efficiency = [float(np.mean(exp.own_returns(t))) for t in trials.values()]
            sps = [exp.results[t]["env_steps_per_s"] or 0.0 for t in trials.values()]
            stat = _stat_or_none(list(final.values()))
            if stat and stat[1] is not None:
                bars["final"].setdefault(algo, {})[part] = stat
            rows.append([algo, part, fmt(stat), fmt(_stat_or_none(efficiency)), f"{np.mean(sps):.0f}"])
        for a, b in (("4x2", "2x4"), ("8x1", "4x2")):
            c = _claim(claims, f"{a} beats {b} ({algo})", finals.get((algo, a), {}), finals.get((algo, b), {}))
            if c:
                lines.append((c, f"**{algo}**: final return on {a} minus on {b}", ""))
    lines, verdicts = _decide(claims, lines)
    figs = []
    if bars["final"]:
        figs.append(_img(_bars_figure(os.path.join(exp.path, "scaling_final.png"), f"scaling: final return at {T} env steps",
                                      "final training return (IQM, 95% CI)", bars["final"]), exp.path, "scaling bars"))
    table = _table(["algo", "partition", "final return", "sample efficiency (mean return over training)",
                    "env steps/s (one core)"], rows)
    text = [f"## Scaling\n\nHealthy `PAPER_R2` runs of {T} env steps on 2x4 (2 agents), 4x2 (4) and 8x1 (8). "
            "Env steps/s: each trial's own rate, with the other trials of the experiment sharing the machine.\n",
            table, "", "### How each learner scales\n", *lines, "", *figs]
    return "\n".join(text) + "\n", verdicts


def sensors_section(exp: Experiment, window: int = WINDOW) -> tuple[str, dict]:
    from baselines.experiment import SENSOR_FAULTS

    rows, claims, lines, figs = [], Claims(), [], []
    T = exp.budget["steps"]
    at = max(exp.budget["fault_steps"])
    for algo in exp.algos:
        healthy = _by_seed(exp, arm="healthy", algo=algo)
        groups = [("healthy", [exp.history(t) for t in healthy.values()])]
        drops = {}
        for kind in SENSOR_FAULTS:
            trials = _by_seed(exp, arm=kind, algo=algo)
            groups.append((f"{kind}(leg_1) at {at}", [exp.history(t) for t in trials.values()]))
            if exp.matched:  # the healthy policy at the fault time, with the fault: no training in between
                effects = _effects_by_seed(exp, trials, healthy, at, f"{kind}(leg_1)")
                drops[kind] = {s: e["immediate_cost"] for s, e in effects.items()}
                es = list(effects.values())
                rows.append([algo, f"{kind}(leg_1)", fmt(_stat_or_none([e["immediate_cost"] for e in es])),
                             fmt(_stat_or_none([at_step(e, "shortfall", T) for e in es])),
                             fmt(_stat_or_none([at_step(e, "adaptation", T) for e in es])),
                             fmt(_stat_or_none([at_step(e, "relative", T) for e in es]))])
                continue
            ms = _fault_metrics_by_seed(exp, trials, at, window)
            drops[kind] = {s: m["drop"] for s, m in ms.items()}
            rows.append([algo, f"{kind}(leg_1)", fmt(_stat_or_none([m["pre"] for m in ms.values()])),
                         fmt(_stat_or_none([m["drop"] for m in ms.values()])), _recovery_cell(list(ms.values())),
                         fmt(_stat_or_none([m["final_ratio"] for m in ms.values()]))])
        c = _claim(claims, f"dropout hurts more than noise ({algo})", drops.get("sensor_dropout", {}),
                   drops.get("sensor_noise", {}))
        what = ("immediate cost (the healthy policy at the fault time, evaluated with the fault) of sensor dropout "
                "minus of sensor noise" if exp.matched else "return drop right after sensor dropout minus after "
                                                            "sensor noise")
        if c:
            lines.append((c, f"**{algo}**: {what}", ""))
        if any(c for _, c in groups):
            figs.append(_img(_curves_figure(os.path.join(exp.path, f"curves_{algo}.png"), f"sensors: {algo}", groups,
                                            T, (at,)), exp.path, f"sensor curves {algo}"))
    lines, verdicts = _decide(claims, lines)
    table = _table(["algo", "fault", "immediate cost (healthy policy, with the fault)", "shortfall at T",
                    "adaptation at T", "relative return at T"] if exp.matched else
                   ["algo", "fault", "pre-fault return", "drop right after",
                    f"recovery (episodes to {RECOVERY_FRACTION:.0%} of pre)", "final / pre"], rows)
    text = [f"## Sensors\n\nThe front-left leg's readings go noisy (`sensor_noise`, σ = 0.1) or dark "
            f"(`sensor_dropout`, read 0) at env step {at} of {T}, healthy before; metrics as the malfunction's.\n",
            table, "", "### Findings\n", *lines, "", *figs]
    return "\n".join(text) + "\n", verdicts


def compute_section(exps: list[Experiment]) -> str:
    """What the trials cost: per learner, its trials (shared trials once), their summed wall time
    and mean per trial, and the training env steps/s, from each trial's ``trial.json``."""
    trials = {}
    for exp in exps:
        trials.update(exp.results)
    rows = []
    for algo in dict.fromkeys(a for exp in exps for a in exp.algos):
        mine = [r for r in trials.values() if r["trial"]["algo"] == algo]
        if not mine:
            continue
        walls = np.array([r["wall_s"] for r in mine])
        rates = [r["env_steps_per_s"] for r in mine if r.get("env_steps_per_s")]
        rows.append([algo, len(mine), f"{walls.sum() / 3600:.2f}", f"{walls.mean() / 60:.1f}",
                     f"{np.median(rates):.0f}" if rates else "n/a"])
    total = sum(r["wall_s"] for r in trials.values()) / 3600
    table = _table(["algo", "trials", "trial wall time (h, summed)", "per trial (min, mean)",
                    "training env steps/s (median)"], rows)
    return (f"## Compute\n\n{len(trials)} distinct trials (a trial shared between experiments counts once), "
            f"{total:.2f} h of trial wall time in all: training, evaluation rollouts and checkpoints, one "
            f"CPU and one torch thread a trial (two trials at once on a 2-core machine take about half "
            f"that in elapsed time).\n\n{table}\n")


SECTIONS = {"malfunction": malfunction_section, "rewards": rewards_section, "transfer": transfer_section,
            "scaling": scaling_section, "sensors": sensors_section}


def _backend_line(budget: dict) -> str:
    """What trained the trials, where it is not the C default (a ``warp`` budget)."""
    if budget.get("backend", "mujoco") == "mujoco":
        return ""
    from baselines.experiment import DEVICE_ROLLOUT

    rollout = budget.get("rollout_steps") or DEVICE_ROLLOUT
    return (f" Trained on MuJoCo Warp: {budget['copies']} copies per trial, the learner updating every {rollout} "
            f"steps of the copies ({budget['copies'] * rollout} env steps); evaluations on C MuJoCo.")


def write_report(path: str, window: int = WINDOW, out: str | None = None) -> str:
    """Write ``report.md`` (and its figures) for the experiment(s) at ``path`` (metrics over windows
    of ``window`` episodes); return its path (the root's, for several). With ``out``, the reports
    and their figures are also copied there (``<out>/report.md``, ``<out>/<experiment>/``: e.g.
    ``docs/results/``, to commit them without the trials). Each page says where its claims come
    from (:func:`claim_sources`); the root's opens with the verdicts of all its experiments."""
    from baselines.experiment import EXPERIMENTS

    path = os.path.abspath(path)
    if os.path.exists(os.path.join(path, "plan.json")):
        dirs = [path]
    else:
        dirs = [os.path.join(path, n) for n in EXPERIMENTS if os.path.exists(os.path.join(path, n, "plan.json"))]
    if not dirs:
        raise FileNotFoundError(f"{path} holds no experiment (no plan.json in it or in any of "
                                f"{', '.join(EXPERIMENTS)}): run `python -m baselines experiment NAME` first")
    parts, verdicts, exps, halves = [], [], [], []
    for d in dirs:
        exp = Experiment(d)
        exps.append(exp)
        budget = exp.budget
        head = (f"<!-- written by `python -m baselines report`; do not edit by hand -->\n"
                f"Budget `{budget['name']}`: T = {budget['steps']} env steps, faults at "
                f"{', '.join(map(str, budget['fault_steps']))}, transfer runs of {budget['transfer_steps']}; "
                f"learners {', '.join(exp.algos)}; seeds {', '.join(map(str, exp.seeds))}. "
                f"{len(exp.results)} of {len(exp.plan['trials'])} trials done"
                + (f" (missing: {len(exp.missing)}; their parts are left out)" if exp.missing else "") + "."
                + _backend_line(budget) + "\n")
        text, decided = SECTIONS[exp.name](exp, window)
        section = text.replace("\n", "\n" + head, 1) if text.startswith("## ") else head + text
        parts.append(section)
        target = os.path.join(d, "report.md")
        mine = []
        for claim, v in decided.items():
            t = v.test
            verdicts.append([exp.name, claim, registry.of_name(claim).label, _effect(t), f"{t.poi:.2f}", _p(t.p),
                             _holm_p(v), _seeds(t), v.verdict])
            mine.append([exp.name, claim, v.verdict, *getattr(decided, "halves", {}).get(claim, (None, None))])
        halves += mine
        sources = claim_sources(decided)
        stability = stability_section(mine)
        with open(os.path.join(d, "report.md"), "w") as f:
            f.write(f"# Experiment: {exp.name}\n\n{section}\n" + (sources + "\n" if sources else "")
                    + (stability + "\n" if stability else "") + compute_section([exp]))
    if len(dirs) > 1:
        target = os.path.join(path, "report.md")
        summary = _table(["experiment", "claim", "source", "mean difference [95% CI]", "P(improvement)", "p",
                          "Holm p (per experiment)", "seeds", "verdict"], verdicts)
        sources = claim_sources([row[1] for row in verdicts])
        with open(target, "w") as f:
            f.write("# Report 001's experiments\n\n## Verdicts\n\n" + claim_summary(verdicts)
                    + "\n\nPer learner (and leg):\n\n" + summary + "\n\n" + (sources + "\n" if sources else "")
                    + (stability_section(halves) + "\n" if halves else "")
                    + "\n".join(re.sub(r"(!\[[^\]]*\]\()", r"\g<1>" + os.path.basename(d) + "/", p)
                                for d, p in zip(dirs, parts)) + "\n" + compute_section(exps))
    if out:
        _copy_report(path, dirs, out)
    return target


def stability_section(rows: list[list]) -> str:
    """The verdicts on each half of the seeds (``[experiment, claim, verdict, lower, upper]`` rows,
    ``lower``/``upper`` the halves' :class:`~baselines.stats.Verdict` or ``None``): a table and a
    line naming the claims whose effect changes sign or whose verdict reverses between the halves."""
    if not rows:
        return ""
    table, flips = [], []
    for exp, claim, verdict, lower, upper in rows:
        cells = []
        for half in (lower, upper):
            cells.append("n/a" if half is None else f"{_effect(half.test)}, {half.test.n} seeds: {half.verdict}")
        signs = {np.sign(h.test.effect) for h in (lower, upper) if h is not None}
        decided = {h.verdict for h in (lower, upper) if h is not None}
        flip = len(signs) > 1 or {"supported", "contradicted"} <= decided
        if flip:
            flips.append(f"{exp}: {claim}")
        table.append([exp, claim, verdict, *cells, "yes" if flip else "no"])
    line = (f"{len(flips)} of {len(rows)} claims change sign or verdict between the halves"
            + (f": {'; '.join(flips)}." if flips else "."))
    return ("## Stability across seeds\n\nEvery claim tested again on the lower and the upper half of its seeds, "
            "each half an experiment's family of its own (Holm within it); a half of 5 paired seeds decides "
            "nothing, so the effect's sign is what the halves can show. " + line + "\n\n"
            + _table(["experiment", "claim", "verdict (all seeds)", "lower half: mean difference, verdict",
                      "upper half", "flips"], table) + "\n")


def _copy_report(path: str, dirs: list[str], out: str) -> None:
    """Copy the written reports and their figures under ``out``, laid out as under ``path``."""
    out = os.path.abspath(out)
    several = len(dirs) > 1
    if several:
        os.makedirs(out, exist_ok=True)
        shutil.copyfile(os.path.join(path, "report.md"), os.path.join(out, "report.md"))
    for d in dirs:
        target = os.path.join(out, os.path.basename(d)) if several else out
        os.makedirs(target, exist_ok=True)
        for name in os.listdir(d):
            if name == "report.md" or name.endswith(".png"):
                shutil.copyfile(os.path.join(d, name), os.path.join(target, name))

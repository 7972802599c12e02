"""Verdicts on the experiments' claims: exact permutation tests over seeds, Holm's correction per
experiment, and a simulation of how often the rule decides on null data.

A claim compares two arms over seeds, ``x`` and ``y`` (one value per seed), and says which is larger.

* **Paired arms** (:func:`paired`) — runs that share something per seed (the same healthy
  checkpoint continued under two faults): the differences ``d = x - y`` are tested with the
  *sign-flip* permutation test of their mean (Fisher 1935; Pitman 1937; Good 2005, *Permutation,
  Parametric and Bootstrap Tests of Hypotheses*). Under the null that ``x`` and ``y`` are
  exchangeable within each seed every sign pattern of ``d`` is equally likely, so the two-sided
  p-value is the share of the ``2^n`` patterns whose ``|mean|`` reaches the observed one. It is
  enumerated exactly up to :data:`EXACT_SIGNS` seeds and estimated from seeded random patterns above,
  with ``(b + 1) / (m + 1)`` (``b`` of ``m`` patterns at least as extreme) so that it stays a
  valid p-value (Phipson & Smyth 2010). A zero difference contributes 0 whatever its sign.
* **Independent arms** (:func:`unpaired`) — the two-sample (Fisher–Pitman) permutation test of
  the difference in means: every split of the pooled values into groups of ``n`` and ``m``
  (enumerated while there are at most :data:`EXACT_SPLITS` of them, random splits above).

Beside the p-value each test gives the mean difference with its 95% percentile-bootstrap interval
(Efron & Tibshirani 1993, *An Introduction to the Bootstrap*, ch. 13; seeds resampled, each arm on its
own for independent arms) and the probability of improvement (Agarwal et al. 2021, *Deep RL at the
Edge of the Statistical Precipice*): ``P(d > 0) + ½ P(d = 0)`` for pairs, the Mann–Whitney
``P(X > Y) + ½ P(X = Y)`` for independent arms. They describe the effect; only the p-value decides.

:func:`decide` takes one *family* of claims (one experiment's) and corrects the family's p-values
with Holm's step-down procedure (Holm 1979, *A simple sequentially rejective multiple test
procedure*, Scand. J. Statist. 6: 65–70), so that the chance of any false verdict in the family
stays at ``alpha`` however many claims it holds. :func:`null_false_verdict_rate` measures that
chance on simulated null families.

Seeds are few, so the tests are discrete: with ``n`` paired seeds the smallest two-sided p-value is
``2 / 2^n`` (5 seeds: 0.0625 — no paired claim can be decided at 0.05; 10 seeds: 0.002), with
``n`` vs ``m`` independent seeds ``2 / C(n + m, n)`` for ``n = m`` (5 vs 5: 0.008) and
``1 / C(n + m, n)`` otherwise. Holm multiplies the smallest p-value of a family by its size.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

#: sign patterns are enumerated (2^n of them) up to this many pairs, sampled above
EXACT_SIGNS = 16
#: two-sample splits are enumerated up to this many, sampled above
EXACT_SPLITS = 100_000
#: bootstrap samples, and random patterns or splits where they are sampled
REPS = 10_000
#: patterns per matrix product (bounds the memory of one product)
_BLOCK = 4096


@dataclasses.dataclass(frozen=True)
class Test:
    """One claim's test over seeds: ``x`` against ``y``."""

    __test__ = False  # not a pytest test class, though its name says so
    kind: str
    """``"paired"`` or ``"unpaired"``."""
    n: int
    """seeds of ``x`` (pairs, for a paired test)."""
    m: int
    """seeds of ``y`` (equal to ``n`` for a paired test)."""
    effect: float
    """mean of ``x - y`` (paired) or ``mean(x) - mean(y)``."""
    low: float
    """2.5% percentile of the bootstrapped effect."""
    high: float
    """97.5% percentile of the bootstrapped effect."""
    p: float
    """two-sided permutation p-value of the effect."""
    poi: float
    """probability of improvement: P(x > y), ties counting half."""
    min_p: float
    """the smallest p-value this design can give, whatever the data."""


@dataclasses.dataclass(frozen=True)
class Verdict:
    """One claim's verdict within its family."""

    test: Test
    adjusted_p: float | None
    """Holm-adjusted p-value; ``None`` for a claim left out of the family (too few seeds)."""
    verdict: str
    """``"supported"``, ``"contradicted"``, ``"undecided at this budget"`` or ``"too few seeds to
    decide (n = ...)"``."""


# -- validation ------------------------------------------------------------------------------------
def _values(values, what: str) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as error:
        raise TypeError(f"{what} must be a sequence of numbers, got {values!r}") from error
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{what} must be a non-empty 1-D sequence of numbers, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{what} must be finite, got {array.tolist()}")
    return array


def _count(value, what: str, low: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{what} must be an integer of at least {low}, got {value!r}")
    return int(value)


# -- permutation p-values, many rows at once -------------------------------------------------------
def _sign_patterns(n: int, rng: np.random.Generator, reps: int):
    """Blocks of sign patterns ``(P, n)`` of ±1: all ``2^n`` for ``n <= EXACT_SIGNS`` (the
    binary digits of 0 .. 2^n - 1), else ``reps`` random ones; and whether they are exact."""
    exact = n <= EXACT_SIGNS
    total = 2 ** n if exact else reps
    for start in range(0, total, _BLOCK):
        size = min(_BLOCK, total - start)
        if exact:
            bits = (np.arange(start, start + size)[:, None] >> np.arange(n)) & 1
        else:
            bits = rng.integers(0, 2, (size, n))
        yield 1.0 - 2.0 * bits, exact


def _split_weights(n: int, m: int, rng: np.random.Generator, reps: int):
    """Blocks of weight vectors ``(P, n + m)`` whose dot product with the pooled values is the
    difference in means of one split (``1/n`` on the ``x`` group, ``-1/m`` on the rest): all
    ``C(n + m, n)`` splits up to ``EXACT_SPLITS``, else ``reps`` random ones; and whether exact."""
    total = math.comb(n + m, n)
    exact = total <= EXACT_SPLITS
    if exact:
        splits = itertools.combinations(range(n + m), n)
    for start in range(0, total if exact else reps, _BLOCK):
        if exact:
            members = np.array(list(itertools.islice(splits, _BLOCK)), dtype=int)
        else:
            size = min(_BLOCK, reps - start)
            members = np.argsort(rng.random((size, n + m)), axis=1)[:, :n]
        in_x = np.zeros((len(members), n + m), dtype=bool)
        np.put_along_axis(in_x, members, True, axis=1)
        yield np.where(in_x, 1.0 / n, -1.0 / m), exact


def _p_values(data: np.ndarray, observed: np.ndarray, blocks) -> np.ndarray:
    """Two-sided permutation p-values of rows ``data`` ``(k, N)`` with statistics ``observed``
    ``(k,)``: the share of the patterns (``blocks`` of weights ``(P, N)``) whose ``|data · w|``
    reaches ``|observed|``; ``(b + 1) / (m + 1)`` for sampled patterns."""
    # floating sums of the same terms in another order differ by rounding: count those as ties
    tolerance = 1e-12 * np.abs(data).sum(axis=1)
    extreme = np.zeros(len(data), dtype=np.int64)
    total, exact = 0, True
    for weights, exact in blocks:
        stats = np.abs(data @ weights.T)
        extreme += (stats >= np.abs(observed)[:, None] - tolerance[:, None]).sum(axis=1)
        total += len(weights)
    if exact:
        return extreme / total
    return (extreme + 1) / (total + 1)


def _sign_flip_p(d: np.ndarray, rng: np.random.Generator, reps: int) -> np.ndarray:
    """Sign-flip p-values of the mean of each row of differences ``d`` ``(k, n)``."""
    n = d.shape[1]
    return _p_values(d, d.sum(axis=1), _sign_patterns(n, rng, reps))


def _two_sample_p(x: np.ndarray, y: np.ndarray, rng: np.random.Generator, reps: int) -> np.ndarray:
    """Two-sample permutation p-values of the difference in means of rows ``x`` ``(k, n)`` and
    ``y`` ``(k, m)``."""
    n, m = x.shape[1], y.shape[1]
    observed = x.mean(axis=1) - y.mean(axis=1)
    return _p_values(np.concatenate([x, y], axis=1), observed, _split_weights(n, m, rng, reps))


def _percentiles(samples: np.ndarray) -> tuple[float, float]:
    low, high = np.percentile(samples, [2.5, 97.5])
    return float(low), float(high)


# -- the tests -------------------------------------------------------------------------------------
def paired(x, y, seed: int = 0, reps: int = REPS) -> Test:
    """Sign-flip permutation test of the mean of ``d = x - y``, ``x`` and ``y`` paired by position
    (the same seed's runs). ``reps``: bootstrap samples, and random sign patterns above
    :data:`EXACT_SIGNS` pairs. All differences zero: ``p = 1``."""
    x, y = _values(x, "x"), _values(y, "y")
    if x.size != y.size:
        raise ValueError(f"paired x and y need the same length, got {x.size} and {y.size}")
    reps = _count(reps, "reps")
    rng = np.random.default_rng(seed)
    d = x - y
    n = d.size
    p = float(_sign_flip_p(d[None, :], rng, reps)[0])
    low, high = _percentiles(d[rng.integers(0, n, (reps, n))].mean(axis=1))
    # zero differences take no sign: only the k non-zero ones can make a pattern more extreme
    k = int(np.count_nonzero(d))
    min_p = min(1.0, 2.0 / 2 ** k) if n <= EXACT_SIGNS else max(1.0 / (reps + 1), min(1.0, 2.0 / 2 ** k))
    return Test("paired", n, n, float(d.mean()), low, high, p,
                float((d > 0).mean() + 0.5 * (d == 0).mean()), min_p)


def unpaired(x, y, seed: int = 0, reps: int = REPS) -> Test:
    """Two-sample permutation test of ``mean(x) - mean(y)`` for independent arms; the bootstrap
    resamples each arm on its own. ``reps``: bootstrap samples, and random splits above
    :data:`EXACT_SPLITS` splits."""
    x, y = _values(x, "x"), _values(y, "y")
    reps = _count(reps, "reps")
    rng = np.random.default_rng(seed)
    n, m = x.size, y.size
    p = float(_two_sample_p(x[None, :], y[None, :], rng, reps)[0])
    boot = x[rng.integers(0, n, (reps, n))].mean(axis=1) - y[rng.integers(0, m, (reps, m))].mean(axis=1)
    low, high = _percentiles(boot)
    splits = math.comb(n + m, n)
    # with n == m the mirrored split gives the same |difference|, so the smallest p is 2 / splits
    min_p = min(1.0, (2.0 if n == m else 1.0) / splits) if splits <= EXACT_SPLITS else 1.0 / (reps + 1)
    poi = (x[:, None] > y[None, :]).mean() + 0.5 * (x[:, None] == y[None, :]).mean()
    return Test("unpaired", n, m, float(x.mean() - y.mean()), low, high, p, float(poi), min_p)


# -- the family's verdicts -------------------------------------------------------------------------
def _holm(p: np.ndarray) -> np.ndarray:
    """Holm-adjusted p-values of each row of ``p`` ``(F, k)``."""
    k = p.shape[1]
    order = np.argsort(p, axis=1, kind="stable")
    ranked = np.take_along_axis(p, order, axis=1)
    # the i-th smallest (from 0) is multiplied by k - i; the running maximum keeps the order
    adjusted = np.minimum(1.0, np.maximum.accumulate(ranked * (k - np.arange(k)), axis=1))
    out = np.empty_like(adjusted)
    np.put_along_axis(out, order, adjusted, axis=1)
    return out


def holm(pvalues) -> np.ndarray:
    """Holm's (1979) step-down adjusted p-values, in the order given: the ``i``-th smallest of
    ``k`` is multiplied by ``k - i + 1``, then made non-decreasing in that order and capped at 1.
    Rejecting the claims whose adjusted p-value is at most ``alpha`` is Holm's procedure."""
    p = np.asarray(pvalues, dtype=float).ravel()
    if p.size == 0:
        return p
    if not (np.isfinite(p).all() and (p >= 0).all() and (p <= 1).all()):
        raise ValueError(f"p-values must lie in [0, 1], got {p.tolist()}")
    return _holm(p[None, :])[0]


def _too_few(test: Test) -> str:
    seeds = f"n = {test.n}" if test.kind == "paired" else f"n = {test.n} vs {test.m}"
    return f"too few seeds to decide ({seeds})"


def decide(tests: dict, alpha: float = 0.05, direction: dict | None = None) -> dict:
    """Verdicts on one family of claims (one experiment's), ``{name: Test}`` -> ``{name: Verdict}``.

    The family's p-values are corrected with Holm's procedure (:func:`holm`). A claim whose
    adjusted p-value is at most ``alpha`` is ``"supported"`` if its effect has the claimed sign
    (``direction[name]``: ``+1``, the default, claims ``x > y``; ``-1`` claims ``x < y``) and
    ``"contradicted"`` otherwise; the others are ``"undecided at this budget"``.

    A claim whose design cannot reach ``alpha`` at all (:attr:`Test.min_p` above it, e.g. 5 paired
    seeds: 2/32 = 0.0625) is ``"too few seeds to decide (n = ...)"`` and is **left out of the
    family**: it could never be decided, so it does not enlarge Holm's multipliers for the others.
    A claim that stays in may still be out of reach once multiplied (``min_p`` times the family's
    size above ``alpha``); it is then undecided.

    Reading a rejection's direction from a two-sided test adds wrong-sign verdicts to the errors
    to control. Shaffer (1980, *Control of directional errors with stagewise multiple test
    procedures*, Ann. Statist. 8: 1342–1347) showed that Holm's step-down procedure with
    directional decisions keeps the familywise rate of false verdicts, wrong signs included, at
    ``alpha`` for independent test statistics (under conditions on their distributions that her
    paper states). Claims on the same runs are not independent and no general proof covers them:
    :func:`null_false_verdict_rate` checks the rate on simulated null families.
    """
    if not isinstance(tests, dict) or not all(isinstance(t, Test) for t in tests.values()):
        raise TypeError("tests must be a dict of name -> Test (from paired or unpaired)")
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0 < alpha < 1:
        raise ValueError(f"alpha must be a number in (0, 1), got {alpha!r}")
    direction = {} if direction is None else dict(direction)
    unknown = sorted(set(direction) - set(tests))
    if unknown:
        raise ValueError(f"direction names claims not in tests: {unknown}; valid: {sorted(tests)}")
    for name, sign in direction.items():
        if isinstance(sign, bool) or sign not in (1, -1):
            raise ValueError(f"direction[{name!r}] must be +1 (x > y claimed) or -1 (x < y), got {sign!r}")
    family = [name for name, t in tests.items() if t.min_p <= alpha]
    adjusted = dict(zip(family, holm([tests[name].p for name in family]).tolist()))
    verdicts = {}
    for name, t in tests.items():
        if name not in adjusted:
            verdicts[name] = Verdict(t, None, _too_few(t))
        elif adjusted[name] <= alpha:
            right = t.effect * direction.get(name, 1) > 0
            verdicts[name] = Verdict(t, adjusted[name], "supported" if right else "contradicted")
        else:
            verdicts[name] = Verdict(t, adjusted[name], "undecided at this budget")
    return verdicts


# -- how often null data decide --------------------------------------------------------------------
NOISES = ("normal", "t3")


def _noise(rng: np.random.Generator, kind: str, shape) -> np.ndarray:
    return rng.standard_normal(shape) if kind == "normal" else rng.standard_t(3, shape)


def null_false_verdict_rate(n_claims: int, n_seeds: int, families: int = 2000, paired: bool = True,
                            seed: int = 0, alpha: float = 0.05, noise: str = "normal",
                            reps: int = 2000) -> float:
    """Share of simulated families of ``n_claims`` null claims on ``n_seeds`` seeds per arm in
    which :func:`decide`'s rule gives any verdict but undecided / too few seeds.

    Null claims: both arms from the same distribution, ``noise`` ``"normal"`` or ``"t3"`` (Student
    t with 3 degrees of freedom: heavy tails, as returns across seeds often have). Paired arms share
    a per-seed effect (a standard normal, so the arms correlate) plus their own noise; independent
    arms are independent draws. The p-values of all claims are computed at once (the same code as
    :func:`paired` / :func:`unpaired`; above the exact limits the random patterns, ``reps`` of them,
    are shared by the claims) and corrected per family with Holm's procedure, as :func:`decide`
    does. A design that cannot reach ``alpha`` decides nothing: the rate is then 0."""
    n_claims, n_seeds = _count(n_claims, "n_claims"), _count(n_seeds, "n_seeds")
    families, reps = _count(families, "families"), _count(reps, "reps")
    if noise not in NOISES:
        raise ValueError(f"noise must be one of {', '.join(NOISES)}, got {noise!r}")
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0 < alpha < 1:
        raise ValueError(f"alpha must be a number in (0, 1), got {alpha!r}")
    rng = np.random.default_rng(seed)
    decided = 0
    chunk = max(1, 4096 // n_claims)  # families per batch of p-values
    for start in range(0, families, chunk):
        f = min(chunk, families - start)
        shape = (f * n_claims, n_seeds)
        if paired:
            shared = rng.standard_normal(shape)
            x, y = shared + _noise(rng, noise, shape), shared + _noise(rng, noise, shape)
            p = _sign_flip_p(x - y, rng, reps)
        else:
            p = _two_sample_p(_noise(rng, noise, shape), _noise(rng, noise, shape), rng, reps)
        decided += int((_holm(p.reshape(f, n_claims)) <= alpha).any(axis=1).sum())
    return decided / families

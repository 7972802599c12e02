"""baselines.stats against independent references: permutation p-values by brute force over
itertools' sign patterns and splits and by scipy's ``permutation_test``, Holm's adjustment by hand,
bootstrap intervals against normal theory on large samples, and the verdict rule's familywise
false-verdict rate and power on simulated data."""

import itertools
import math

import numpy as np
import pytest

from baselines import stats as S


def _sign_flip_by_hand(d):
    d = np.asarray(d, dtype=float)
    observed = abs(d.sum())
    sums = [abs(sum(s * v for s, v in zip(signs, d))) for signs in itertools.product((1, -1), repeat=len(d))]
    return sum(v >= observed - 1e-9 for v in sums) / len(sums)


def _two_sample_by_hand(x, y):
    pooled, n = list(x) + list(y), len(x)
    observed = abs(np.mean(x) - np.mean(y))
    count = total = 0
    for group in itertools.combinations(range(len(pooled)), n):
        rest = [pooled[i] for i in range(len(pooled)) if i not in group]
        count += abs(np.mean([pooled[i] for i in group]) - np.mean(rest)) >= observed - 1e-9
        total += 1
    return count / total


# -- paired -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("x, y", [([3, 1, 4, 1, 5, 9], [2, 7, 1, 8, 2, 8]),
                                  ([1.5, 2.0, 0.3, 4.1, 2.2, 3.3, 0.9], [0.1, 2.5, 0.2, 1.0, 2.2, 0.4, 0.0]),
                                  ([5, 5, 6, 2], [5, 3, 3, 3]),  # a zero difference and tied |d|
                                  ([1, 2, 3, 4, 5], [0, 0, 0, 0, 0]), ([2.0], [1.0])])
def test_the_sign_flip_p_is_the_share_of_sign_patterns_at_least_as_extreme(x, y):
    t = S.paired(x, y)
    assert t.p == pytest.approx(_sign_flip_by_hand(np.subtract(x, y)), abs=1e-12)
    assert t.kind == "paired" and t.n == t.m == len(x)
    assert t.effect == pytest.approx(np.mean(np.subtract(x, y)))


def test_the_sign_flip_p_matches_scipy_s_paired_permutation_test():
    from scipy import stats

    rng = np.random.default_rng(3)
    for n in (4, 7, 9):
        x, y = rng.normal(size=n), rng.normal(0.5, 1.0, size=n)
        ref = stats.permutation_test((x, y), lambda a, b, axis: np.mean(a - b, axis=axis), vectorized=True,
                                     permutation_type="samples", n_resamples=np.inf, alternative="two-sided")
        assert S.paired(x, y).p == pytest.approx(ref.pvalue, abs=1e-12)


def test_all_zero_differences_give_p_one_and_zeros_count_for_neither_sign():
    t = S.paired([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert (t.p, t.effect, t.poi, t.low, t.high) == (1.0, 0.0, 0.5, 0.0, 0.0)
    # d = (0, 0, 3): the zeros' signs change nothing, so half the patterns give +3 and half -3
    assert S.paired([0, 0, 3], [0, 0, 0]).p == 1.0
    assert S.paired([1, 1, 1, 0], [0, 0, 0, 0]).poi == pytest.approx(3 / 4 + 0.5 / 4)


def test_above_sixteen_pairs_the_sign_flip_p_is_a_monte_carlo_estimate_of_the_exact_one():
    rng = np.random.default_rng(0)
    d = rng.normal(0.45, 1.0, size=20)
    # all 2^20 patterns, by their bits
    signs = 1 - 2 * ((np.arange(2 ** 20)[:, None] >> np.arange(20)) & 1)
    exact = np.mean(np.abs(signs @ d) >= abs(d.sum()) - 1e-9)
    reps = 20_000
    t = S.paired(d, np.zeros(20), seed=1, reps=reps)
    assert abs(t.p - exact) < 4 * math.sqrt(exact * (1 - exact) / reps)
    assert t.p != exact and S.paired(d, np.zeros(20), seed=1, reps=reps).p == t.p  # sampled, seeded
    assert S.paired(np.arange(1, 21), np.zeros(20), reps=99).p == pytest.approx(1 / 100)  # (b + 1) / (m + 1)


def test_sixteen_pairs_are_still_enumerated():
    d = np.random.default_rng(10).normal(0.4, 1.0, size=S.EXACT_SIGNS)
    signs = 1 - 2 * ((np.arange(2 ** 16)[:, None] >> np.arange(16)) & 1)
    exact = np.mean(np.abs(signs @ d) >= abs(d.sum()) - 1e-9)
    assert S.paired(d, np.zeros(16), reps=50).p == pytest.approx(exact, abs=1e-12)


def test_the_paired_bootstrap_interval_matches_normal_theory_on_many_seeds():
    rng = np.random.default_rng(1)
    x = rng.normal(1.0, 2.0, size=400)
    y = x - rng.normal(0.3, 1.0, size=400)
    d = x - y
    t = S.paired(x, y)
    half = 1.959964 * d.std() / math.sqrt(d.size)
    assert t.low == pytest.approx(d.mean() - half, abs=0.1 * half)
    assert t.high == pytest.approx(d.mean() + half, abs=0.1 * half)


# -- unpaired ---------------------------------------------------------------------------------------
def test_the_two_sample_p_matches_scipy_s_independent_permutation_test_for_equal_arms():
    from scipy import stats

    rng = np.random.default_rng(4)
    for n in (3, 5, 6):
        x, y = rng.normal(size=n), rng.normal(1.0, 1.0, size=n)
        ref = stats.permutation_test((x, y), lambda a, b, axis: np.mean(a, axis=axis) - np.mean(b, axis=axis),
                                     vectorized=True, permutation_type="independent", n_resamples=np.inf,
                                     alternative="two-sided")
        assert S.unpaired(x, y).p == pytest.approx(ref.pvalue, abs=1e-12)


@pytest.mark.parametrize("x, y", [([10.0], [0.0, 1.0]), ([1, 4, 2], [3, 0, 0, 5, 1]),
                                  ([2, 2, 2, 7], [2, 2, 2])])
def test_the_two_sample_p_is_the_share_of_splits_at_least_as_extreme(x, y):
    t = S.unpaired(x, y)
    assert t.p == pytest.approx(_two_sample_by_hand(x, y), abs=1e-12)
    assert (t.kind, t.n, t.m) == ("unpaired", len(x), len(y))
    assert t.effect == pytest.approx(np.mean(x) - np.mean(y))


def test_above_the_exact_limit_the_two_sample_p_is_a_monte_carlo_estimate():
    rng = np.random.default_rng(5)
    x, y = rng.normal(0.9, 1.0, size=10), rng.normal(size=10)
    assert math.comb(20, 10) > S.EXACT_SPLITS
    members = np.array(list(itertools.combinations(range(20), 10)))
    pooled = np.concatenate([x, y])
    sums = pooled[members].sum(axis=1)
    exact = np.mean(np.abs(sums / 10 - (pooled.sum() - sums) / 10) >= abs(x.mean() - y.mean()) - 1e-9)
    reps = 20_000
    assert abs(S.unpaired(x, y, reps=reps).p - exact) < 4 * math.sqrt(exact * (1 - exact) / reps)


def test_the_probability_of_improvement_is_mann_whitney_s():
    x, y = [1, 3, 3, 5], [3, 2, 0]
    by_hand = sum((a > b) + 0.5 * (a == b) for a in x for b in y) / (len(x) * len(y))
    assert S.unpaired(x, y).poi == pytest.approx(by_hand)


def test_the_stratified_bootstrap_interval_matches_normal_theory_on_many_seeds():
    rng = np.random.default_rng(2)
    x, y = rng.normal(1.0, 2.0, size=300), rng.normal(0.0, 1.0, size=500)
    t = S.unpaired(x, y)
    half = 1.959964 * math.sqrt(x.var() / x.size + y.var() / y.size)
    assert t.low == pytest.approx(x.mean() - y.mean() - half, abs=0.1 * half)
    assert t.high == pytest.approx(x.mean() - y.mean() + half, abs=0.1 * half)


def test_the_smallest_attainable_p_is_what_the_extreme_data_give():
    assert S.paired(np.arange(1, 6), np.zeros(5)).min_p == S.paired(np.arange(1, 6), np.zeros(5)).p == 2 / 32
    assert S.unpaired([10, 11, 12], [0, 1, 2]).min_p == S.unpaired([10, 11, 12], [0, 1, 2]).p == 2 / 20
    assert S.unpaired([10], [0, 1]).min_p == S.unpaired([10], [0, 1]).p == 1 / 3
    assert S.paired([1.0], [0.0]).min_p == 1.0
    # zero differences take no sign: 3 non-zero of 10 pairs reach 2/8 at best, so decide leaves it out
    ties = S.paired([1, 1, 1] + [0] * 7, [0] * 10)
    assert ties.min_p == ties.p == 2 / 8
    assert S.decide({"t": ties})["t"].verdict.startswith("too few seeds")


# -- Holm -------------------------------------------------------------------------------------------
def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04 -> running max 0.06
    assert S.holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert S.holm([0.5, 0.6]) == pytest.approx([1.0, 1.0])
    assert S.holm([0.02, 0.02, 0.5]) == pytest.approx([0.06, 0.06, 0.5])
    assert S.holm([0.2]) == pytest.approx([0.2]) and S.holm([]).size == 0


def test_holm_is_monotone_in_the_raw_p_values_and_never_below_them():
    rng = np.random.default_rng(6)
    for _ in range(50):
        p = rng.uniform(0, 0.2, size=rng.integers(1, 12))
        adjusted = S.holm(p)
        order = np.argsort(p)
        assert np.all(np.diff(adjusted[order]) >= 0)
        assert np.all(adjusted >= p) and np.all(adjusted <= 1)
        assert np.all(adjusted <= len(p) * p + 1e-15)  # never worse than Bonferroni


# -- decide -----------------------------------------------------------------------------------------
def _test(p, effect=1.0, n=10, kind="paired"):
    return S.Test(kind, n, n, effect, effect - 1, effect + 1, p, 0.7, 2 / 2 ** n)


def test_a_decided_claim_is_supported_in_its_claimed_direction_and_contradicted_in_the_other():
    tests = {"up": _test(0.01, effect=2.0), "down": _test(0.01, effect=-2.0)}
    v = S.decide(tests)
    assert (v["up"].verdict, v["down"].verdict) == ("supported", "contradicted")
    v = S.decide(tests, direction={"down": -1, "up": -1})
    assert (v["up"].verdict, v["down"].verdict) == ("contradicted", "supported")
    assert v["up"].adjusted_p == pytest.approx(0.02) and v["up"].test is tests["up"]


def test_one_family_s_claims_share_the_correction():
    alone = S.decide({"a": _test(0.03)})
    assert alone["a"].verdict == "supported" and alone["a"].adjusted_p == pytest.approx(0.03)
    both = S.decide({"a": _test(0.03), "b": _test(0.03)})
    assert [v.verdict for v in both.values()] == ["undecided at this budget"] * 2
    assert both["a"].adjusted_p == pytest.approx(0.06)
    assert S.decide({"a": _test(0.03), "b": _test(0.03)}, alpha=0.1)["b"].verdict == "supported"


def test_a_claim_that_cannot_reach_alpha_is_too_few_seeds_and_left_out_of_the_family():
    five = S.paired(np.arange(1, 6), np.zeros(5))
    v = S.decide({"small": five, "a": _test(0.03)})
    assert v["small"].verdict == "too few seeds to decide (n = 5)" and v["small"].adjusted_p is None
    assert v["a"].verdict == "supported" and v["a"].adjusted_p == pytest.approx(0.03)  # not 0.06
    two = S.unpaired([1, 2], [3, 4, 5])
    assert S.decide({"u": two})["u"].verdict == "too few seeds to decide (n = 2 vs 3)"
    assert S.decide({"six": S.paired(np.arange(1, 7), np.zeros(6))})["six"].verdict == "supported"  # 2/64
    assert S.decide({}) == {}


def test_decide_rejects_what_it_cannot_read():
    with pytest.raises(TypeError, match="Test"):
        S.decide({"a": 0.01})
    with pytest.raises(ValueError, match="alpha"):
        S.decide({"a": _test(0.01)}, alpha=1.5)
    with pytest.raises(ValueError, match="not in tests.*valid"):
        S.decide({"a": _test(0.01)}, direction={"b": 1})
    with pytest.raises(ValueError, match=r"\+1"):
        S.decide({"a": _test(0.01)}, direction={"a": 0})


# -- the rule on simulated data ---------------------------------------------------------------------
@pytest.mark.parametrize("paired", [True, False])
@pytest.mark.parametrize("noise", ["normal", "t3"])
def test_null_families_get_a_false_verdict_at_most_alpha_of_the_time(paired, noise):
    families = 2000
    rate = S.null_false_verdict_rate(10, 10, families=families, paired=paired, noise=noise, seed=7)
    assert rate <= 0.05 + 3 * math.sqrt(0.05 * 0.95 / families)


def test_one_null_claim_is_decided_about_alpha_of_the_time():
    # not a rule that never decides: an exact test's level, within three standard errors
    families = 4000
    se = 3 * math.sqrt(0.05 * 0.95 / families)
    for paired in (True, False):
        assert 0.05 - 2 * se < S.null_false_verdict_rate(1, 10, families=families, paired=paired, seed=8) < 0.05 + se
    assert S.null_false_verdict_rate(3, 5, families=200, paired=True) == 0.0  # 2/32 > alpha


def test_a_true_paired_effect_of_one_and_a_half_sd_on_ten_seeds_is_supported_mostly():
    rng = np.random.default_rng(9)
    supported = 0
    for i in range(200):
        shared = rng.normal(size=10)
        x, y = shared + rng.normal(1.5, 1.0, size=10) / math.sqrt(2), shared + rng.normal(size=10) / math.sqrt(2)
        supported += S.decide({"c": S.paired(x, y, seed=i, reps=200)})["c"].verdict == "supported"
    assert supported / 200 >= 0.8


# -- inputs -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("test", [S.paired, S.unpaired])
def test_bad_inputs_are_refused(test):
    with pytest.raises(ValueError, match="finite"):
        test([1.0, np.nan], [1.0, 2.0])
    with pytest.raises(ValueError, match="finite"):
        test([1.0, 2.0], [np.inf, 2.0])
    with pytest.raises(ValueError, match="non-empty"):
        test([], [1.0])
    with pytest.raises(ValueError, match="1-D"):
        test([[1.0, 2.0]], [1.0, 2.0])
    with pytest.raises(TypeError, match="numbers"):
        test(["a", "b"], [1.0, 2.0])
    with pytest.raises(ValueError, match="reps"):
        test([1.0, 2.0], [1.0, 2.0], reps=0)


def test_paired_arms_need_equal_lengths_and_p_values_their_range():
    with pytest.raises(ValueError, match="same length"):
        S.paired([1.0, 2.0, 3.0], [1.0, 2.0])
    assert S.unpaired([1.0, 2.0, 3.0], [1.0, 2.0]).m == 2
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        S.holm([0.5, 1.2])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        S.holm([np.nan])
    with pytest.raises(ValueError, match="normal, t3"):
        S.null_false_verdict_rate(2, 5, noise="cauchy")
    with pytest.raises(ValueError, match="n_seeds"):
        S.null_false_verdict_rate(2, 0)

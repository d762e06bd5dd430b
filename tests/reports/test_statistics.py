"""Output-analysis statistics against sampling theory and scipy (a second implementation)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from factory.reports.statistics import (
    ConfidenceInterval,
    mean_ci,
    mser,
    mser_warmup,
    paired_comparison,
    paired_difference,
    replications_needed,
    summarize,
)

REPS = 2000  # samples per coverage experiment
N = 10  # observations per sample


def binomial_se(p: float, reps: int) -> float:
    return math.sqrt(p * (1 - p) / reps)


def coverage(samples: np.ndarray, true_mean: float) -> tuple[float, float, float]:
    """(coverage, share with high < true mean, share with low > true mean) of mean_ci per row."""
    cis = [mean_ci(row) for row in samples]
    low = np.array([c.low for c in cis])
    high = np.array([c.high for c in cis])
    return (
        float(np.mean((low <= true_mean) & (true_mean <= high))),
        float(np.mean(high < true_mean)),
        float(np.mean(low > true_mean)),
    )


# ---------------------------------------------------------------- mean_ci


def test_mean_ci_coverage_normal() -> None:
    rng = np.random.default_rng(20240501)
    cov, _, _ = coverage(rng.normal(5.0, 2.0, size=(REPS, N)), 5.0)
    # exact for normal data: binomial(2000, 0.95) -> within 3 standard errors
    assert abs(cov - 0.95) <= 3 * binomial_se(0.95, REPS)


def test_mean_ci_coverage_exponential() -> None:
    rng = np.random.default_rng(20240502)
    cov, miss_below, miss_above = coverage(rng.exponential(1.0, size=(REPS, N)), 1.0)
    # Skewed data (skewness g = 2): by the Edgeworth expansion of the studentized mean,
    # P(T <= -z) - P(T >= z) = 2 g (2 z^2 + 1) phi(z) / (6 sqrt(n)) + O(1/n) = 0.107 for
    # n = 10, so the interval lies below the mean far more often than above it, while
    # the two-sided error is only O(1/n) (about -0.05 here: a 2e5-sample run gives 0.900).
    # Bounds: anti-conservative, but not by more than 8 points (0.87 is > 4 SE below 0.90).
    assert 0.87 <= cov <= 0.95 + 3 * binomial_se(0.95, REPS)
    g, z = 2.0, 1.959964
    asym = 2 * g * (2 * z * z + 1) * stats.norm.pdf(z) / (6 * math.sqrt(N))
    assert asym == pytest.approx(0.107, abs=0.001)
    assert 0.05 <= miss_below - miss_above <= 0.14
    assert miss_below > 5 * miss_above


@pytest.mark.parametrize("confidence", [0.80, 0.90, 0.95, 0.99])
@pytest.mark.parametrize("n", [2, 3, 7, 30])
def test_mean_ci_matches_scipy_t_interval(confidence: float, n: int) -> None:
    rng = np.random.default_rng(n * 1000 + int(confidence * 100))
    x = rng.gamma(2.0, 3.0, size=n)
    ci = mean_ci(x, confidence)
    low, high = stats.t.interval(confidence, df=n - 1, loc=np.mean(x), scale=stats.sem(x))
    assert ci.low == pytest.approx(low, rel=1e-12)
    assert ci.high == pytest.approx(high, rel=1e-12)
    assert ci.half_width == pytest.approx((high - low) / 2, rel=1e-12)
    assert ci.std == pytest.approx(np.std(x, ddof=1), rel=1e-12)
    assert ci.n == n and ci.confidence == confidence
    assert ci.contains(float(np.mean(x)))


def test_mean_ci_drops_nan_and_handles_small_n() -> None:
    x = [3.0, np.nan, 5.0, 7.0, np.nan]
    ci = mean_ci(x)
    ref = stats.t.interval(0.95, df=2, loc=5.0, scale=stats.sem([3.0, 5.0, 7.0]))
    assert ci.n == 3 and ci.mean == 5.0
    assert (ci.low, ci.high) == pytest.approx(ref)
    one = mean_ci([4.0, np.nan])
    assert one.n == 1 and one.mean == 4.0 and math.isnan(one.half_width) and math.isnan(one.std)
    assert not one.contains(4.0)
    empty = mean_ci([])
    assert empty.n == 0 and math.isnan(empty.mean)
    assert mean_ci([2.0, 2.0, 2.0]).half_width == 0.0


def test_mean_ci_rejects_bad_confidence() -> None:
    for bad in (0.0, 1.0, 95):
        with pytest.raises(ValueError, match="confidence"):
            mean_ci([1.0, 2.0], confidence=bad)


# ---------------------------------------------------------------- paired_difference


def correlated_pair(rng: np.random.Generator, n: int, delta: float) -> tuple[np.ndarray, np.ndarray]:
    """Two variants under common random numbers: a shared component plus small own noise."""
    common = rng.normal(0.0, 3.0, n)
    a = 50.0 + delta + common + rng.normal(0.0, 0.5, n)
    b = 50.0 + common + rng.normal(0.0, 0.5, n)
    return a, b


def test_paired_difference_is_narrower_than_unpaired() -> None:
    rng = np.random.default_rng(7)
    a, b = correlated_pair(rng, 15, delta=1.0)
    paired = paired_difference(a, b)
    unpaired = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)  # Welch
    assert paired.half_width < (unpaired.high - unpaired.low) / 2 / 3
    # and it is the t interval of the differences (second implementation: scipy)
    ref = stats.ttest_rel(a, b).confidence_interval(0.95)
    assert (paired.low, paired.high) == pytest.approx((ref.low, ref.high), rel=1e-12)
    assert paired.low > 0  # delta = 1 is detected by the paired interval ...
    assert unpaired.low < 0  # ... and hidden in the noise without pairing


def test_paired_difference_coverage() -> None:
    rng = np.random.default_rng(11)
    delta, hits = 1.0, 0
    for _ in range(REPS):
        a, b = correlated_pair(rng, N, delta)
        hits += paired_difference(a, b).contains(delta)
    # differences are normal: exact t coverage
    assert abs(hits / REPS - 0.95) <= 3 * binomial_se(0.95, REPS)


def test_paired_difference_requires_equal_lengths() -> None:
    with pytest.raises(ValueError, match="equal lengths"):
        paired_difference([1.0, 2.0, 3.0], [1.0, 2.0])


def test_paired_difference_drops_pairs_with_nan() -> None:
    ci = paired_difference([1.0, np.nan, 4.0, 6.0], [0.0, 1.0, np.nan, 3.0])
    assert ci.n == 2 and ci.mean == pytest.approx(2.0)


# ---------------------------------------------------------------- summarize / paired_comparison


@pytest.fixture
def campaign() -> pd.DataFrame:
    rows = []
    values = {
        "base": ([10.0, 12.0, 11.0, 13.0], [5.0, 6.0, np.nan, 7.0]),
        "fast": ([12.5, 14.0, 13.0, 15.5], [4.0, 4.5, 5.0, 6.5]),
        "slow": ([9.0, 12.5, 10.0], [5.5, 6.0, 7.5]),  # replication 3 missing
    }
    for point, (tp, lt) in values.items():
        for rep, (t, lead) in enumerate(zip(tp, lt, strict=False)):
            rows.append({"point": point, "line": "A", "replication": rep, "tp": t, "lead": lead})
    return pd.DataFrame(rows)


def test_summarize_against_direct_computation(campaign: pd.DataFrame) -> None:
    out = summarize(campaign, by=["point", "line"], metrics=["tp", "lead"])
    assert list(out.columns) == ["point", "line", "metric", "mean", "half_width", "low", "high", "n", "std"]
    assert len(out) == 3 * 2
    for _, row in out.iterrows():
        x = campaign.loc[campaign["point"] == row["point"], row["metric"]].dropna().to_numpy()
        ref = mean_ci(x)
        low, high = stats.t.interval(0.95, df=x.size - 1, loc=x.mean(), scale=stats.sem(x))
        assert row["n"] == x.size == ref.n
        assert row["mean"] == pytest.approx(x.mean())
        assert row["std"] == pytest.approx(x.std(ddof=1))
        assert (row["low"], row["high"]) == pytest.approx((low, high))
        assert row["half_width"] == pytest.approx(ref.half_width)
    base_lead = out[(out["point"] == "base") & (out["metric"] == "lead")].iloc[0]
    assert base_lead["n"] == 3  # the NaN is skipped


def test_summarize_without_groups(campaign: pd.DataFrame) -> None:
    out = summarize(campaign, by=[], metrics=["tp"], confidence=0.9)
    assert list(out.columns) == ["metric", "mean", "half_width", "low", "high", "n", "std"]
    low, high = stats.t.interval(0.9, df=10, loc=campaign["tp"].mean(), scale=stats.sem(campaign["tp"]))
    assert (out.loc[0, "low"], out.loc[0, "high"]) == pytest.approx((low, high))


def test_nullable_columns_with_missing_values(campaign: pd.DataFrame) -> None:
    nullable = campaign.astype({"tp": "Float64", "lead": "Float64"})
    nullable.loc[0, "tp"] = pd.NA
    plain = campaign.copy()
    plain.loc[0, "tp"] = np.nan
    pd.testing.assert_frame_equal(
        summarize(nullable, ["point"], ["tp", "lead"]), summarize(plain, ["point"], ["tp", "lead"])
    )
    pd.testing.assert_frame_equal(
        paired_comparison(nullable, baseline="base", metrics=["tp"]),
        paired_comparison(plain, baseline="base", metrics=["tp"]),
    )
    assert summarize(plain, ["point"], ["tp"])["n"].tolist() == [3, 4, 3]


def test_summarize_unknown_column(campaign: pd.DataFrame) -> None:
    with pytest.raises(KeyError, match="nope"):
        summarize(campaign, by=["point"], metrics=["nope"])


def test_paired_comparison_against_scipy_ttest_rel(campaign: pd.DataFrame) -> None:
    out = paired_comparison(campaign, baseline="base", metrics=["tp", "lead"])
    assert list(out.columns) == [
        "point",
        "baseline",
        "metric",
        "mean_diff",
        "half_width",
        "low",
        "high",
        "n",
        "significant",
    ]
    assert set(out["point"]) == {"fast", "slow"} and set(out["baseline"]) == {"base"}
    for _, row in out.iterrows():
        a = campaign[campaign["point"] == row["point"]].set_index("replication")[row["metric"]]
        b = campaign[campaign["point"] == "base"].set_index("replication")[row["metric"]]
        both = pd.concat([a, b], axis=1, join="inner").dropna()
        res = stats.ttest_rel(both.iloc[:, 0], both.iloc[:, 1])
        ref = res.confidence_interval(0.95)
        assert row["n"] == len(both)
        assert row["mean_diff"] == pytest.approx((both.iloc[:, 0] - both.iloc[:, 1]).mean())
        assert (row["low"], row["high"]) == pytest.approx((ref.low, ref.high))
        assert row["significant"] == bool(res.pvalue < 0.05)
    # replication 3 is missing for "slow"; the NaN lead of base drops replication 2 too
    n = out.set_index(["point", "metric"])["n"]
    assert n[("slow", "tp")] == 3 and n[("slow", "lead")] == 2 and n[("fast", "lead")] == 3


def test_paired_comparison_errors(campaign: pd.DataFrame) -> None:
    with pytest.raises(ValueError, match="baseline"):
        paired_comparison(campaign, baseline="nope", metrics=["tp"])
    with pytest.raises(ValueError, match="once"):
        paired_comparison(pd.concat([campaign, campaign.iloc[:1]]), baseline="base", metrics=["tp"])


# ---------------------------------------------------------------- replications_needed


def brute_force_n(s: float, h: float, n0: int, confidence: float = 0.95) -> int:
    n = n0
    while stats.t.ppf(0.5 + confidence / 2, n - 1) * s / math.sqrt(n) > h:
        n += 1
    return n


@pytest.mark.parametrize(("sigma", "h"), [(2.0, 0.5), (1.0, 0.05), (10.0, 8.0), (3.0, 3.0)])
def test_replications_needed_matches_the_formula(sigma: float, h: float) -> None:
    pilot = np.random.default_rng(int(sigma * 10 + h * 100)).normal(0.0, sigma, 10)
    s = float(np.std(pilot, ddof=1))
    assert replications_needed(pilot, h) == brute_force_n(s, h, 10)


def test_replications_needed_achieves_the_half_width() -> None:
    sigma, h, ratios = 2.0, 0.5, []
    for seed in range(300):
        rng = np.random.default_rng(seed)
        n = replications_needed(rng.normal(10.0, sigma, 20), h)
        ratios.append(mean_ci(rng.normal(10.0, sigma, n)).half_width / h)
    # With the true sigma, n = (t sigma / h)^2 gives half-width ~ h; the pilot's s is
    # noisy, but its median is ~sigma, so the achieved half-width is ~h in the median.
    assert 0.9 <= float(np.median(ratios)) <= 1.1
    # A two-value pilot with s = sigma exactly: the normal-theory count (z sigma / h)^2 = 61.5
    # is a lower bound, and t_{n-1}^2 ~ z^2 (1 + (z^2 + 1) / (2 n)) adds about (z^2 + 1) / 2 = 2.4.
    n = replications_needed([10.0 - sigma / math.sqrt(2), 10.0 + sigma / math.sqrt(2)], h)
    z = stats.norm.ppf(0.975)
    assert math.ceil((z * sigma / h) ** 2) <= n <= math.ceil((z * sigma / h) ** 2 + (z * z + 1) / 2) + 1


def test_replications_needed_at_least_pilot_size() -> None:
    pilot = np.random.default_rng(3).normal(0.0, 1.0, 50)
    assert replications_needed(pilot, half_width=10.0) == 50
    assert replications_needed([1.0, 1.0, 1.0], half_width=0.1) == 3
    with pytest.raises(ValueError, match="at least 2"):
        replications_needed([1.0], half_width=0.1)
    with pytest.raises(ValueError, match="half_width"):
        replications_needed([1.0, 2.0], half_width=0.0)


# ---------------------------------------------------------------- MSER-5


def mser_reference(x: np.ndarray, b: int) -> tuple[int, list[float]]:
    """White's definition written out directly (second implementation)."""
    k = len(x) // b
    y = [float(np.mean(x[i * b : (i + 1) * b])) for i in range(k)]
    stat = []
    for d in range(k // 2 + 1):
        tail = y[d:]
        m = sum(tail) / len(tail)
        stat.append(sum((v - m) ** 2 for v in tail) / len(tail) ** 2)
    return int(np.argmin(stat)) * b, stat


def transient_series(rng: np.random.Generator, n: int = 2000, length: int = 200, height: float = 5.0) -> np.ndarray:
    t = np.arange(n)
    return np.where(t < length, height * (1 - t / length), 0.0) + rng.normal(0.0, 1.0, n)


def test_mser_matches_the_definition() -> None:
    rng = np.random.default_rng(5)
    for b in (1, 5, 7):
        x = transient_series(rng, n=503)
        res = mser(x, batch_size=b)
        index, stat = mser_reference(x, b)
        assert res.truncate_index == index == res.truncate_batches * b
        assert res.statistic == pytest.approx(stat, rel=1e-9, abs=1e-15)
        assert res.n_batches == 503 // b and res.batch_size == b
        assert res.truncated_mean == pytest.approx(x[index : res.n_batches * b].mean())


def test_mser5_truncates_near_the_end_of_a_known_transient() -> None:
    # a linear initial bias of 5 sd falling to 0 at observation 200, then stationary noise
    cuts = np.array([mser(transient_series(np.random.default_rng(seed))).truncate_index for seed in range(30)])
    assert cuts.min() >= 100 and cuts.max() <= 300
    assert 150 <= np.median(cuts) <= 220
    warm = mser(transient_series(np.random.default_rng(0)))
    assert not warm.at_limit


def test_mser5_hardly_truncates_a_stationary_series() -> None:
    cuts = np.array([mser(np.random.default_rng(1000 + s).normal(0.0, 1.0, 2000)).truncate_index for s in range(100)])
    assert np.median(cuts) <= 10
    assert np.mean(cuts <= 100) >= 0.9  # at most 5 % of the data in 9 runs out of 10


def test_mser_flags_a_series_that_never_settles() -> None:
    res = mser(np.linspace(10.0, 0.0, 200) + np.random.default_rng(2).normal(0, 0.1, 200))
    assert res.at_limit and res.truncate_batches == res.n_batches // 2


def test_mser_input_errors() -> None:
    with pytest.raises(ValueError, match="2 full batches"):
        mser([1.0] * 9)
    with pytest.raises(ValueError, match="finite"):
        mser([1.0, np.nan] * 10)
    with pytest.raises(ValueError, match="batch_size"):
        mser([1.0] * 20, batch_size=0)


def test_mser_warmup_in_seconds() -> None:
    rng = np.random.default_rng(9)
    x = transient_series(rng, n=1000)
    interval = 600.0
    ends = interval * (np.arange(1000) + 1)  # interval end times from t = 0
    res = mser(x)
    assert res.truncate_index > 0
    # the warm-up ends with the last deleted interval
    assert mser_warmup(ends, x) == res.truncate_index * interval
    # NaN intervals are dropped before MSER, times follow the kept intervals
    with_nan = x.copy()
    with_nan[[500, 700]] = np.nan
    res_nan = mser(with_nan[~np.isnan(with_nan)])
    assert mser_warmup(ends, with_nan) == ends[~np.isnan(with_nan)][res_nan.truncate_index - 1]
    # nothing deleted (a calm start at the level of a noisy rest: deleting it only shrinks
    # the denominator): the warm-up is the start of the first interval
    flat = np.concatenate([np.zeros(500), np.random.default_rng(1003).normal(0.0, 1.0, 500)])
    assert mser(flat).truncate_index == 0
    assert mser_warmup(3600.0 + ends, flat) == 3600.0
    with pytest.raises(ValueError, match="equal lengths"):
        mser_warmup(ends[:-1], x)


def test_confidence_interval_is_frozen() -> None:
    ci = ConfidenceInterval(1.0, 0.5, 0.5, 1.5, 3, 0.4, 0.95)
    with pytest.raises(AttributeError):
        ci.mean = 2.0  # type: ignore[misc]

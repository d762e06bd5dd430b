"""Output analysis for replicated simulation runs: confidence intervals, paired
comparisons, sample sizes and warm-up detection.

* :func:`mean_ci` is the Student-t confidence interval of a mean over independent
  replications; :func:`paired_difference` the same for the mean difference of two
  paired samples (common random numbers make the pairs positively correlated, and
  the paired interval correspondingly narrower).
* :func:`summarize` and :func:`paired_comparison` apply them to a tidy campaign
  table (one row per replication).
* :func:`replications_needed` is the usual iterative sample-size rule from a pilot
  sample: the smallest ``n`` with ``t_{n-1} s / sqrt(n) <= h``.
* :func:`mser` is MSER-5 (White 1997) for the end of the initial transient;
  :func:`mser_warmup` turns its truncation point into a warm-up time in seconds.

Values keep the units of the input (a CI of throughput in parts/h is in parts/h).
Pure functions over numbers and pandas tables: numpy, scipy and pandas only.

>>> ci = mean_ci([9.0, 10.0, 11.0])
>>> ci.mean, ci.n, ci.std
(10.0, 3, 1.0)
>>> round(ci.half_width, 4)  # t_{0.975, 2} = 4.3027, / sqrt(3)
2.4841
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CI_COLUMNS",
    "PAIRED_COLUMNS",
    "ConfidenceInterval",
    "MserResult",
    "mean_ci",
    "mser",
    "mser_warmup",
    "paired_comparison",
    "paired_difference",
    "replications_needed",
    "summarize",
]

#: Statistic columns of :func:`summarize` (after the ``by`` columns).
CI_COLUMNS = ("metric", "mean", "half_width", "low", "high", "n", "std")
#: Columns of :func:`paired_comparison`.
PAIRED_COLUMNS = ("point", "baseline", "metric", "mean_diff", "half_width", "low", "high", "n", "significant")


@dataclass(frozen=True)
class ConfidenceInterval:
    """A two-sided confidence interval of a mean, in the units of the data.

    ``mean`` is the sample mean, ``std`` the sample standard deviation (ddof = 1),
    ``half_width = t_{(1+confidence)/2, n-1} * std / sqrt(n)``, ``low``/``high`` =
    ``mean -/+ half_width``, ``n`` the number of (non-NaN) values. With ``n < 2``
    ``std``, ``half_width``, ``low`` and ``high`` are NaN (and ``mean`` too for ``n = 0``).
    """

    mean: float
    half_width: float
    low: float
    high: float
    n: int
    std: float
    confidence: float

    def contains(self, value: float) -> bool:
        """True if ``low <= value <= high`` (False for an undefined interval)."""
        return bool(self.low <= value <= self.high)

    @property
    def relative_half_width(self) -> float:
        """``half_width / |mean|`` (dimensionless; inf for a zero mean)."""
        if self.mean == 0:
            return math.inf if self.half_width > 0 else math.nan
        return self.half_width / abs(self.mean)


def _check_confidence(confidence: float) -> None:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")


def _as_1d(values: ArrayLike, name: str = "values") -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    return arr


def _t_quantile(confidence: float, df: int) -> float:
    from scipy import stats  # imported when needed: it costs half a second

    return float(stats.t.ppf(0.5 + confidence / 2.0, df))


def mean_ci(values: ArrayLike, confidence: float = 0.95) -> ConfidenceInterval:
    """Student-t confidence interval of the mean of independent observations.

    NaNs in ``values`` are dropped (``n`` counts the rest). Infinite values are an error.

    >>> ci = mean_ci([1.0, 2.0, 3.0, 4.0, float("nan")], confidence=0.90)
    >>> ci.n, ci.mean, round(ci.low, 4), round(ci.high, 4)
    (4, 2.5, 0.9809, 4.0191)
    >>> mean_ci([5.0]).half_width
    nan
    """
    _check_confidence(confidence)
    arr = _as_1d(values)
    arr = arr[~np.isnan(arr)]
    if np.isinf(arr).any():
        raise ValueError("values contain infinities")
    n = int(arr.size)
    nan = math.nan
    if n == 0:
        return ConfidenceInterval(nan, nan, nan, nan, 0, nan, confidence)
    mean = float(arr.mean())
    if n == 1:
        return ConfidenceInterval(mean, nan, nan, nan, 1, nan, confidence)
    std = float(arr.std(ddof=1))
    half = _t_quantile(confidence, n - 1) * std / math.sqrt(n)
    return ConfidenceInterval(mean, half, mean - half, mean + half, n, std, confidence)


def paired_difference(a: ArrayLike, b: ArrayLike, confidence: float = 0.95) -> ConfidenceInterval:
    """Confidence interval of ``mean(a - b)`` over pairs ``(a[i], b[i])``.

    ``a`` and ``b`` must have the same length (pair ``i`` is, e.g., replication ``i``
    of two variants run with common random numbers); a pair with a NaN on either
    side is dropped.

    >>> ci = paired_difference([10.0, 12.0, 11.0], [9.0, 10.0, 10.0])
    >>> ci.mean, ci.n
    (1.3333333333333333, 3)
    """
    arr_a = _as_1d(a, "a")
    arr_b = _as_1d(b, "b")
    if arr_a.shape != arr_b.shape:
        raise ValueError(f"paired samples need equal lengths, got {arr_a.size} and {arr_b.size}")
    return mean_ci(arr_a - arr_b, confidence)


def _check_columns(df: pd.DataFrame, columns: Sequence[str]) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise KeyError(f"columns not in the table: {missing}; it has {list(df.columns)}")


def summarize(df: pd.DataFrame, by: Sequence[str], metrics: Sequence[str], confidence: float = 0.95) -> pd.DataFrame:
    """Confidence intervals of ``metrics`` per group of ``by``, as a tidy table.

    Columns ``[*by, "metric", "mean", "half_width", "low", "high", "n", "std"]``,
    one row per group x metric (groups sorted, metrics in the given order); NaN values
    of a metric are skipped (``n`` counts the rest). With ``by = []`` the whole table
    is one group.

    >>> df = pd.DataFrame({"point": ["a", "a", "b", "b"], "tp": [1.0, 3.0, 2.0, 2.0]})
    >>> summarize(df, ["point"], ["tp"])[["point", "metric", "mean", "n", "std"]]
      point metric  mean  n       std
    0     a     tp   2.0  2  1.414214
    1     b     tp   2.0  2  0.000000
    """
    _check_confidence(confidence)
    by = list(by)
    metrics = list(metrics)
    _check_columns(df, [*by, *metrics])
    rows: list[dict[str, object]] = []
    groups = df.groupby(by, sort=True, dropna=False) if by else [((), df)]
    for key, group in groups:
        keys = key if isinstance(key, tuple) else (key,)
        for metric in metrics:
            ci = mean_ci(pd.to_numeric(group[metric]).to_numpy(dtype=float, na_value=np.nan), confidence)
            rows.append(
                {
                    **dict(zip(by, keys, strict=True)),
                    "metric": metric,
                    "mean": ci.mean,
                    "half_width": ci.half_width,
                    "low": ci.low,
                    "high": ci.high,
                    "n": ci.n,
                    "std": ci.std,
                }
            )
    out = pd.DataFrame(rows, columns=[*by, *CI_COLUMNS])
    out["n"] = out["n"].astype(int)
    return out


def paired_comparison(
    df: pd.DataFrame,
    *,
    point: str = "point",
    baseline: str,
    pair_on: str = "replication",
    metrics: Sequence[str],
    confidence: float = 0.95,
) -> pd.DataFrame:
    """Paired confidence intervals of ``point - baseline`` for every other design point.

    ``df`` holds one row per (design point, replication): column ``point`` names the
    design point, ``pair_on`` the replication (the seed shared by the points under
    common random numbers). For every design point other than ``baseline`` (in order
    of first appearance) and every metric, the differences are taken over the
    replications present in both (with the metric non-NaN on both sides).

    Columns ``["point", "baseline", "metric", "mean_diff", "half_width", "low", "high",
    "n", "significant"]`` (the first column is called ``"point"`` whatever the name of
    the ``point`` column); ``significant`` is True when the interval excludes 0.

    Raises ValueError when ``baseline`` is not in the table or a (point, replication)
    pair occurs twice.

    >>> df = pd.DataFrame({"point": ["base"] * 3 + ["fast"] * 3, "replication": [0, 1, 2] * 2,
    ...                    "tp": [10.0, 11.0, 12.0, 12.0, 13.5, 14.0]})
    >>> res = paired_comparison(df, baseline="base", metrics=["tp"])
    >>> res[["point", "baseline", "metric", "mean_diff", "n", "significant"]]
      point baseline metric  mean_diff  n  significant
    0  fast     base     tp   2.166667  3         True
    """
    _check_confidence(confidence)
    metrics = list(metrics)
    _check_columns(df, [point, pair_on, *metrics])
    if df.duplicated([point, pair_on]).any():
        dups = df.loc[df.duplicated([point, pair_on], keep=False), [point, pair_on]]
        raise ValueError(f"each ({point}, {pair_on}) pair must occur once; repeated: {dups.values.tolist()[:5]}")
    points = list(pd.unique(df[point]))
    if baseline not in points:
        raise ValueError(f"baseline {baseline!r} not found in column {point!r} (points: {points})")
    base = df[df[point] == baseline].set_index(pair_on)
    rows: list[dict[str, object]] = []
    for other in points:
        if other == baseline:
            continue
        sub = df[df[point] == other].set_index(pair_on)
        common = sub.index.intersection(base.index, sort=False).sort_values()
        for metric in metrics:
            diff_a = pd.to_numeric(sub.loc[common, metric]).to_numpy(dtype=float, na_value=np.nan)
            diff_b = pd.to_numeric(base.loc[common, metric]).to_numpy(dtype=float, na_value=np.nan)
            ci = paired_difference(diff_a, diff_b, confidence)
            rows.append(
                {
                    "point": other,
                    "baseline": baseline,
                    "metric": metric,
                    "mean_diff": ci.mean,
                    "half_width": ci.half_width,
                    "low": ci.low,
                    "high": ci.high,
                    "n": ci.n,
                    "significant": bool(ci.low > 0 or ci.high < 0),
                }
            )
    out = pd.DataFrame(rows, columns=list(PAIRED_COLUMNS))
    out["n"] = out["n"].astype(int)
    out["significant"] = out["significant"].astype(bool)
    return out


def replications_needed(values: ArrayLike, half_width: float, confidence: float = 0.95) -> int:
    """Replications needed for a CI half-width of at most ``half_width`` (units of the data).

    From a pilot sample (NaNs dropped, at least 2 values) with sample standard
    deviation ``s``: the smallest ``n >= len(pilot)`` with
    ``t_{(1+confidence)/2, n-1} * s / sqrt(n) <= half_width`` (Law, *Simulation
    Modeling and Analysis*, the "number of replications" approach). The left side
    decreases with ``n``, so the search is a bracket-and-bisect on it.

    >>> replications_needed([9.0, 11.0, 10.0, 12.0, 8.0], half_width=0.5)  # s = 1.5811; t_40 = 2.0211
    41
    """
    _check_confidence(confidence)
    if not half_width > 0 or not math.isfinite(half_width):
        raise ValueError(f"half_width must be positive and finite, got {half_width!r}")
    arr = _as_1d(values)
    arr = arr[~np.isnan(arr)]
    n0 = int(arr.size)
    if n0 < 2:
        raise ValueError(f"a pilot sample of at least 2 values is needed, got {n0}")
    s = float(arr.std(ddof=1))
    if s == 0.0:
        return n0

    def ok(n: int) -> bool:
        return _t_quantile(confidence, n - 1) * s / math.sqrt(n) <= half_width

    if ok(n0):
        return n0
    # t > z, so the normal-theory n is a lower bound of the answer.
    from scipy import stats

    z = float(stats.norm.ppf(0.5 + confidence / 2.0))
    lo = max(n0, math.ceil((z * s / half_width) ** 2) - 1)  # not ok(lo): invariant of the bisection
    hi = max(lo + 1, 2 * lo)
    while not ok(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return hi


@dataclass(frozen=True)
class MserResult:
    """Result of :func:`mser`.

    ``truncate_batches`` (``d*``) batches, i.e. ``truncate_index = d* * batch_size``
    observations, are to be deleted from the start. ``statistic[d]`` is the MSER
    statistic for deleting ``d`` batches, ``d = 0 .. n_batches // 2``, in squared units
    of the data. ``batch_means`` are the ``n_batches`` means (a trailing partial batch is
    ignored). ``truncated_mean`` is the mean of the observations kept (from
    ``truncate_index`` to the end of the last full batch). ``at_limit`` is True when the
    minimum sits at the end of the searched half: the transient may not be over, so
    the run is too short for a trustworthy warm-up.
    """

    truncate_index: int
    truncate_batches: int
    batch_size: int
    statistic: tuple[float, ...]
    n_batches: int
    batch_means: tuple[float, ...]
    truncated_mean: float
    at_limit: bool


def mser(values: ArrayLike, batch_size: int = 5) -> MserResult:
    """MSER-``batch_size`` truncation point of an output series (White 1997; MSER-5 by default).

    The series is cut into ``k = len(values) // batch_size`` batch means ``Y_1..Y_k``;
    for ``d = 0 .. k // 2`` the statistic is
    ``sum_{i > d} (Y_i - mean(Y_{d+1..k}))^2 / (k - d)^2`` and ``d*`` its minimiser
    (the first one on ties). Values must be finite (drop NaN intervals first;
    :func:`mser_warmup` does); at least 2 full batches are needed.

    >>> r = mser([10.0, 8.0, 6.0, 4.0, 2.0] + [1.0, 0.0] * 20, batch_size=1)
    >>> r.truncate_index, r.at_limit
    (5, False)
    """
    if isinstance(batch_size, bool) or not isinstance(batch_size, int | np.integer) or batch_size < 1:
        raise ValueError(f"batch_size must be a positive integer, got {batch_size!r}")
    batch_size = int(batch_size)
    arr = _as_1d(values)
    if not np.isfinite(arr).all():
        raise ValueError("values must be finite (drop NaN observations first)")
    k = arr.size // batch_size
    if k < 2:
        raise ValueError(f"MSER needs at least 2 full batches of {batch_size}, got {arr.size} values")
    y = arr[: k * batch_size].reshape(k, batch_size).mean(axis=1)
    d_max = k // 2
    # Suffix sums give every truncation's mean and sum of squares in O(k); centring on
    # the overall mean first keeps the cancellation in ``ss`` harmless.
    yc = y - y.mean()
    suffix = np.cumsum(yc[::-1])[::-1]
    suffix_sq = np.cumsum((yc * yc)[::-1])[::-1]
    d = np.arange(d_max + 1)
    m = (k - d).astype(float)
    ss = np.maximum(suffix_sq[d] - suffix[d] * suffix[d] / m, 0.0)
    stat = ss / (m * m)
    best = int(np.argmin(stat))
    return MserResult(
        truncate_index=best * batch_size,
        truncate_batches=best,
        batch_size=batch_size,
        statistic=tuple(float(v) for v in stat),
        n_batches=k,
        batch_means=tuple(float(v) for v in y),
        truncated_mean=float(arr[best * batch_size : k * batch_size].mean()),
        at_limit=bool(best == d_max and d_max > 0),
    )


def mser_warmup(times_s: ArrayLike, values: ArrayLike, batch_size: int = 5) -> float:
    """Suggested warm-up (s) of an interval series by MSER-``batch_size``.

    ``times_s[i]`` is the *end* of interval ``i`` (as ``time_s`` of the interval rows
    of ``timeseries.parquet``), non-decreasing; ``values[i]`` its value. Intervals with a
    NaN value are dropped. The warm-up is the end of the last deleted interval, or the
    start of the first interval when none is deleted (``times_s[0]`` minus the first
    interval's length ``times_s[1] - times_s[0]``, not below 0).

    >>> t = [3600.0 * (i + 1) for i in range(40)]
    >>> v = [5.0, 4.0, 3.0, 2.0] + [1.0, 0.0] * 18
    >>> mser_warmup(t, v, batch_size=1)
    14400.0
    """
    times = _as_1d(times_s, "times_s")
    vals = _as_1d(values)
    if times.shape != vals.shape:
        raise ValueError(f"times_s and values need equal lengths, got {times.size} and {vals.size}")
    if times.size < 2:
        raise ValueError("at least 2 intervals are needed")
    if not np.isfinite(times).all() or (np.diff(times) < 0).any():
        raise ValueError("times_s must be finite and non-decreasing")
    start = max(0.0, float(times[0] - (times[1] - times[0])))
    keep = ~np.isnan(vals)
    times, vals = times[keep], vals[keep]
    result = mser(vals, batch_size)
    if result.truncate_index == 0:
        return start
    return float(times[result.truncate_index - 1])

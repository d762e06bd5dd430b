"""Fault-campaign measures: pure functions over a campaign's replication rows.

A campaign (``factory campaign``) stores one row per (design point, replication)
with the run's KPIs; design points share seeds per replication (common random
numbers), so a faulty point and its fault-free twin (the point with the same
factor values and no faults) are compared replication by replication:

* :func:`fault_loss` — throughput lost to a fault set (paired difference, 1/h and %);
* :func:`fault_costs` — the extra station downtime (min) and its cost ($/yr, with an
  ``[economics]`` table) a fault set brings, paired the same way;
* :func:`detection` — faults injected, detected by the control system and missed;
* :func:`mission_reliability` — the share of replications that met the campaign's
  ``[mission]`` criterion, with an exact (Clopper–Pearson) interval.

>>> rows = pd.DataFrame({"point": ["a"] * 3 + ["b"] * 3, "replication": [0, 1, 2] * 2,
...                      "fault_set": ["none"] * 3 + ["robots"] * 3,
...                      "throughput_per_hour": [60.0, 62.0, 61.0, 55.0, 58.0, 56.0]})
>>> loss = fault_loss(rows, [], ["a", "b"])
>>> float(loss["loss_per_hour"].iloc[0]), loss["fault_free_point"].iloc[0]
(4.666666666666667, 'a')
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from .statistics import paired_comparison

__all__ = [
    "FAULT_FREE_NAMES",
    "clopper_pearson",
    "detection",
    "fault_costs",
    "fault_free_points",
    "fault_loss",
    "fault_twins",
    "is_fault_free",
    "mission_flags",
    "mission_reliability",
]

#: Names of a fault set meaning "no faults injected" (besides an empty or missing one).
FAULT_FREE_NAMES = frozenset({"", "none", "no-faults", "no_faults", "fault-free", "fault_free", "nominal", "baseline"})


def clopper_pearson(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper–Pearson) two-sided interval of a binomial proportion.

    ``(low, high)`` with ``P(X >= k; low) = P(X <= k; high) = (1 - confidence) / 2``;
    low is 0 for ``k = 0`` and high is 1 for ``k = n``; NaNs for ``n = 0``.

    >>> lo, hi = clopper_pearson(0, 10)
    >>> lo, round(hi, 4)
    (0.0, 0.3085)
    >>> [round(v, 4) for v in clopper_pearson(7, 10)]
    [0.3475, 0.9333]
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if n < 0 or not 0 <= successes <= max(n, 0):
        raise ValueError(f"need 0 <= successes <= n, got successes={successes}, n={n}")
    if n == 0:
        return math.nan, math.nan
    from scipy import stats  # imported when needed: it costs half a second

    alpha = 1.0 - confidence
    low = 0.0 if successes == 0 else float(stats.beta.ppf(alpha / 2.0, successes, n - successes + 1))
    high = 1.0 if successes == n else float(stats.beta.ppf(1.0 - alpha / 2.0, successes + 1, n - successes))
    return low, high


def is_fault_free(value: Any) -> bool:
    """Whether a fault set name (or a missing one) means no faults."""
    if value is None or (isinstance(value, float) and math.isnan(value)) or value is pd.NA:
        return True
    return str(value).strip().lower() in FAULT_FREE_NAMES


def mission_flags(values: pd.Series) -> pd.Series:
    """Mission outcomes as 1.0/0.0, NaN where none was recorded."""

    def flag(v: Any) -> float:
        if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
            return math.nan
        if isinstance(v, str):
            text = v.strip().lower()
            if text in ("true", "1", "yes", "ok"):
                return 1.0
            if text in ("false", "0", "no", "failed"):
                return 0.0
            return math.nan
        return 1.0 if bool(v) else 0.0

    return values.map(flag).astype(float)


def fault_loss(
    ok: pd.DataFrame,
    factors: Sequence[str],
    order: Sequence[str],
    confidence: float = 0.95,
    free_points: Mapping[str, bool] | None = None,
) -> pd.DataFrame:
    """Throughput lost by each faulty point against the fault-free point with the same factors.

    A point is fault-free when its manifest entry lists no ``faults`` (``free_points``),
    else (no ``faults`` key) when its fault set is named as in :data:`FAULT_FREE_NAMES`.

    Paired over replications (common random numbers); ``loss_per_hour = fault-free - faulty``
    (1/h), ``loss_percent`` relative to the fault-free mean.
    """
    columns = [
        "point",
        "fault_set",
        "fault_free_point",
        "fault_free_per_hour",
        "throughput_per_hour",
        "loss_per_hour",
        "loss_half_width_per_hour",
        "loss_low_per_hour",
        "loss_high_per_hour",
        "loss_percent",
        "n",
    ]
    if "fault_set" not in ok.columns or "throughput_per_hour" not in ok.columns:
        return pd.DataFrame(columns=columns)
    info = ok.groupby("point", sort=False).first()
    rows: list[dict[str, Any]] = []
    for point, twin in fault_twins(ok, factors, order, free_points):
        pair = ok[ok["point"].isin([point, twin])]
        diff = paired_comparison(pair, baseline=twin, metrics=["throughput_per_hour"], confidence=confidence).iloc[0]
        base_mean = float(pd.to_numeric(ok.loc[ok["point"] == twin, "throughput_per_hour"]).mean())
        mean = float(pd.to_numeric(ok.loc[ok["point"] == point, "throughput_per_hour"]).mean())
        loss = -float(diff["mean_diff"])
        rows.append(
            {
                "point": point,
                "fault_set": str(info.at[point, "fault_set"]),
                "fault_free_point": twin,
                "fault_free_per_hour": base_mean,
                "throughput_per_hour": mean,
                "loss_per_hour": loss,
                "loss_half_width_per_hour": float(diff["half_width"]),
                "loss_low_per_hour": -float(diff["high"]),
                "loss_high_per_hour": -float(diff["low"]),
                "loss_percent": 100.0 * loss / base_mean if base_mean else math.nan,
                "n": int(diff["n"]),
            }
        )
    return pd.DataFrame(rows, columns=columns)


def fault_twins(
    ok: pd.DataFrame,
    factors: Sequence[str],
    order: Sequence[str],
    free_points: Mapping[str, bool] | None = None,
) -> list[tuple[str, str]]:
    """(faulty point, its fault-free twin) pairs, in ``order``: the twin has the same factor
    values and injects no fault (by ``free_points``, else by its fault set's name); a lone
    fault-free point is everybody's twin."""
    if "fault_set" not in ok.columns or ok.empty:
        return []
    info = ok.groupby("point", sort=False).first()

    def free(point: str) -> bool:
        known = (free_points or {}).get(point)
        return is_fault_free(info.at[point, "fault_set"]) if known is None else known

    def key(point: str) -> tuple[str, ...]:
        return tuple(str(info.at[point, f]) for f in factors)

    clean = [p for p in info.index if free(p)]
    faulty = [p for p in info.index if not free(p)]
    pairs = []
    for point in sorted(faulty, key=lambda p: order.index(p) if p in order else len(order)):
        twins = [p for p in clean if key(p) == key(point)]
        twin = twins[0] if twins else (clean[0] if len(clean) == 1 else None)
        if twin is not None:
            pairs.append((str(point), str(twin)))
    return pairs


def fault_costs(
    ok: pd.DataFrame,
    factors: Sequence[str],
    order: Sequence[str],
    confidence: float = 0.95,
    free_points: Mapping[str, bool] | None = None,
) -> pd.DataFrame:
    """What each fault set costs against its fault-free twin, paired over replications:
    extra station downtime (``down_minutes``, min over the window) and, when the rows have
    an ``[economics]`` valuation, the extra downtime cost and the ROI lost (``annual_downtime_cost``
    $/yr, ``roi_percent``). One row per (point, metric): ``change`` = faulty - fault-free, with
    its confidence interval."""
    columns = [
        "point",
        "fault_set",
        "fault_free_point",
        "metric",
        "fault_free_mean",
        "mean",
        "change",
        "half_width",
        "low",
        "high",
        "n",
    ]
    metrics = [m for m in ("down_minutes", "annual_downtime_cost", "roi_percent") if m in ok.columns]
    rows: list[dict[str, Any]] = []
    for point, twin in fault_twins(ok, factors, order, free_points):
        pair = ok[ok["point"].isin([point, twin])]
        usable = [m for m in metrics if pd.to_numeric(pair[m], errors="coerce").notna().any()]
        if not usable:
            continue
        diffs = {
            str(r["metric"]): r
            for r in paired_comparison(pair, baseline=twin, metrics=usable, confidence=confidence).to_dict("records")
        }
        fault_set = str(ok.loc[ok["point"] == point, "fault_set"].iloc[0])
        for m in usable:
            d = diffs[m]
            rows.append(
                {
                    "point": point,
                    "fault_set": fault_set,
                    "fault_free_point": twin,
                    "metric": m,
                    "fault_free_mean": float(pd.to_numeric(ok.loc[ok["point"] == twin, m]).mean()),
                    "mean": float(pd.to_numeric(ok.loc[ok["point"] == point, m]).mean()),
                    "change": float(d["mean_diff"]),
                    "half_width": float(d["half_width"]),
                    "low": float(d["low"]),
                    "high": float(d["high"]),
                    "n": int(d["n"]),
                }
            )
    return pd.DataFrame(rows, columns=columns)


def detection(ok: pd.DataFrame, order: Sequence[str]) -> pd.DataFrame:
    """Per point: faults injected over all its replications, detected by the control system
    (an alarm while in effect), missed, the detected share and the mean time to detect (s)."""
    columns = ["point", "injected", "detected", "undetected", "detected_share", "detect_mean_s"]
    if "faults_injected" not in ok.columns:
        return pd.DataFrame(columns=columns)
    rows = []
    for point in order:
        g = ok[ok["point"] == point]
        injected = int(pd.to_numeric(g["faults_injected"]).fillna(0).sum())
        if not injected:
            continue
        detected = int(pd.to_numeric(g["faults_detected"]).fillna(0).sum())
        delay = (
            pd.to_numeric(g["fault_detect_mean_s"], errors="coerce")
            if "fault_detect_mean_s" in g
            else 0.0 * g["faults_detected"]
        )
        weights = pd.to_numeric(g["faults_detected"]).fillna(0)
        mean_delay = float((delay.fillna(0) * weights).sum() / detected) if detected else math.nan
        rows.append(
            {
                "point": point,
                "injected": injected,
                "detected": detected,
                "undetected": injected - detected,
                "detected_share": detected / injected,
                "detect_mean_s": mean_delay,
            }
        )
    return pd.DataFrame(rows, columns=columns)


def fault_free_points(manifest: Mapping[str, Any]) -> dict[str, bool]:
    """Point name -> whether its manifest entry injects no fault (points without a ``faults`` list left out)."""
    out: dict[str, bool] = {}
    for p in manifest.get("points") or []:
        if isinstance(p, dict) and "name" in p and isinstance(p.get("faults"), list):
            out[str(p["name"])] = not p["faults"]
    return out


def mission_reliability(ok: pd.DataFrame, order: Sequence[str], confidence: float = 0.95) -> pd.DataFrame:
    """Per point: replications with a mission outcome, successes, their share and its exact
    (Clopper–Pearson) interval at ``confidence``."""
    columns = ["point", "n", "successes", "mission_share", "low_share", "high_share"]
    if "mission" not in ok.columns:
        return pd.DataFrame(columns=columns)
    flags = mission_flags(ok["mission"])
    rows = []
    for point in order:
        f = flags[ok["point"] == point].dropna()
        if f.empty:
            continue
        k, n = int(f.sum()), int(f.size)
        low, high = clopper_pearson(k, n, confidence)
        rows.append(
            {"point": point, "n": n, "successes": k, "mission_share": k / n, "low_share": low, "high_share": high}
        )
    return pd.DataFrame(rows, columns=columns)

"""The report of a campaign: :class:`CampaignReport` and reading a campaign folder into it.

A **campaign folder** is one with ``campaign.json`` and ``replications/*.parquet``
(:mod:`factory.campaign.store`). :func:`load_campaign_folder` reads it and computes
what the report shows: KPI means with confidence intervals per design point, paired
differences against the baseline, the throughput and downtime lost to each fault set,
fault detection, mission reliability with exact (Clopper–Pearson) intervals and ROI
(the measures of :mod:`factory.reports.campaign` and :mod:`factory.reports.statistics`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .campaign import detection, fault_costs, fault_free_points, fault_loss, mission_reliability
from .folder import ReportError, compute, read_file, read_json
from .statistics import paired_comparison, replications_needed, summarize
from .tables import unit_of

__all__ = [
    "CAMPAIGN_META_COLUMNS",
    "ECONOMICS_COLUMNS",
    "KPI_COLUMNS",
    "CampaignReport",
    "load_campaign_folder",
]

#: Columns of a campaign replication row that are not KPIs.
CAMPAIGN_META_COLUMNS = (
    "point",
    "point_index",
    "fault_set",
    "replication",
    "seed",
    "status",
    "error",
    "attempts",
    "wall_s",
    "digest",
)

#: The scalar KPIs of a replication, in display order (others found in the rows follow).
KPI_COLUMNS = ("throughput_per_hour", "parts_out", "lead_time_mean_s", "wip_mean", "down_minutes")

#: Economics columns of a replication (ROI table), when present.
ECONOMICS_COLUMNS = ("roi_percent", "payback_years", "npv", "irr", "irr_percent")

#: Replication statuses counted as finished.
_OK_STATUS = frozenset({"ok", "done", "success", "succeeded"})


@dataclass
class CampaignReport:
    """What the report of a campaign shows.

    Attributes:
        path: the campaign folder.
        manifest: campaign.json.
        replications: every replication row (replications/*.parquet), in (point index, replication) order.
        metrics: KPI columns summarised (units from their names, see :func:`unit_of`).
        factors: design factors (columns of the rows).
        baseline: the baseline design point (name).
        status: per point: replications found, ok and failed.
        kpi_means: per point and KPI: mean, CI half-width, low, high, n, std (``summarize``), and
            ``replications_for_5pct``: replications needed for a half width of 5 % of the mean.
        paired: per non-baseline point and KPI: mean difference to the baseline with its CI.
        fault_loss: per point with faults: throughput lost against its fault-free twin (1/h and %).
        fault_costs: per point with faults and metric: extra downtime (min), its cost ($/yr) and
            the ROI change against the fault-free twin.
        detection: per point: faults injected, detected by the control system, missed.
        mission: per point: replications with a mission outcome, successes, share and its
            exact (Clopper–Pearson) interval.
        roi: per point and economics column: mean with CI (empty without economics columns).
        confidence: confidence level of the intervals.
        notes: what could not be shown, and why.
    """

    path: Path
    manifest: dict[str, Any]
    replications: pd.DataFrame
    metrics: list[str]
    factors: list[str]
    baseline: str
    status: pd.DataFrame
    kpi_means: pd.DataFrame
    paired: pd.DataFrame
    fault_loss: pd.DataFrame
    fault_costs: pd.DataFrame
    detection: pd.DataFrame
    mission: pd.DataFrame
    roi: pd.DataFrame
    confidence: float = 0.95
    notes: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        """Campaign name."""
        return str(self.manifest.get("name") or self.manifest.get("campaign") or self.path.name)

    @property
    def points(self) -> list[str]:
        """Design point names in manifest order."""
        return _point_order(self.manifest, self.replications)


def _point_order(manifest: Mapping[str, Any], rows: pd.DataFrame) -> list[str]:
    names: list[str] = []
    points = manifest.get("points") or []
    for p in sorted(points, key=lambda p: p.get("index", 0) if isinstance(p, dict) else 0):
        if isinstance(p, dict) and "name" in p:
            names.append(str(p["name"]))
    for name in pd.unique(rows["point"].astype(str)) if "point" in rows else []:
        if name not in names:
            names.append(str(name))
    return names


def _read_replications(folder: Path) -> pd.DataFrame:
    rep_dir = folder / "replications"
    files = sorted(rep_dir.glob("*.parquet")) if rep_dir.is_dir() else []
    if not files:
        raise ReportError(f"{rep_dir}: no replication files (*.parquet); has the campaign run?")
    frames = [read_file(f, pd.read_parquet) for f in files]
    rows = (
        pd.concat([f for f in frames if not f.empty], ignore_index=True)
        if any(not f.empty for f in frames)
        else frames[0]
    )
    if "point" not in rows.columns or "replication" not in rows.columns:
        raise ReportError(f"{rep_dir}: replication rows have no 'point' and 'replication' columns")
    rows["point"] = rows["point"].astype(str)
    sort = [c for c in ("point_index", "replication") if c in rows.columns]
    return rows.sort_values(sort, kind="stable").reset_index(drop=True)


def load_campaign_folder(folder: Path, confidence: float = 0.95) -> CampaignReport:
    """Read the campaign folder ``folder`` into a :class:`CampaignReport` (intervals at ``confidence``).

    Raises:
        ReportError: a file is missing or garbled, no replication finished, or a table
            cannot be computed from them.
    """
    manifest = read_json(folder / "campaign.json")
    if not isinstance(manifest.get("points", []), list):
        raise ReportError(f"{folder / 'campaign.json'}: 'points' is not a list")
    rows = _read_replications(folder)
    notes: list[str] = []
    factors: list[str] = []
    for p in manifest.get("points") or []:
        for key in (p.get("factors") or {}) if isinstance(p, dict) else {}:
            if key not in factors and key in rows.columns:
                factors.append(str(key))
    order = _point_order(manifest, rows)
    ok_mask = (
        rows["status"].astype(str).str.lower().isin(_OK_STATUS)
        if "status" in rows.columns
        else pd.Series(True, index=rows.index)
    )
    status = (
        pd.DataFrame({"point": rows["point"], "ok": ok_mask})
        .groupby("point", sort=False)["ok"]
        .agg(replications="size", ok="sum")
        .reindex(order)
        .fillna(0)
        .astype(int)
        .reset_index()
    )
    status["failed"] = status["replications"] - status["ok"]
    ok = rows[ok_mask].copy()
    if ok.empty:
        raise ReportError(f"{folder / 'replications'}: no replication finished with status ok")
    if int(status["failed"].sum()):
        notes.append(f"{int(status['failed'].sum())} replication(s) failed and are left out of the statistics")

    skip = set(CAMPAIGN_META_COLUMNS) | set(factors) | set(ECONOMICS_COLUMNS) | {"mission"}
    numeric = [c for c in ok.columns if c not in skip and pd.api.types.is_numeric_dtype(ok[c])]
    numeric = [c for c in numeric if not pd.api.types.is_bool_dtype(ok[c]) and ok[c].notna().any()]
    metrics = [c for c in KPI_COLUMNS if c in numeric] + [c for c in numeric if c not in KPI_COLUMNS]
    economics = [
        c for c in ECONOMICS_COLUMNS if c in ok.columns and pd.to_numeric(ok[c], errors="coerce").notna().any()
    ]

    baseline = _baseline(manifest, order, folder)
    kpi_means = compute(
        folder, "KPI means", lambda: _unit_column(_ordered(summarize(ok, ["point"], metrics, confidence), order))
    )
    kpi_means["replications_for_5pct"] = compute(
        folder, "replications needed", lambda: _replications_for(ok, kpi_means, 0.05, confidence)
    )
    if baseline in set(ok["point"]) and len(set(ok["point"])) > 1 and metrics:
        paired = compute(
            folder,
            "paired differences",
            lambda: _unit_column(paired_comparison(ok, baseline=baseline, metrics=metrics, confidence=confidence)),
        )
    else:
        paired = pd.DataFrame(
            columns=["point", "baseline", "metric", "mean_diff", "half_width", "low", "high", "n", "significant"]
        )
        notes.append(f"no paired differences: baseline {baseline!r} has no finished replication or is the only point")
    fault_loss_table = compute(
        folder,
        "throughput loss per fault set",
        lambda: fault_loss(ok, factors, order, confidence, fault_free_points(manifest)),
    )
    costs = compute(
        folder, "fault costs", lambda: fault_costs(ok, factors, order, confidence, fault_free_points(manifest))
    )
    detected = compute(folder, "fault detection", lambda: detection(ok, order))
    if fault_loss_table.empty:
        notes.append("no throughput loss per fault set: no fault-free point to compare with, or no faulty one")
    mission = mission_reliability(ok, order, confidence)
    if mission.empty:
        notes.append("no mission reliability: the replications record no mission outcome")
    roi = (
        compute(folder, "ROI", lambda: _unit_column(_ordered(summarize(ok, ["point"], economics, confidence), order)))
        if economics
        else pd.DataFrame(columns=["point", "metric", "mean", "half_width", "low", "high", "n", "std"])
    )
    return CampaignReport(
        path=folder,
        manifest=manifest,
        replications=rows,
        metrics=metrics,
        factors=factors,
        baseline=baseline,
        status=status,
        kpi_means=kpi_means,
        paired=paired,
        fault_loss=fault_loss_table,
        fault_costs=costs,
        detection=detected,
        mission=mission,
        roi=roi,
        confidence=confidence,
        notes=notes,
    )


def _replications_for(ok: pd.DataFrame, means: pd.DataFrame, relative: float, confidence: float) -> list[float]:
    """Per row of ``means``: replications needed for a half width of ``relative`` x |mean|
    (from the replications' standard deviation); NaN where the mean is 0 or n < 2."""
    out: list[float] = []
    for point, metric, mean, n in zip(means["point"], means["metric"], means["mean"], means["n"], strict=True):
        values = pd.to_numeric(ok.loc[ok["point"] == point, metric], errors="coerce").dropna().to_numpy(dtype=float)
        if n < 2 or not math.isfinite(mean) or mean == 0 or len(values) < 2:
            out.append(math.nan)
            continue
        if float(np.std(values, ddof=1)) == 0.0:
            out.append(float(len(values)))
            continue
        out.append(float(replications_needed(values, relative * abs(mean), confidence)))
    return out


def _unit_column(table: pd.DataFrame) -> pd.DataFrame:
    """Insert a ``unit`` column after ``metric`` (the unit of that row's values)."""
    out = table.copy()
    out.insert(list(out.columns).index("metric") + 1, "unit", out["metric"].map(lambda m: unit_of(str(m))))
    return out


def _ordered(table: pd.DataFrame, order: Sequence[str]) -> pd.DataFrame:
    rank = {name: i for i, name in enumerate(order)}
    key = table["point"].map(lambda p: rank.get(str(p), len(rank)))
    return table.assign(_rank=key).sort_values("_rank", kind="stable").drop(columns="_rank").reset_index(drop=True)


def _baseline(manifest: Mapping[str, Any], order: Sequence[str], folder: Path) -> str:
    base = manifest.get("baseline")
    if base is None:
        return order[0] if order else ""
    if isinstance(base, dict):
        base = base.get("name", base.get("index"))
    if isinstance(base, int) and not isinstance(base, bool):
        for p in manifest.get("points") or []:
            if isinstance(p, dict) and p.get("index") == base:
                return str(p.get("name"))
        raise ReportError(f"{folder / 'campaign.json'}: baseline index {base} is not a point index")
    return str(base)

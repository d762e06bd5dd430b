"""Reports of a results folder: tables for the terminal, CSV files and an HTML page.

:func:`load_report` reads a results folder and computes everything the report shows:

* a **run folder** (one with ``summary.json``, written by ``RunResult.save`` or
  ``factory run --out``, see docs/results.md) gives a :class:`RunReport`: line KPIs,
  station state shares, throughput over time, lead times, state intervals,
  bottleneck shares, availability (MTBF/MTTR) and OEE;
* a **campaign folder** (one with ``campaign.json`` and ``replications/*.parquet``)
  gives a :class:`CampaignReport`: KPI means with confidence intervals per design
  point, paired differences against the baseline, the throughput lost to each fault
  set, mission reliability with exact (Clopper–Pearson) intervals and ROI.

:func:`report_tables` turns a report into named tables, :func:`format_tables` into
terminal text, :func:`write_csv` into CSV files and :func:`write_html` into one
self-contained HTML file (:mod:`factory.reports.html`). Every file is written to a
temporary file beside the target and renamed into place.

Times are in seconds, rates per hour, shares are fractions (0..1) unless a column
name says otherwise (``_percent``, ``_minutes``, ``_years``).

The command is ``factory report RESULTS_DIR [--html F] [--csv DIR]`` (:mod:`factory.cli`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pandas as pd

from .availability import availability_table
from .bottleneck import bottleneck_shares, state_intervals
from .campaign import (
    FAULT_FREE_NAMES,
    clopper_pearson,
    detection,
    fault_costs,
    fault_free_points,
    fault_loss,
    mission_reliability,
)
from .oee import line_oee, oee_bottleneck, oee_table, oee_waterfall
from .results import recompute_kpis
from .statistics import mser, mser_warmup, paired_comparison, replications_needed, summarize
from .tables import (
    MAX_TEXT_ROWS,
    STATE_COLUMNS,
    STATES,
    format_tables,
    is_share,
    label,
    unit_of,
    write_atomic,
    write_csv,
)

__all__ = [
    "CAMPAIGN_META_COLUMNS",
    "ECONOMICS_COLUMNS",
    "FAULT_FREE_NAMES",
    "KPI_COLUMNS",
    "MAX_TEXT_ROWS",
    "STATES",
    "STATE_COLUMNS",
    "CampaignReport",
    "ReportError",
    "RunReport",
    "clopper_pearson",
    "format_tables",
    "is_share",
    "label",
    "load_report",
    "report_tables",
    "unit_of",
    "write_csv",
    "write_html",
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


_RUN_FILES = ("stations.csv", "timeseries.parquet", "events.parquet", "parts.parquet")
_OK_STATUS = frozenset({"ok", "done", "success", "succeeded"})


class ReportError(Exception):
    """A results folder that cannot be reported on; the message is one line naming the file."""


T = TypeVar("T")


# ---------------------------------------------------------------------------- helpers


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _read(path: Path, reader: Callable[[Path], T], what: str = "") -> T:
    if not path.is_file():
        raise ReportError(f"{path}: missing{what}")
    try:
        return reader(path)
    except ReportError:
        raise
    except Exception as exc:  # a garbled file: name it, in one line
        raise ReportError(f"{path}: cannot read it ({_one_line(exc)})") from exc


def _compute(folder: Path, what: str, fn: Callable[[], T]) -> T:
    try:
        return fn()
    except ReportError:
        raise
    except Exception as exc:
        raise ReportError(f"{folder}: cannot compute {what} ({_one_line(exc)})") from exc


def _read_json(path: Path) -> dict[str, Any]:
    def load(p: Path) -> dict[str, Any]:
        with open(p, encoding="utf-8") as fh:
            data = json.load(fh)
        if not isinstance(data, dict):
            raise ValueError("expected a JSON object")
        return data

    return _read(path, load)


def _station_name(path: Any) -> str:
    text = str(path)
    return text[len("cells/") :] if text.startswith("cells/") else text


# ---------------------------------------------------------------------------- run report


@dataclass
class RunReport:
    """What the report of one run shows (docs/results.md describes the source files).

    Attributes:
        path: the results folder.
        summary: summary.json.
        kpis: one row per line KPI (``kpi``, ``value``, ``unit``).
        stations: stations.csv, indexed by station.
        states: the eight state shares (fractions) of each equipment station (servers > 0).
        line: the line time series, indexed by ``time_s`` (end of the interval, s):
            ``interval_s``, ``throughput_per_hour``, ``wip_mean``, ``wip``, ``parts_in``, ``parts_out``.
        lead_times: parts out in the window: ``id``, ``entered_s``, ``left_s``, ``lead_time_s``.
        intervals: state intervals in the window (``station, server, state, start_s, end_s``).
        bottleneck: sole/shifting bottleneck shares per station.
        availability: failures, uptime, downtime, availability, MTBF and MTTR per station (s).
        oee: the OEE table per station (fractions).
        line_oee: the line's OEE figures.
        warmup: the MSER-5 warm-up suggestion for the line's WIP and throughput series
            (``metric, intervals, batch_size, suggested_warmup_s, configured_warmup_s, at_limit``).
        waterfall: the OEE waterfall of ``waterfall_station`` (``step, value, start, end``).
        notes: what could not be shown, and why.
    """

    path: Path
    summary: dict[str, Any]
    kpis: pd.DataFrame
    stations: pd.DataFrame
    states: pd.DataFrame
    line: pd.DataFrame
    lead_times: pd.DataFrame
    intervals: pd.DataFrame
    bottleneck: pd.DataFrame
    availability: pd.DataFrame
    oee: pd.DataFrame
    line_oee: dict[str, Any] = field(default_factory=dict)
    warmup: pd.DataFrame = field(default_factory=pd.DataFrame)
    waterfall: pd.DataFrame = field(default_factory=pd.DataFrame)
    waterfall_station: str = ""
    notes: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        """Scenario name."""
        return str(self.summary.get("scenario", self.path.name))

    @property
    def until_s(self) -> float:
        """End of the run, s."""
        return float(self.summary["until_s"])

    @property
    def warmup_s(self) -> float:
        """End of the warm-up, s."""
        return float(self.summary["warmup_s"])


def _warmup_table(line: pd.DataFrame, configured_s: float) -> pd.DataFrame:
    """MSER-5 (MSER-1 for series under 20 intervals) on the whole line series, from t = 0:
    the warm-up it suggests for the mean WIP and the throughput, next to the one used."""
    columns = ["metric", "intervals", "batch_size", "suggested_warmup_s", "configured_warmup_s", "at_limit"]
    rows = []
    for metric in ("wip_mean", "throughput_per_hour"):
        if metric not in line.columns:
            continue
        values = pd.to_numeric(line[metric], errors="coerce").to_numpy(dtype=float)
        n = int(np.isfinite(values).sum())
        batch = 5 if n >= 20 else 1
        if n < 2 * batch:
            continue
        times = line.index.to_numpy(dtype=float)
        result = mser(values[np.isfinite(values)], batch)
        rows.append(
            {
                "metric": metric,
                "intervals": n,
                "batch_size": batch,
                "suggested_warmup_s": mser_warmup(times, values, batch),
                "configured_warmup_s": configured_s,
                "at_limit": bool(result.at_limit),
            }
        )
    return pd.DataFrame(rows, columns=columns)


def _kpi_table(kpis: Mapping[str, Any]) -> pd.DataFrame:
    rows = []
    for key, value in kpis.items():
        if isinstance(value, bool) or (value is not None and not isinstance(value, int | float | str)):
            continue
        rows.append({"kpi": key, "value": math.nan if value is None else value, "unit": unit_of(key)})
    return pd.DataFrame(rows, columns=["kpi", "value", "unit"])


def _states_table(stations: pd.DataFrame) -> pd.DataFrame:
    if "servers" not in stations.columns:
        raise ValueError("no 'servers' column")
    equipment = stations[pd.to_numeric(stations["servers"], errors="coerce").fillna(0) > 0]
    out = pd.DataFrame(index=equipment.index)
    out.index.name = "station"
    out["kind"] = equipment["kind"].astype(str) if "kind" in equipment.columns else ""
    for state, column in STATE_COLUMNS.items():
        if column in equipment.columns:
            out[state] = pd.to_numeric(equipment[column], errors="coerce").fillna(0.0)
        else:
            out[state] = 0.0
    return out


def _line_series(timeseries: pd.DataFrame) -> pd.DataFrame:
    line = timeseries[timeseries["entity"] == "line"]
    if line.empty:
        return pd.DataFrame(columns=["interval_s", "throughput_per_hour", "wip_mean"]).rename_axis("time_s")
    wide = line.pivot_table(index="time_s", columns="metric", values="value", aggfunc="last")
    wide.columns.name = None
    wide.insert(0, "interval_s", line.groupby("time_s")["interval_s"].first())
    return wide.sort_index()


def _lead_times(parts: pd.DataFrame, warmup_s: float, until_s: float) -> pd.DataFrame:
    left = pd.to_numeric(parts["left_s"], errors="coerce")
    out = parts[(parts["fate"] == "out") & (left >= warmup_s) & (left <= until_s)]
    table = out[["id", "entered_s", "left_s"]].copy()
    table["lead_time_s"] = table["left_s"] - table["entered_s"]
    return table.reset_index(drop=True)


def _empty_intervals() -> pd.DataFrame:
    return pd.DataFrame(columns=["station", "server", "state", "start_s", "end_s"])


def _load_run(folder: Path) -> RunReport:
    summary = _read_json(folder / "summary.json")
    for key in ("until_s", "warmup_s", "kpis"):
        if key not in summary:
            raise ReportError(f"{folder / 'summary.json'}: no {key!r} (not a results summary of docs/results.md)")
    for name in _RUN_FILES:
        if not (folder / name).is_file():
            raise ReportError(f"{folder / name}: missing (a run folder needs summary.json and {', '.join(_RUN_FILES)})")
    until_s, warmup_s = float(summary["until_s"]), float(summary["warmup_s"])

    def read_stations(p: Path) -> pd.DataFrame:
        df = pd.read_csv(p)
        if "station" not in df.columns:
            raise ValueError("no 'station' column")
        df["station"] = df["station"].astype(str)
        return df.set_index("station")

    stations = _read(folder / "stations.csv", read_stations)
    timeseries = _read(folder / "timeseries.parquet", pd.read_parquet)
    events = _read(folder / "events.parquet", pd.read_parquet)
    parts = _read(folder / "parts.parquet", pd.read_parquet)
    kpis = _compute(folder, "the KPIs from the result tables", lambda: recompute_kpis(folder))
    notes: list[str] = []

    states = _compute(folder, "station states (stations.csv)", lambda: _states_table(stations))
    line = _compute(folder, "the line time series (timeseries.parquet)", lambda: _line_series(timeseries))
    warmup = _compute(
        folder, "the warm-up suggestion", lambda: _warmup_table(line, float(summary.get("warmup_s", 0.0)))
    )
    lead = _compute(folder, "lead times (parts.parquet)", lambda: _lead_times(parts, warmup_s, until_s))
    has_states = not events.empty and "kind" in events.columns and bool((events["kind"] == "state").any())
    if has_states:
        intervals = _compute(
            folder, "state intervals (events.parquet)", lambda: state_intervals(events, until_s, warmup_s)
        )
        shares = _compute(folder, "bottleneck shares", lambda: bottleneck_shares(events, until_s, warmup_s))
        avail = _compute(folder, "availability", lambda: availability_table(events, stations, until_s, warmup_s))
    else:
        notes.append(
            f"events.parquet holds no state events (events kept: {summary.get('events_kept', '?')}): "
            "no state timeline, bottleneck shares or availability table; run with --events summary"
        )
        intervals = _empty_intervals()
        shares = pd.DataFrame(columns=["sole_share", "shifting_share", "total_share"]).rename_axis("station")
        avail = pd.DataFrame(
            columns=["failures", "uptime_s", "downtime_s", "availability", "mtbf_s", "mttr_s"]
        ).rename_axis("station")
    oee = _compute(folder, "OEE", lambda: oee_table(stations))
    station = _compute(folder, "the line's bottleneck", lambda: _waterfall_station(stations, oee, shares))
    waterfall = pd.DataFrame(columns=["step", "value", "start", "end"])
    line_figures: dict[str, Any] = {}
    if station:
        line_figures = _compute(folder, "line OEE", lambda: dict(line_oee(stations, kpis, station=station)))
        row = oee.loc[[station]].iloc[0]
        waterfall = _compute(folder, f"the OEE waterfall of {station}", lambda: oee_waterfall(row))
    else:
        notes.append("no equipment station with planned time: no OEE waterfall")
    if lead.empty:
        notes.append("no part left through a sink in the window: no lead-time distribution")
    return RunReport(
        path=folder,
        summary=summary,
        kpis=_kpi_table(kpis),
        stations=stations,
        states=states,
        line=line,
        warmup=warmup,
        lead_times=lead,
        intervals=intervals,
        bottleneck=shares,
        availability=avail,
        oee=oee,
        line_oee=line_figures,
        waterfall=waterfall,
        waterfall_station=station,
        notes=notes,
    )


def _waterfall_station(stations: pd.DataFrame, oee: pd.DataFrame, shares: pd.DataFrame) -> str:
    """The station that rates the line: the measured bottleneck (largest total bottleneck share,
    ties: larger sole share), else ``oee_bottleneck`` (largest active share of planned time)."""
    if oee.empty:
        return ""
    rated = [str(s) for s in oee.index if pd.notna(oee.loc[[s], "oee"].iloc[0])]
    if not rated:
        return ""
    if not shares.empty and float(shares["total_share"].astype(float).max()) > 0:
        ranked = shares.astype(float).reset_index()
        ranked = ranked[ranked["station"].astype(str).isin(rated)]
        ranked = ranked.sort_values(["total_share", "sole_share"], ascending=False, kind="stable")
        if not ranked.empty:
            return str(ranked["station"].iloc[0])
    name = oee_bottleneck(stations)
    return name if name in rated else rated[0]


# ---------------------------------------------------------------------------- campaign report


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
    frames = [_read(f, pd.read_parquet) for f in files]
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


def _load_campaign(folder: Path, confidence: float = 0.95) -> CampaignReport:
    manifest = _read_json(folder / "campaign.json")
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
    kpi_means = _compute(
        folder, "KPI means", lambda: _unit_column(_ordered(summarize(ok, ["point"], metrics, confidence), order))
    )
    kpi_means["replications_for_5pct"] = _compute(
        folder, "replications needed", lambda: _replications_for(ok, kpi_means, 0.05, confidence)
    )
    if baseline in set(ok["point"]) and len(set(ok["point"])) > 1 and metrics:
        paired = _compute(
            folder,
            "paired differences",
            lambda: _unit_column(paired_comparison(ok, baseline=baseline, metrics=metrics, confidence=confidence)),
        )
    else:
        paired = pd.DataFrame(
            columns=["point", "baseline", "metric", "mean_diff", "half_width", "low", "high", "n", "significant"]
        )
        notes.append(f"no paired differences: baseline {baseline!r} has no finished replication or is the only point")
    fault_loss_table = _compute(
        folder,
        "throughput loss per fault set",
        lambda: fault_loss(ok, factors, order, confidence, fault_free_points(manifest)),
    )
    costs = _compute(
        folder, "fault costs", lambda: fault_costs(ok, factors, order, confidence, fault_free_points(manifest))
    )
    detected = _compute(folder, "fault detection", lambda: detection(ok, order))
    if fault_loss_table.empty:
        notes.append("no throughput loss per fault set: no fault-free point to compare with, or no faulty one")
    mission = mission_reliability(ok, order, confidence)
    if mission.empty:
        notes.append("no mission reliability: the replications record no mission outcome")
    roi = (
        _compute(folder, "ROI", lambda: _unit_column(_ordered(summarize(ok, ["point"], economics, confidence), order)))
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


# ---------------------------------------------------------------------------- entry points


def load_report(results_dir: str | os.PathLike[str], confidence: float = 0.95) -> RunReport | CampaignReport:
    """Read a run folder (with summary.json) or a campaign folder (with campaign.json).

    Raises:
        ReportError: the folder is missing, holds neither, or a file is missing or garbled
            (the message is one line naming the folder or file).
    """
    folder = Path(results_dir)
    if not folder.exists():
        raise ReportError(f"{folder}: no such folder")
    if not folder.is_dir():
        raise ReportError(f"{folder}: not a folder")
    if (folder / "campaign.json").exists():
        return _load_campaign(folder, confidence)
    if (folder / "summary.json").exists():
        return _load_run(folder)
    raise ReportError(f"{folder}: not a results folder (no summary.json of a run, no campaign.json of a campaign)")


def report_tables(report: RunReport | CampaignReport) -> dict[str, pd.DataFrame]:
    """The report's tables by name, each with plain columns (no index); units as in :func:`unit_of`."""
    if isinstance(report, RunReport):
        line = report.line.reset_index()
        keep = [c for c in ("time_s", "interval_s", "throughput_per_hour", "wip_mean", "parts_out") if c in line]
        return {
            "kpis": report.kpis.copy(),
            "station_states": report.states.reset_index(),
            "availability": report.availability.reset_index(),
            "oee": report.oee.reset_index(),
            "bottleneck": report.bottleneck.reset_index(),
            "throughput": line[keep],
            "warmup": report.warmup.copy(),
        }
    points = []
    for p in report.manifest.get("points") or []:
        if isinstance(p, dict):
            points.append(
                {
                    "point": p.get("name"),
                    "index": p.get("index"),
                    "fault_set": p.get("fault_set"),
                    **(p.get("factors") or {}),
                }
            )
    tables = {
        "points": pd.DataFrame(points).merge(report.status, on="point", how="left") if points else report.status.copy(),
        "kpi_means": report.kpi_means.copy(),
        "paired_differences": report.paired.copy(),
        "fault_loss": report.fault_loss.copy(),
        "fault_costs": report.fault_costs.copy(),
        "fault_detection": report.detection.copy(),
        "mission": report.mission.copy(),
    }
    if not report.roi.empty:
        tables["roi"] = report.roi.copy()
    return tables


def write_html(report: RunReport | CampaignReport, path: str | os.PathLike[str]) -> Path:
    """Write the report as one self-contained HTML file (atomically); return its path."""
    from .html import campaign_report_html, run_report_html

    text = run_report_html(report) if isinstance(report, RunReport) else campaign_report_html(report)
    target = Path(path)

    def write(p: Path) -> None:
        p.write_text(text, encoding="utf-8")

    write_atomic(target, write)
    return target

"""The report of one run: :class:`RunReport` and reading a run folder into it.

A **run folder** is one with ``summary.json``, written by ``RunResult.save`` or
``factory run --out`` (docs/results.md). :func:`load_run_folder` reads it and computes
what the report shows: line KPIs, station state shares, throughput over time, lead
times, state intervals, bottleneck shares, availability (MTBF/MTTR), OEE and its
waterfall, and the MSER warm-up suggestion. Times are in seconds, shares fractions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .availability import availability_table
from .bottleneck import bottleneck_shares, state_intervals
from .folder import ReportError, compute, read_file, read_json
from .oee import line_oee, oee_bottleneck, oee_table, oee_waterfall
from .results import recompute_kpis
from .statistics import mser, mser_warmup
from .tables import STATE_COLUMNS, unit_of

__all__ = ["RUN_FILES", "RunReport", "load_run_folder"]

#: The files of a run folder the report reads, besides ``summary.json``.
RUN_FILES = ("stations.csv", "timeseries.parquet", "events.parquet", "parts.parquet")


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


#: What the report reads of timeseries.parquet, events.parquet and parts.parquet.
_SERIES_COLUMNS = ("time_s", "interval_s", "entity", "metric", "value")
_EVENT_KINDS = ("state", "fail", "repair")
_EVENT_COLUMNS = ("time_s", "kind", "entity", "part", "info")
_PART_COLUMNS = ("id", "entered_s", "left_s", "fate")


def _rows_of(key: str, values: tuple[str, ...], columns: tuple[str, ...]) -> Callable[[Path], pd.DataFrame]:
    """A reader of the rows of a Parquet file whose ``key`` is one of ``values``, and of its
    ``columns`` (those it has: a missing one is reported where it is used)."""

    def read(path: Path) -> pd.DataFrame:
        import pyarrow.parquet as pq

        names = pq.read_schema(path).names
        wanted = [c for c in columns if c in names]
        if key not in names:
            return pd.read_parquet(path, columns=wanted)
        return pd.read_parquet(path, columns=wanted, filters=[(key, "in", list(values))])

    return read


def _lead_times(parts: pd.DataFrame, warmup_s: float, until_s: float) -> pd.DataFrame:
    left = pd.to_numeric(parts["left_s"], errors="coerce")
    out = parts[(parts["fate"] == "out") & (left >= warmup_s) & (left <= until_s)]
    table = out[["id", "entered_s", "left_s"]].copy()
    table["lead_time_s"] = table["left_s"] - table["entered_s"]
    return table.reset_index(drop=True)


def _empty_intervals() -> pd.DataFrame:
    return pd.DataFrame(columns=["station", "server", "state", "start_s", "end_s"])


def load_run_folder(folder: Path) -> RunReport:
    """Read the run folder ``folder`` (``summary.json`` and :data:`RUN_FILES`) into a :class:`RunReport`.

    Raises:
        ReportError: a file is missing or garbled, or a table cannot be computed from them.
    """
    summary = read_json(folder / "summary.json")
    for key in ("until_s", "warmup_s", "kpis"):
        if key not in summary:
            raise ReportError(f"{folder / 'summary.json'}: no {key!r} (not a results summary of docs/results.md)")
    for name in RUN_FILES:
        if not (folder / name).is_file():
            raise ReportError(f"{folder / name}: missing (a run folder needs summary.json and {', '.join(RUN_FILES)})")
    until_s, warmup_s = float(summary["until_s"]), float(summary["warmup_s"])

    def read_stations(p: Path) -> pd.DataFrame:
        df = pd.read_csv(p)
        if "station" not in df.columns:
            raise ValueError("no 'station' column")
        df["station"] = df["station"].astype(str)
        return df.set_index("station")

    stations = read_file(folder / "stations.csv", read_stations)
    # only the rows and columns the report reads: a long run's tables need not fit in memory
    timeseries = read_file(folder / "timeseries.parquet", _rows_of("entity", ("line",), _SERIES_COLUMNS))
    events = read_file(folder / "events.parquet", _rows_of("kind", _EVENT_KINDS, _EVENT_COLUMNS))
    parts = read_file(folder / "parts.parquet", _rows_of("fate", ("out",), _PART_COLUMNS))
    kpis = compute(folder, "the KPIs from the result tables", lambda: recompute_kpis(folder))
    notes: list[str] = []

    states = compute(folder, "station states (stations.csv)", lambda: _states_table(stations))
    line = compute(folder, "the line time series (timeseries.parquet)", lambda: _line_series(timeseries))
    warmup = compute(folder, "the warm-up suggestion", lambda: _warmup_table(line, float(summary.get("warmup_s", 0.0))))
    lead = compute(folder, "lead times (parts.parquet)", lambda: _lead_times(parts, warmup_s, until_s))
    has_states = not events.empty and "kind" in events.columns and bool((events["kind"] == "state").any())
    if has_states:
        intervals = compute(
            folder, "state intervals (events.parquet)", lambda: state_intervals(events, until_s, warmup_s)
        )
        shares = compute(folder, "bottleneck shares", lambda: bottleneck_shares(events, until_s, warmup_s))
        avail = compute(folder, "availability", lambda: availability_table(events, stations, until_s, warmup_s))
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
    oee = compute(folder, "OEE", lambda: oee_table(stations))
    station = compute(folder, "the line's bottleneck", lambda: _waterfall_station(stations, oee, shares))
    waterfall = pd.DataFrame(columns=["step", "value", "start", "end"])
    line_figures: dict[str, Any] = {}
    if station:
        line_figures = compute(folder, "line OEE", lambda: dict(line_oee(stations, kpis, station=station)))
        row = oee.loc[[station]].iloc[0]
        waterfall = compute(folder, f"the OEE waterfall of {station}", lambda: oee_waterfall(row))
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

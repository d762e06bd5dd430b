"""Every KPI of summary.json, from the tables of a results folder.

``factory.run`` computes the KPIs of a run (``RunResult.kpis``, summary.json ``kpis``)
with :func:`run_kpis` over a :class:`RunTables`: the tables ``RunResult.save`` writes
and the few facts about the run that summary.json carries and no table holds (the
window, the product's unit, the ``[economics]`` table, the counters of the live
features). :func:`read_run_tables` reads the same from a results folder, so
:func:`recompute_kpis` gives every KPI of summary.json again from the folder alone —
one implementation, the same values (docs/results.md, *Recomputing the KPIs*).

================================  =================================================
KPIs                              from
================================  =================================================
line (throughput, counts, lead    parts.parquet; ``wip_*`` from the line rows of
times, ``wip_*``)                 timeseries.parquet (the time-weighted count)
``messages_*``                    messages.parquet
``faults_*``                      faults.csv
quality (``dpmo``, ...)           parts.parquet
``orders_*``, ``order_to_ship_*``  orders.csv and parts.parquet
``line_capacity_per_hour``,       capacity.csv
``bottleneck``
``<unit>s_per_hour``              summary.json ``model.unit``
``down_minutes``, ``line_oee``    stations.csv
economics (``roi_percent``, ...)  summary.json ``economics`` and the KPIs above
``urpp_*``                        urpp.parquet
``injections_applied``            injections.jsonl
the other live and agent KPIs     summary.json ``live``
================================  =================================================
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from .economics import economics_kpis
from .kpis import (
    MESSAGE_COLUMNS,
    STATION_COLUMNS,
    MessageWindow,
    capacity_kpis,
    down_minutes,
    fault_kpis,
    line_kpis,
    line_wip,
    message_kpis,
)
from .oee import line_oee
from .orders import order_kpis, quality_kpis
from .urpp import urpp_kpis

__all__ = [
    "READ_COLUMNS",
    "ResultsError",
    "RunTables",
    "live_kpis",
    "read_line_rows",
    "read_message_window",
    "read_run_tables",
    "recompute_kpis",
    "run_kpis",
]

#: The columns the KPIs read, by file of a results folder (a table without one of them
#: cannot be recomputed; orders.csv and capacity.csv only when they have rows).
READ_COLUMNS: dict[str, tuple[str, ...]] = {
    "parts.parquet": ("entered_s", "left_s", "fate", "order", "defects", "defects_made", "opportunities"),
    "timeseries.parquet": ("time_s", "interval_s", "entity", "metric", "value"),
    "stations.csv": STATION_COLUMNS,
    "messages.parquet": MESSAGE_COLUMNS,
    "faults.csv": ("start_s", "detected_s"),
    "orders.csv": ("order_id", "placed_s", "due_s"),
    "capacity.csv": ("station", "time_per_unit_s", "capacity_per_hour"),
    "urpp.parquet": ("record", "time_s", "latency_s", "outcome"),
}

#: The tables that are empty (no rows, no columns) in runs without orders or capacity rows.
_MAY_BE_EMPTY = ("orders.csv", "capacity.csv")

#: What summary.json must carry besides the KPIs (``model.unit`` too).
_SUMMARY_KEYS = ("until_s", "warmup_s", "model", "economics", "live")


class ResultsError(ValueError):
    """A results folder whose KPIs cannot be recomputed; the message is one line naming the file."""


@dataclass
class RunTables:
    """What the KPIs of a run are computed from (docs/results.md for every table).

    Attributes:
        until_s, warmup_s: the observation window ``[warmup_s, until_s)``, s.
        parts, timeseries, stations, messages, faults, orders, capacity: the tables of
            parts.parquet, timeseries.parquet, stations.csv (indexed by ``station``),
            messages.parquet, faults.csv, orders.csv and capacity.csv. ``timeseries`` may
            hold only its ``line`` rows (:func:`read_line_rows`; the KPIs read no other) and
            ``messages`` be its :class:`~factory.reports.kpis.MessageWindow` over the window
            (:func:`read_message_window`), which read the files a row group at a time.
        urpp: the URPP's table (urpp.parquet), None without a ``[urpp]``.
        unit: the product's unit (``pager``), None without a ``[product]``.
        economics: the ``[economics]`` table's fields, None without one.
        live: counters of the live features and agents that no table holds (summary.json
            ``live``: ``injections_malformed``, ``injections_target_refused``,
            ``injections_refused``, ``agents``, ``agents_lost``, ``agent_window_s``,
            ``agent_windows``, ``agent_requests``; each only where it applies).
        journal: the lines of injections.jsonl (a header, then one fault per line), None
            without live injection or a replay.
    """

    until_s: float
    warmup_s: float
    parts: pd.DataFrame
    timeseries: pd.DataFrame
    stations: pd.DataFrame
    messages: pd.DataFrame | MessageWindow
    faults: pd.DataFrame
    orders: pd.DataFrame
    capacity: pd.DataFrame
    urpp: pd.DataFrame | None = None
    unit: str | None = None
    economics: Mapping[str, Any] | None = None
    live: Mapping[str, Any] = field(default_factory=dict)
    journal: Sequence[str] | None = None


def live_kpis(live: Mapping[str, Any], journal: Sequence[str] | None) -> dict[str, Any]:
    """The KPIs of the live features: ``injections_applied`` (the faults of the journal, the
    lines after its header), then the counters of ``live`` as they are."""
    out: dict[str, Any] = {}
    if journal:
        out["injections_applied"] = sum(1 for line in journal[1:] if line.strip())
    out.update(live)
    return out


def run_kpis(tables: RunTables) -> dict[str, Any]:
    """Every KPI of summary.json (docs/results.md), in its order, from ``tables``."""
    t = tables
    span = t.until_s - t.warmup_s
    wip_mean, wip_start, wip_end = line_wip(t.timeseries, t.warmup_s, t.until_s)
    kpis = line_kpis(
        t.parts, warmup_s=t.warmup_s, until_s=t.until_s, wip_mean=wip_mean, wip_start=wip_start, wip_end=wip_end
    )
    kpis.update(message_kpis(t.messages, t.warmup_s, t.until_s))
    kpis.update(fault_kpis(t.faults, t.warmup_s, t.until_s))
    kpis.update(quality_kpis(t.parts, t.warmup_s, t.until_s))
    if not t.orders.empty:
        kpis.update(order_kpis(t.orders, t.parts, t.warmup_s, t.until_s))
    kpis.update(capacity_kpis(t.capacity))
    if t.unit is not None:
        kpis[f"{t.unit}s_per_hour"] = kpis["throughput_per_hour"]
    kpis["down_minutes"] = down_minutes(t.stations, span)
    equipment = "servers" in t.stations and bool((t.stations["servers"] > 0).any())
    kpis["line_oee"] = line_oee(t.stations)["oee"] if equipment else math.nan
    if t.economics is not None:
        kpis.update(economics_kpis(t.economics, kpis, span))
    if t.urpp is not None:
        kpis.update(urpp_kpis(t.urpp, t.warmup_s))
    kpis.update(live_kpis(t.live, t.journal))
    return kpis


# ---------------------------------------------------------------------------- reading a folder


def _read(path: Path, reader: Callable[[Path], pd.DataFrame], optional: bool = False) -> pd.DataFrame | None:
    if not path.is_file():
        if optional:
            return None
        raise ResultsError(f"{path}: missing (the KPIs are computed from it; docs/results.md)")
    try:
        table = reader(path)
    except pd.errors.EmptyDataError:
        if path.name not in _MAY_BE_EMPTY:
            raise ResultsError(
                f"{path}: empty (expected a table with the columns {', '.join(READ_COLUMNS[path.name])})"
            ) from None
        return pd.DataFrame()
    except Exception as exc:  # any unreadable file is one line naming it
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ResultsError(f"{path}: cannot be read ({first})") from None
    needed = READ_COLUMNS.get(path.name, ())
    columns = set(table.columns) | ({table.index.name} if table.index.name else set())
    missing = [c for c in needed if c not in columns]
    if missing and not (table.empty and path.name in _MAY_BE_EMPTY):
        raise ResultsError(f"{path}: no column {missing[0]!r} (the KPIs read {', '.join(needed)})")
    return table


#: The columns of messages.parquet the message KPIs read.
_WINDOW_COLUMNS = ("type", "sent_s", "status", "latency_s")
#: Rows of a Parquet file read at a time.
_BATCH_ROWS = 1 << 16


def read_line_rows(path: str | os.PathLike[str]) -> pd.DataFrame:
    """The ``line`` rows of a timeseries.parquet (the columns the KPIs read), in file order."""
    import pyarrow.parquet as pq

    names = pq.read_schema(path).names
    columns = [c for c in READ_COLUMNS["timeseries.parquet"] if c in names]  # a missing one: see _read
    if "entity" not in names:
        return pd.read_parquet(path, columns=columns)
    return pd.read_parquet(path, columns=columns, filters=[("entity", "==", "line")])


def read_message_window(path: str | os.PathLike[str], warmup_s: float, until_s: float) -> MessageWindow:
    """The :class:`~factory.reports.kpis.MessageWindow` of a messages.parquet, read a batch
    of rows at a time (what the message KPIs need, not the table)."""
    import pyarrow.parquet as pq

    window = MessageWindow(warmup_s, until_s)
    source = pq.ParquetFile(path)
    missing = [c for c in MESSAGE_COLUMNS if c not in source.schema_arrow.names]
    if missing:
        raise ValueError(f"no column {missing[0]!r}")
    for batch in source.iter_batches(batch_size=_BATCH_ROWS, columns=list(_WINDOW_COLUMNS)):
        window.add(batch.to_pandas())
    return window


def _csv(dtypes: Mapping[str, type], index: str | None = None) -> Callable[[Path], pd.DataFrame]:
    def read(path: Path) -> pd.DataFrame:
        table = pd.read_csv(path, dtype=dict(dtypes))
        if index is not None:
            if index not in table.columns:
                raise ValueError(f"no {index!r} column")
            table = table.set_index(index)
        return table

    return read


def _summary(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ResultsError(f"{path}: missing (not a results folder of docs/results.md)")
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsError(f"{path}: cannot be read ({str(exc).splitlines()[0]})") from None
    if not isinstance(summary, dict):
        raise ResultsError(f"{path}: not a results summary (expected a JSON object)")
    for key in _SUMMARY_KEYS:
        if key not in summary:
            raise ResultsError(
                f"{path}: no {key!r} (results schema {summary.get('results_schema', '?')}: "
                "written before the KPIs could be recomputed from the folder)"
            )
    model = summary["model"]
    if not isinstance(model, dict) or "unit" not in model:
        raise ResultsError(f"{path}: no 'model.unit' (the product's unit, null without a [product])")
    return summary


def read_run_tables(results_dir: str | os.PathLike[str]) -> RunTables:
    """The tables and run facts of a run's results folder (the files ``RunResult.save`` wrote).

    Raises:
        ResultsError: a file is missing, unreadable or lacks a column the KPIs read
            (:data:`READ_COLUMNS`), or summary.json lacks a run fact (one line naming it).
    """
    folder = Path(results_dir)
    summary = _summary(folder / "summary.json")
    strings = {c: str for c in ("station", "kind", "order_id", "fault", "target", "detected_by")}

    def table(name: str, reader: Callable[[Path], pd.DataFrame]) -> pd.DataFrame:
        read = _read(folder / name, reader)
        assert read is not None
        return read

    journal_path = folder / "injections.jsonl"
    journal = None
    if journal_path.is_file():
        try:
            journal = journal_path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise ResultsError(f"{journal_path}: cannot be read ({exc})") from None
    live = summary["live"]
    economics = summary["economics"]
    if not isinstance(live, dict) or not (economics is None or isinstance(economics, dict)):
        raise ResultsError(f"{folder / 'summary.json'}: 'live' and 'economics' must be JSON objects (or null)")
    unit = summary["model"]["unit"]
    return RunTables(
        until_s=float(summary["until_s"]),
        warmup_s=float(summary["warmup_s"]),
        parts=table("parts.parquet", pd.read_parquet),
        timeseries=table("timeseries.parquet", read_line_rows),
        stations=table("stations.csv", _csv(strings, index="station")),
        messages=_read_window(folder / "messages.parquet", float(summary["warmup_s"]), float(summary["until_s"])),
        faults=table("faults.csv", _csv(strings)),
        orders=table("orders.csv", _csv(strings)),
        capacity=table("capacity.csv", _csv(strings)),
        urpp=_read(folder / "urpp.parquet", pd.read_parquet, optional=True),
        unit=None if unit is None else str(unit),
        economics=economics,
        live=live,
        journal=journal,
    )


def _read_window(path: Path, warmup_s: float, until_s: float) -> MessageWindow:
    if not path.is_file():
        raise ResultsError(f"{path}: missing (the KPIs are computed from it; docs/results.md)")
    try:
        return read_message_window(path, warmup_s, until_s)
    except Exception as exc:  # any unreadable file is one line naming it
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if first.startswith("no column"):
            raise ResultsError(f"{path}: {first} (the KPIs read {', '.join(MESSAGE_COLUMNS)})") from None
        raise ResultsError(f"{path}: cannot be read ({first})") from None


def recompute_kpis(results_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Every KPI of summary.json, recomputed from the run's results folder alone
    (:func:`read_run_tables`, then :func:`run_kpis`; NaN where summary.json has null).

    Raises:
        ResultsError: the folder lacks something the KPIs need (one line naming the file).
    """
    tables = read_run_tables(results_dir)
    try:
        return run_kpis(tables)
    except (KeyError, ValueError, TypeError) as exc:
        raise ResultsError(f"{Path(results_dir)}: the KPIs cannot be recomputed ({exc})") from None

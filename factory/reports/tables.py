"""Tables of a report as terminal text and CSV files (units in the headers).

Column names carry their unit (``_s`` seconds, ``_per_hour`` per hour, ``_minutes``,
``_percent``, ``_years``); shares of time (0..1) are shown in percent.
"""

from __future__ import annotations

import functools
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .kpis import STATES
from .oee import SIX_BIG_LOSSES

__all__ = [
    "MAX_TEXT_ROWS",
    "STATES",
    "STATE_COLUMNS",
    "format_tables",
    "is_share",
    "label",
    "unit_of",
    "write_atomic",
    "write_csv",
]


#: stations.csv column holding the share of each state.
STATE_COLUMNS: Mapping[str, str] = {
    "productive": "utilization",
    "setup": "setup_share",
    "starved": "starved_share",
    "blocked": "blocked_share",
    "down-waiting-repair": "down_waiting_share",
    "down-in-repair": "down_repair_share",
    "scheduled-down": "scheduled_down_share",
    "off-shift": "off_shift_share",
}


def unit_of(name: str) -> str:
    """The unit of a column, from its name (``""`` for counts without a unit and fractions).

    >>> unit_of("lead_time_mean_s"), unit_of("throughput_per_hour"), unit_of("roi_percent")
    ('s', '1/h', '%')
    >>> unit_of("down_minutes"), unit_of("payback_years"), unit_of("wip_mean")
    ('min', 'years', 'parts')
    """
    if name.endswith("_per_hour"):
        return "1/h"
    if name.endswith("_s") or name in ("start_s", "end_s"):
        return "s"
    if name.endswith("_minutes"):
        return "min"
    if name.endswith("_percent"):
        return "%"
    if name.endswith("_years"):
        return "years"
    if name.startswith(("wip", "parts_")):
        return "parts"
    return ""


def is_share(name: str) -> bool:
    """Whether a column holds a fraction of time (0..1), shown as a percentage.

    >>> is_share("starved"), is_share("down_share"), is_share("oee"), is_share("npv")
    (True, True, True, False)
    """
    return (
        name in STATES
        or name.endswith("_share")
        or name
        in (
            "utilization",
            "availability",
            "performance",
            "quality",
            "oee",
            *SIX_BIG_LOSSES,
            "mission_share",
        )
    )


def label(name: str) -> str:
    """A column header with its unit: ``"lead_time_mean_s [s]"``, shares ``"[%]"``.

    >>> label("lead_time_mean_s"), label("oee"), label("point")
    ('lead_time_mean_s [s]', 'oee [%]', 'point')
    """
    unit = "%" if is_share(name) else unit_of(name)
    return f"{name} [{unit}]" if unit else name


def _fmt(value: Any, percent: bool = False) -> str:
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return str(value)
    if isinstance(value, float | np.floating):
        if math.isnan(value):
            return "-"
        return f"{100.0 * value:.1f}" if percent else f"{value:.6g}"
    if value is None or value is pd.NA:
        return "-"
    return str(value)


#: Rows of a table printed by :func:`format_tables` (all of them go to the CSV files).
MAX_TEXT_ROWS = 60


def format_tables(tables: Mapping[str, pd.DataFrame], max_rows: int = MAX_TEXT_ROWS) -> str:
    """Terminal text of named tables: a title line per table, then its rows (units in headers,
    shares in percent); tables longer than ``max_rows`` are cut, with a line saying so."""
    parts: list[str] = []
    for name, table in tables.items():
        parts.append(f"== {name} ==")
        if table.empty:
            parts.append("(empty)")
        else:
            shown = table.head(max_rows)
            formatters = {label(str(c)): functools.partial(_fmt, percent=is_share(str(c))) for c in shown.columns}
            shown = shown.rename(columns={c: label(str(c)) for c in shown.columns})
            parts.append(shown.to_string(index=False, formatters=formatters))
            if len(table) > max_rows:
                parts.append(f"... {len(table) - max_rows} more rows (all of them with --csv)")
        parts.append("")
    return "\n".join(parts)


def write_atomic(target: Path, writer: Callable[[Path], None]) -> None:
    """Write ``target`` through ``writer(temporary path)`` and rename it into place."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        writer(tmp_path)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp_path, 0o666 & ~mask)
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _table_to_csv(table: pd.DataFrame, path: Path) -> None:
    table.to_csv(path, index=False, float_format="%.10g")


def write_csv(tables: Mapping[str, pd.DataFrame], out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write each table to ``out_dir/<name>.csv`` (atomically); return the paths."""
    out = Path(out_dir)
    paths = []
    for name, table in tables.items():
        path = out / f"{name}.csv"
        write_atomic(path, functools.partial(_table_to_csv, table))
        paths.append(path)
    return paths

"""Tables of a report as terminal text and CSV files (units in the headers).

Column names carry their unit (``_s`` seconds, ``_per_hour`` per hour, ``_minutes``,
``_percent``, ``_years``); shares of time (0..1) are shown in percent. The terminal text
rounds for reading (:mod:`factory.reports.display`: float residue shown as 0); the CSV
files keep every value exact.
"""

from __future__ import annotations

import functools
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

import pandas as pd

from .display import display_frame, is_share, unit_of
from .kpis import STATES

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


def label(name: str) -> str:
    """A column header with its unit: ``"lead_time_mean_s [s]"``, shares ``"[%]"``.

    >>> label("lead_time_mean_s"), label("oee"), label("point")
    ('lead_time_mean_s [s]', 'oee [%]', 'point')
    """
    unit = "%" if is_share(name) else unit_of(name)
    return f"{name} [{unit}]" if unit else name


#: Rows of a table printed by :func:`format_tables` (all of them go to the CSV files).
MAX_TEXT_ROWS = 60


def format_tables(tables: Mapping[str, pd.DataFrame], max_rows: int = MAX_TEXT_ROWS) -> str:
    """Terminal text of named tables: a title line per table, then its rows (units in headers,
    shares in percent, numbers rounded for reading by :func:`~factory.reports.display.display_frame`);
    tables longer than ``max_rows`` are cut, with a line saying so."""
    parts: list[str] = []
    for name, table in tables.items():
        parts.append(f"== {name} ==")
        if table.empty:
            parts.append("(empty)")
        else:
            shown = display_frame(table.head(max_rows))
            shown = shown.rename(columns={c: label(str(c)) for c in shown.columns})
            parts.append(shown.to_string(index=False))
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
    table.to_csv(path, index=False)  # every float as it is (shortest repr that reads back exactly)


def write_csv(tables: Mapping[str, pd.DataFrame], out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write each table to ``out_dir/<name>.csv`` (atomically, values exact, not rounded); return the paths."""
    out = Path(out_dir)
    paths = []
    for name, table in tables.items():
        path = out / f"{name}.csv"
        write_atomic(path, functools.partial(_table_to_csv, table))
        paths.append(path)
    return paths

""":class:`RunResult`: the results of one run, its tables read when asked for, and saving them.

The large tables were streamed to Parquet files while the run went (:mod:`factory.store`);
the result reads each the first time it is asked for and keeps it. See docs/results.md.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .atomic import write_text_atomic, write_with
from .faults.injector import FAULT_COLUMNS
from .store import STREAMED_FILES, TABLE_DTYPES, RunFolder

__all__ = ["RESULTS_SCHEMA_VERSION", "RunResult"]

#: Version of the layout of saved results (docs/results.md); 2: provenance.inputs and inputs_sha256.
RESULTS_SCHEMA_VERSION = 2


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):  # numpy scalars
        return _json_safe(value.item())
    return value


@dataclass
class RunResult:
    """The results of one run (see docs/results.md for every field and file).

    The large tables — :attr:`parts`, :attr:`events`, :attr:`components`, :attr:`messages`
    and :attr:`timeseries` — were streamed to Parquet files while the run went; each is
    read (and kept) the first time it is asked for. The files are in a temporary folder
    until :meth:`save` (then in the results folder), which lives until :meth:`close`, the
    end of a ``with`` block (``with factory.run(...) as res:``) or the result's garbage
    collection; a table not yet read cannot be read afterwards.
    """

    scenario: str
    scenario_path: str
    scenario_sha256: str
    seed: int
    until_s: float
    warmup_s: float
    kpis: dict[str, Any]
    stations: pd.DataFrame
    events_processed: int
    events_logged: int
    wall_s: float
    event_level: str
    orders: pd.DataFrame = field(default_factory=pd.DataFrame)
    capacity: pd.DataFrame = field(default_factory=pd.DataFrame)
    model: dict[str, Any] = field(default_factory=dict)
    mes_path: str | None = None
    computers: pd.DataFrame = field(default_factory=pd.DataFrame)
    feeders: pd.DataFrame = field(default_factory=pd.DataFrame)
    faults: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=list(FAULT_COLUMNS)))
    injections: list[str] = field(default_factory=list)
    urpp: pd.DataFrame | None = None
    economics: dict[str, Any] | None = None
    live: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    #: Per message type, over the window: summary.json ``messages_by_type`` (``message_summary``).
    messages_by_type: pd.DataFrame = field(default_factory=pd.DataFrame)
    _digest: str = ""
    _folder: RunFolder | None = field(default=None, repr=False)
    _tables: dict[str, pd.DataFrame] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        # the run's MES database is a temporary file until save() puts it into a results
        # folder; a result never saved takes it with it when it is garbage collected
        if self.mes_path is not None and Path(self.mes_path).parent == Path(tempfile.gettempdir()):
            weakref.finalize(self, _remove_quietly, self.mes_path)

    # -- the streamed tables, read when asked for ------------------------------
    def _table(self, name: str) -> pd.DataFrame:
        table = self._tables.get(name)
        if table is None:
            if self._folder is None:
                table = pd.DataFrame({c: pd.Series([], dtype=d) for c, d in TABLE_DTYPES[name].items()})
            else:
                table = self._folder.read(f"{name}.parquet")
            self._tables[name] = table
        return table

    @property
    def parts(self) -> pd.DataFrame:
        """parts.parquet (read when first asked for)."""
        return self._table("parts")

    @parts.setter
    def parts(self, value: pd.DataFrame) -> None:
        self._tables["parts"] = value

    @property
    def events(self) -> pd.DataFrame:
        """events.parquet (read when first asked for)."""
        return self._table("events")

    @events.setter
    def events(self, value: pd.DataFrame) -> None:
        self._tables["events"] = value

    @property
    def components(self) -> pd.DataFrame:
        """components.parquet (read when first asked for)."""
        return self._table("components")

    @components.setter
    def components(self, value: pd.DataFrame) -> None:
        self._tables["components"] = value

    @property
    def messages(self) -> pd.DataFrame:
        """messages.parquet (read when first asked for)."""
        return self._table("messages")

    @messages.setter
    def messages(self, value: pd.DataFrame) -> None:
        self._tables["messages"] = value

    @property
    def timeseries(self) -> pd.DataFrame:
        """timeseries.parquet (read when first asked for)."""
        return self._table("timeseries")

    @timeseries.setter
    def timeseries(self, value: pd.DataFrame) -> None:
        self._tables["timeseries"] = value

    def timeseries_of(self, entity: str) -> pd.DataFrame:
        """The rows of the time series of ``entity`` (``line``, ``orders``, a station path),
        without reading the rest of it."""
        if "timeseries" in self._tables or self._folder is None:
            ts = self.timeseries
            return ts[ts["entity"] == entity].reset_index(drop=True)
        return self._folder.read("timeseries.parquet", filters=[("entity", "==", entity)])

    def rows(self, name: str) -> int:
        """The number of rows of streamed table ``name`` (``parts``, ``events``, ``components``,
        ``messages``, ``timeseries``), without reading it."""
        if name in self._tables or self._folder is None:
            return len(self._table(name))
        return self._folder.rows(f"{name}.parquet")

    def close(self) -> None:
        """Remove the temporary folder of the streamed tables (not a folder :meth:`save`
        wrote); the tables already read stay readable, the others raise ValueError."""
        if self._folder is not None:
            self._folder.close()

    def __enter__(self) -> RunResult:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def digest(self) -> str:
        """Hex sha256 of the canonical event log of the whole run (from t = 0)."""
        return self._digest

    def summary(self) -> dict[str, Any]:
        """The content of summary.json (JSON-safe: NaN becomes null)."""
        return _json_safe(
            {
                "results_schema": RESULTS_SCHEMA_VERSION,
                "scenario": self.scenario,
                "scenario_path": self.scenario_path,
                "scenario_sha256": self.scenario_sha256,
                "seed": self.seed,
                "until_s": self.until_s,
                "warmup_s": self.warmup_s,
                "digest": self._digest,
                "kpis": self.kpis,
                "model": self.model,
                "economics": self.economics,
                "live": self.live,
                "events_processed": self.events_processed,
                "events_logged": self.events_logged,
                "events_kept": self.event_level,
                "wall_s": self.wall_s,
                "messages_by_type": self.messages_by_type.reset_index().to_dict(orient="records"),
                "provenance": self.provenance,
            }
        )

    def save(self, out_dir: str | os.PathLike[str]) -> Path:
        """Write summary.json, stations.csv, timeseries.parquet, events.parquet,
        parts.parquet, components.parquet, messages.parquet, computers.csv,
        feeders.csv, faults.csv, orders.csv, capacity.csv (and mes.sqlite with an
        MES, urpp.parquet with a URPP, and injections.jsonl after live injection or
        a replay) into ``out_dir``. Each file is written atomically and summary.json
        last, so a folder with summary.json is complete. Numbers are written exactly
        (floats as their shortest round-trip text), so
        :func:`factory.reports.recompute_kpis` gives every KPI again from the folder."""
        if self._folder is not None and self._folder.closed:
            raise ValueError("the run's results are closed (RunResult.close()): nothing to save")
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_with(out / "stations.csv", lambda p: self.stations.to_csv(p))
        if self._folder is not None:  # the streamed tables, as they were written (a hard link where it can)
            self._folder.export(out, STREAMED_FILES)
        else:
            for name in TABLE_DTYPES:
                write_with(out / f"{name}.parquet", _parquet_writer(self._table(name)))
        write_with(out / "orders.csv", lambda p: self.orders.to_csv(p, index=False))
        write_with(out / "capacity.csv", lambda p: self.capacity.to_csv(p, index=False))
        if self.urpp is not None:
            urpp = self.urpp
            write_with(out / "urpp.parquet", lambda p: urpp.to_parquet(p, index=False))
        if self.mes_path is not None:
            src = self.mes_path
            write_with(out / "mes.sqlite", lambda p: _copy(src, p))
            if src != str(out / "mes.sqlite") and Path(src).parent == Path(tempfile.gettempdir()):
                os.unlink(src)
            self.mes_path = str(out / "mes.sqlite")
        write_with(out / "computers.csv", lambda p: self.computers.to_csv(p, index=False))
        write_with(out / "feeders.csv", lambda p: self.feeders.to_csv(p, index=False))
        write_with(out / "faults.csv", lambda p: self.faults.to_csv(p, index=False))
        if self.injections:
            text = "\n".join(self.injections) + "\n"
            write_text_atomic(out / "injections.jsonl", text)
        write_text_atomic(out / "summary.json", json.dumps(self.summary(), indent=2, sort_keys=False) + "\n")
        if self._folder is not None and self._folder.owned:
            # the tables not read yet are read from the saved folder from now on
            self._folder.close()
            self._folder = RunFolder(out, owned=False)
        return out


def _parquet_writer(table: pd.DataFrame) -> Callable[[Path], None]:
    return lambda p: table.to_parquet(p, index=False)


def _remove_quietly(path: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)


def _copy(src: str, dst: Path) -> None:
    shutil.copyfile(src, dst)

"""The streamed tables of a run: Parquet row groups written as the run goes, read back lazily.

A run hands the rows of its large tables — parts, components, kept events, messages
and the time series — to :class:`ParquetSink` writers (the recorder's and the bus's
sinks, :class:`factory.sim.recorder.RecordSinks`) every
:data:`~factory.sim.recorder.FLUSH_ROWS` rows, so it holds a bounded number of rows
whatever its horizon. The files go into a :class:`RunFolder`: a temporary folder
until ``RunResult.save`` copies them into a results folder (a hard link where it can),
removed when the result is closed or garbage collected.

The files have the columns and types of docs/results.md; :data:`TABLE_DTYPES` holds
them (the pandas types a reader gets back).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import weakref
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .atomic import write_with

__all__ = ["STREAMED_FILES", "TABLE_DTYPES", "ParquetSink", "RunFolder", "StateRowSink", "concat_parquet"]

_F, _I, _S = "float64", "int64", "str"

#: The columns of every streamed table and their pandas types, by table name.
TABLE_DTYPES: dict[str, dict[str, str]] = {
    "parts": {
        "id": _I,
        "type": _S,
        "origin": _S,
        "entered_s": _F,
        "left_s": _F,
        "fate": _S,
        "where": _S,
        "order": _S,
        "defects": _I,
        "defects_made": _I,
        "opportunities": _I,
    },
    "components": {
        "time_s": _F,
        "part_number": _S,
        "lot": _S,
        "qty": _I,
        "defects": _I,
        "fate": _S,
        "into": _I,
        "where": _S,
    },
    "events": {"time_s": _F, "kind": _S, "entity": _S, "part": _I, "info": _S},
    "messages": {
        "seq": _I,
        "msg_id": _I,
        "attempt": _I,
        "source": _S,
        "dest": _S,
        "type": _S,
        "size_bytes": _I,
        "sent_s": _F,
        "delivered_s": _F,
        "latency_s": _F,
        "status": _S,
        "link": _S,
    },
    "timeseries": {"time_s": _F, "interval_s": _F, "entity": _S, "metric": _S, "value": _F, "state": "string"},
}

#: The streamed files of a results folder (the others are small and written by ``save``).
STREAMED_FILES = tuple(f"{name}.parquet" for name in TABLE_DTYPES)


def schema_of(table: str) -> pa.Schema:
    """The Arrow schema (with pandas metadata, as ``DataFrame.to_parquet`` writes it) of ``table``."""
    empty = pd.DataFrame({c: pd.Series([], dtype=d) for c, d in TABLE_DTYPES[table].items()})
    return pa.Schema.from_pandas(empty, preserve_index=False)


class ParquetSink:
    """Writes the rows it is given as row groups of one Parquet file (a ``RowSink``).

    Args:
        path: the file (written as the rows come; complete after :meth:`close`).
        table: its table name in :data:`TABLE_DTYPES`.
    """

    def __init__(self, path: Path, table: str) -> None:
        self.path = path
        self.schema = schema_of(table)
        self.rows = 0
        self._writer: pq.ParquetWriter | None = pq.ParquetWriter(path, self.schema)

    def write(self, columns: dict[str, list[Any]]) -> None:
        """Append ``columns`` (every column of the table, the same length) as one row group."""
        if self._writer is None:
            raise ValueError(f"{self.path}: already closed")
        self._writer.write_table(pa.Table.from_pydict(columns, schema=self.schema))
        self.rows += len(next(iter(columns.values()), ()))

    def close(self) -> None:
        """Finish the file (an empty table with its columns if no row came)."""
        if self._writer is not None:
            if self.rows == 0:
                self._writer.write_table(self.schema.empty_table())
            self._writer.close()
            self._writer = None


class StateRowSink:
    """The time series' ``state`` rows (docs/results.md) from the ``state`` events it is given."""

    def __init__(self, sink: ParquetSink) -> None:
        self.sink = sink

    def write(self, columns: dict[str, list[Any]]) -> None:
        n = len(columns["time_s"])
        nan = [float("nan")] * n
        self.sink.write(
            {
                "time_s": columns["time_s"],
                "interval_s": nan,
                "entity": columns["entity"],
                "metric": ["state"] * n,
                "value": nan,
                "state": columns["info"],
            }
        )


def concat_parquet(out: Path, table: str, parts: list[Path | pd.DataFrame]) -> None:
    """Write ``out``: the rows of ``parts`` (Parquet files of ``table``, read a row group at a
    time, or DataFrames), in order."""
    schema = schema_of(table)
    with pq.ParquetWriter(out, schema) as writer:
        wrote = False
        for part in parts:
            if isinstance(part, pd.DataFrame):
                if len(part):
                    writer.write_table(pa.Table.from_pandas(part, schema=schema, preserve_index=False))
                    wrote = True
                continue
            src = pq.ParquetFile(part)
            for i in range(src.num_row_groups):
                group = src.read_row_group(i)
                if group.num_rows:
                    writer.write_table(group.cast(schema))
                    wrote = True
        if not wrote:
            writer.write_table(schema.empty_table())


def _link_or_copy(src: Path, dst: Path) -> None:
    dst.unlink(missing_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copyfile(src, dst)


class RunFolder:
    """Where a run's streamed files are: a temporary folder it owns (removed by :meth:`close`
    or when the object is garbage collected), or a results folder it does not own.

    >>> folder = RunFolder.temporary()
    >>> folder.path.is_dir(), folder.owned
    (True, True)
    >>> folder.close(); folder.path.exists()
    False
    """

    def __init__(self, path: Path, owned: bool) -> None:
        self.path = path
        self.owned = owned
        self.closed = False
        self._finalizer = weakref.finalize(self, shutil.rmtree, str(path), True) if owned else None

    @classmethod
    def temporary(cls) -> RunFolder:
        """A new temporary folder (``factory-run-*`` in the system's temporary folder)."""
        return cls(Path(tempfile.mkdtemp(prefix="factory-run-")), owned=True)

    def file(self, name: str) -> Path:
        """The path of file ``name`` in the folder (ValueError once closed)."""
        if self.closed:
            raise ValueError("the run's results are closed (RunResult.close()); save() them to keep them")
        return self.path / name

    def export(self, out: Path, names: Iterator[str] | tuple[str, ...]) -> None:
        """Put the files ``names`` into ``out``, each atomically (a hard link where it can)."""
        for name in names:
            src = self.file(name)
            if src.resolve() == (out / name).resolve():
                continue
            write_with(out / name, lambda p, src=src: _link_or_copy(src, p))  # type: ignore[misc]

    def close(self) -> None:
        """Remove the folder if it is a temporary one; its files cannot be read afterwards."""
        self.closed = True
        if self._finalizer is not None:
            self._finalizer()

    def rows(self, name: str) -> int:
        """The rows of Parquet file ``name`` (from its footer)."""
        return int(pq.ParquetFile(self.file(name)).metadata.num_rows)

    def read(self, name: str, **kwargs: Any) -> pd.DataFrame:
        """``pandas.read_parquet`` of file ``name``."""
        return pd.read_parquet(self.file(name), **kwargs)

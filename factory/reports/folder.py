"""Reading the files of a results folder: every problem is one :class:`ReportError` line.

A missing file, a garbled one (not Parquet, not JSON, a column missing) or a table
the report cannot compute from them becomes a :class:`ReportError` whose message is
one line naming the file or folder; ``factory report`` prints it and exits with 2.

>>> from pathlib import Path
>>> read_file(Path("no-such-folder/summary.json"), Path.read_text)
Traceback (most recent call last):
...
factory.reports.folder.ReportError: no-such-folder/summary.json: missing
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["ReportError", "compute", "read_file", "read_json"]

T = TypeVar("T")


class ReportError(Exception):
    """A results folder that cannot be reported on; the message is one line naming the file."""


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def read_file(path: Path, reader: Callable[[Path], T], what: str = "") -> T:
    """``reader(path)``; a missing or garbled file raises :class:`ReportError` naming it."""
    if not path.is_file():
        raise ReportError(f"{path}: missing{what}")
    try:
        return reader(path)
    except ReportError:
        raise
    except Exception as exc:  # a garbled file: name it, in one line
        raise ReportError(f"{path}: cannot read it ({_one_line(exc)})") from exc


def compute(folder: Path, what: str, fn: Callable[[], T]) -> T:
    """``fn()``; any failure raises :class:`ReportError` saying what of ``folder`` could not be computed."""
    try:
        return fn()
    except ReportError:
        raise
    except Exception as exc:
        raise ReportError(f"{folder}: cannot compute {what} ({_one_line(exc)})") from exc


def read_json(path: Path) -> dict[str, Any]:
    """A JSON object file (``summary.json``, ``campaign.json``)."""

    def load(p: Path) -> dict[str, Any]:
        with open(p, encoding="utf-8") as fh:
            data = json.load(fh)
        if not isinstance(data, dict):
            raise ValueError("expected a JSON object")
        return data

    return read_file(path, load)

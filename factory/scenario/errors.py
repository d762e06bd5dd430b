"""Scenario errors: one line naming the file, the line, the field and what is wrong."""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["Key", "Problem", "ScenarioError", "format_path"]

#: A key path inside a document or a table: ``("failures", 0, "ttf")``.
Key = tuple[str | int, ...]


@dataclass(frozen=True)
class Problem:
    """What a check across tables found: a problem at ``key`` inside node (``section``,
    ``index``), or at ``key`` of the document (``section`` None)."""

    section: str | None
    index: int | None
    key: Key
    message: str


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def format_path(path: tuple[str | int, ...]) -> str:
    """``("stations", 0, "failures", "ttf")`` -> ``stations[0].failures.ttf``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            key = part if _BARE_KEY.match(part) else '"' + part.replace('"', '\\"') + '"'
            out += ("." if out else "") + key
    return out


class ScenarioError(Exception):
    """An invalid scenario (or campaign, or command-line value).

    ``str(err)`` is ``FILE:LINE: field.path: what is wrong (what was expected)``;
    the CLI prints it after ``error: `` and exits with code 2.
    """

    def __init__(self, file: str, line: int, field: str, message: str) -> None:
        self.file = file
        self.line = line
        self.field = field
        self.message = message
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}" if self.line else self.file
        return f"{where}: {self.field}: {self.message}" if self.field else f"{where}: {self.message}"

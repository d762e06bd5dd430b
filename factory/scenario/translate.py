"""Translate what is wrong with a TOML file into one :class:`ScenarioError` line.

The scenario loader and the campaign loader (:mod:`factory.campaign`) both report
every problem as ``FILE:LINE: field.path: message``; this module turns the three kinds
of problems into that line:

* malformed TOML (:func:`toml_error`: the line, or where an unclosed bracket opened);
* a pydantic ``ValidationError`` of the configuration models (:func:`translate`: the
  error of the earliest line, its wording from :func:`pydantic_message`, its field
  path in the file's terms: templates and repeats mapped back to where they were
  written, a missing key named);
* the problems of the cross checks (:func:`problem_error`).

:func:`located` puts a message at the line of a key path (else of its nearest table,
see :func:`factory.scenario.locate.nearest_line`); a value set by ``--set`` is named
as such, without a line.

>>> pydantic_message({"type": "greater_than_equal", "input": 0, "ctx": {"ge": 1}})
('got 0 (expected a value >= 1)', [])
>>> pydantic_message({"type": "less_than_equal", "input": "200d", "ctx": {"le": 86400}})
("got '200d' (expected a value <= 86400 s)", [])
>>> pydantic_message({"type": "too_long", "input": [], "ctx": {"max_length": 3, "actual_length": 5}})
('got 5 items (expected at most 3)', [])
>>> str(located("c.toml", {("campaign",): 1, ("campaign", "name"): 2}, [], ("campaign", "name"), "bad"))
'c.toml:2: campaign.name: bad'
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

from pydantic import ValidationError

from ..config import show_value
from .errors import Problem, ScenarioError, format_path
from .expand import NODE_SECTIONS, Origin
from .locate import Path, nearest_line
from .schema import Scenario

__all__ = ["located", "long_integer_error", "problem_error", "pydantic_message", "toml_error", "translate"]

_AT_LINE = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")


def toml_error(text: str, path: str, message: str) -> ScenarioError:
    """The error of malformed TOML ``text`` from tomllib's ``message`` (which says line and column)."""
    m = _AT_LINE.search(message)
    line = int(m.group(1)) if m else 1
    col = int(m.group(2)) if m else 0
    what = _AT_LINE.sub("", message)
    what = what[0].lower() + what[1:] if what else what
    opened = _open_bracket_line(text, line, col)
    if opened is not None and opened < line:
        # an array or inline table that never closed: point at where it opened
        return ScenarioError(
            path,
            opened,
            _table_at(text, opened),
            f"malformed TOML: unclosed bracket opened here ({what}) (expected ']' or '}}')",
        )
    return ScenarioError(
        path,
        line,
        _table_at(text, line),
        f"malformed TOML: {what} at column {col} (expected valid TOML)",
    )


def long_integer_error(text: str, path: str) -> ScenarioError:
    """tomllib refuses integers of more than 4300 digits with a ValueError: the one line for it."""
    m = re.search(r"\d{4301,}", text)
    line = text.count("\n", 0, m.start()) + 1 if m else 1
    digits = len(m.group(0)) if m else 0
    return ScenarioError(
        path,
        line,
        _table_at(text, line),
        f"got an integer of {digits} digits (expected a number of at most 4300 digits)",
    )


def _table_at(text: str, line: int) -> str:
    """The table a line of ``text`` belongs to, with array-of-tables indices."""
    counts: dict[str, int] = {}
    current = "document"
    for raw in text.splitlines()[:line]:
        stripped = raw.strip()
        if not stripped.startswith("["):
            continue
        aot = stripped.startswith("[[")
        name = stripped.lstrip("[").split("]")[0].split("#")[0].strip().replace(" ", "")
        if not name:
            continue
        parts = name.split(".")
        resolved: list[str] = []
        for k, part in enumerate(parts):
            prefix = ".".join(parts[: k + 1])
            last = k == len(parts) - 1
            if last and aot:
                counts[prefix] = counts.get(prefix, 0) + 1
                resolved.append(f"{part}[{counts[prefix] - 1}]")
            elif prefix in counts:
                resolved.append(f"{part}[{counts[prefix] - 1}]")
            else:
                resolved.append(part)
        current = ".".join(resolved)
    return current


def _open_bracket_line(text: str, line: int, col: int) -> int | None:
    """Line of the outermost value bracket still open at (line, col), if any."""
    stack: list[int] = []
    ln = 1
    i = 0
    n = len(text)
    at_line_start = True
    while i < n:
        ch = text[i]
        if ln > line or (ln == line and col and i - text.rfind("\n", 0, i) - 1 >= col - 1):
            break
        if ch == "\n":
            ln += 1
            at_line_start = True
            i += 1
            continue
        if ch in " \t\r":
            i += 1
            continue
        if ch == "#":
            while i < n and text[i] != "\n":
                i += 1
            continue
        if at_line_start and ch == "[" and not stack:
            while i < n and text[i] != "\n":  # a table header
                i += 1
            continue
        at_line_start = False
        if ch in "\"'":
            triple = text.startswith(ch * 3, i)
            end_seq = ch * 3 if triple else ch
            j = i + len(end_seq)
            while j < n:
                if ch == '"' and text[j] == "\\":
                    j += 2
                    continue
                if text.startswith(end_seq, j) or (not triple and text[j] == "\n"):
                    break
                j += 1
            ln += text.count("\n", i, j)
            i = j + len(end_seq)
            continue
        if ch in "[{":
            stack.append(ln)
        elif ch in "]}" and stack:
            stack.pop()
        i += 1
    return stack[0] if stack else None


def located(
    path: str, positions: dict[Path, int], overridden: list[Path], file_path: Path, message: str
) -> ScenarioError:
    """``message`` at the line of ``file_path`` in the file (a value set by ``--set``: no line)."""
    for o in overridden:
        if file_path[: len(o)] == o:
            return ScenarioError("--set", 0, format_path(file_path), message)
    return ScenarioError(path, nearest_line(positions, file_path), format_path(file_path), message)


def _to_file_path(key: Path, origins: dict[tuple[str, int], Origin]) -> Path:
    if len(key) >= 2 and key[0] in NODE_SECTIONS and isinstance(key[1], int):
        origin = origins.get((str(key[0]), key[1]))
        if origin is not None:
            return origin.file_path(key[2:])
    return key


def _walk_lenient(doc: Any, key: Sequence[str | int]) -> Path:
    """A path of our own checks in document terms: list indices into what is a
    single table in the file are dropped; keys that are absent are kept."""
    out: list[str | int] = []
    node = doc
    for part in key:
        if isinstance(node, dict):
            if part in node:
                node = node[part]
            elif isinstance(part, int):
                continue
            else:
                node = None
            out.append(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            out.append(part)
            node = node[part]
        else:
            out.append(part)
            node = None
    return tuple(out)


def _walk(doc: Any, loc: Sequence[str | int]) -> Path:
    """Keep the parts of a pydantic location that exist in the document."""
    out: list[str | int] = []
    node = doc
    for part in loc:
        if isinstance(node, dict) and part in node:  # noqa: SIM114 - separate branches type-check the index
            out.append(part)
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            out.append(part)
            node = node[part]
    return tuple(out)


def _sub_path(sub: str) -> list[str | int]:
    return [int(s) if s.isdigit() else s for s in sub.split(".")]


def pydantic_message(err: dict[str, Any]) -> tuple[str, list[str | int]]:
    """The wording of one pydantic error (an entry of ``ValidationError.errors()``) and the
    sub-keys, below its location, that it is about (``[]`` if none)."""
    kind = err["type"]
    ctx = err.get("ctx") or {}
    got = show_value(err.get("input"))
    extra: list[str | int] = []
    if kind == "factory":
        if "sub" in ctx:
            extra = _sub_path(str(ctx["sub"]))
        return str(ctx["what"]), extra
    if kind == "unknown_key":
        return f"unknown key (expected one of: {ctx['allowed']})", [str(ctx["key"])]
    if kind == "missing":
        return "missing (a required key)", []
    if kind == "union_tag_invalid":
        tags = str(ctx.get("expected_tags", "")).replace("'", "")
        actual = err.get("input", {}).get("kind") if isinstance(err.get("input"), dict) else ctx.get("tag")
        if actual is None:
            return f"missing (expected one of: {tags})", ["kind"]
        return f"got {show_value(actual)} (expected one of: {tags})", ["kind"]
    if kind == "literal_error":
        return f"got {got} (expected {ctx.get('expected')})", []
    if kind in ("bool_type", "bool_parsing"):
        return f"got {got} (expected true or false)", []
    if kind == "finite_number":
        return f"got {got} (expected a finite number)", []
    if kind.startswith(("float_", "int_")):
        return f"got {got} (expected a number)", []
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {
            "greater_than": ">",
            "greater_than_equal": ">=",
            "less_than": "<",
            "less_than_equal": "<=",
        }[kind]
        bound = next(iter(ctx.values())) if ctx else "?"
        unit = " s" if isinstance(err.get("input"), str) else ""  # a duration, compared in seconds
        return f"got {got} (expected a value {op} {bound}{unit})", []
    if kind == "string_type":
        return f"got {got} (expected a string)", []
    if kind in ("list_type", "tuple_type"):
        return f"got {got} (expected a list)", []
    if kind in ("dict_type", "model_type", "model_attributes_type", "dataclass_type"):
        return f"got {got} (expected a table)", []
    if kind == "too_short":
        return f"got {ctx.get('actual_length', got)} items (expected at least {ctx.get('min_length')})", []
    if kind == "too_long":
        return f"got {ctx.get('actual_length', got)} items (expected at most {ctx.get('max_length')})", []
    if kind == "value_error":
        return str(ctx.get("error", err.get("msg"))), []
    return str(err.get("msg")), []


def translate(
    exc: ValidationError,
    doc: dict[str, Any],
    origins: dict[tuple[str, int], Origin],
    positions: dict[Path, int],
    overridden: list[Path],
    path: str,
) -> ScenarioError:
    """The error of the earliest line among a ``ValidationError``'s errors, in the file's terms:
    ``doc`` is the document validated, ``origins`` where its expanded tables were written,
    ``positions`` the lines of the keys (:func:`~factory.scenario.locate.locate`), ``overridden``
    the key paths set by ``--set`` and ``path`` the file."""
    best: tuple[int, int, ScenarioError] | None = None
    for order, err in enumerate(exc.errors()):
        message, extra = pydantic_message(err)  # type: ignore[arg-type]
        loc = err["loc"]
        if err["type"] == "missing" and loc and isinstance(loc[-1], str):
            key = (*_walk(doc, loc[:-1]), loc[-1])  # name the missing key
        else:
            key = (*_walk(doc, loc), *extra)
        instance = None
        if len(key) >= 2 and key[0] in NODE_SECTIONS and isinstance(key[1], int):
            o = origins.get((str(key[0]), key[1]))
            instance = o.instance if o is not None else None
        if instance is not None:
            message += f" [in {instance}]"
        error = located(path, positions, overridden, _to_file_path(key, origins), message)
        rank = (error.line if error.file == path else 0, order)
        if best is None or rank < best[:2]:
            best = (*rank, error)
    assert best is not None
    return best[2]


def problem_error(problems: list[Problem], scn: Scenario, overridden: list[Path]) -> ScenarioError:
    """The error of the earliest line among the cross checks' problems of ``scn``."""
    best: tuple[int, int, ScenarioError] | None = None
    for order, prob in enumerate(problems):
        if prob.section is not None and prob.index is not None:
            key: Path = _walk_lenient(scn.document, (prob.section, prob.index, *prob.key))
            origin = scn.origins.get((prob.section, prob.index))
            message = prob.message
            if origin is not None and origin.instance is not None:
                message += f" [in {origin.instance}]"
        else:
            key = prob.key
            message = prob.message
        error = located(scn.path, scn.positions, overridden, _to_file_path(key, scn.origins), message)
        rank = (error.line, order)
        if best is None or rank < best[:2]:
            best = (*rank, error)
    assert best is not None
    return best[2]

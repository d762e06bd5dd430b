"""Load a scenario file: TOML -> templates and repeats -> schema -> checks -> Scenario.

Every problem becomes a :class:`ScenarioError` whose text is one line:
``FILE:LINE: field.path: what is wrong (what was expected)``. Nothing is built
from an invalid scenario.

Overrides (``--set key.path=value``) change the document before it is
validated. Paths use dots; a node is selected by its name or by index
(``stations.m1.servers=2``, ``stations[0].servers=2``, ``scenario.until=5h``).
Values are TOML (``2``, ``"x"``, ``{ dist = "fixed", value = 3 }``); anything
that is not valid TOML is taken as a string (``5h``).
"""

from __future__ import annotations

import hashlib
import os
import re
import tomllib
from collections.abc import Iterable, Sequence
from pathlib import Path as FsPath
from typing import Any

from pydantic import ValidationError

from ..config import show_value
from .check import Problem, check
from .errors import ScenarioError, format_path
from .expand import NODE_SECTIONS, ExpandError, Origin, expand
from .locate import Path, locate, nearest_line
from .product import load_product
from .schema import Scenario, scenario_model

__all__ = ["apply_overrides", "load", "loads", "parse_override"]

_AT_LINE = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")
_HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")


def load(path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> Scenario:
    """Load and validate the scenario file ``path``.

    Raises:
        ScenarioError: the first problem, by line.
    """
    p = FsPath(path)
    name = str(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(name, 0, "", "no such file (expected a scenario .toml file)") from None
    except IsADirectoryError:
        raise ScenarioError(name, 0, "", "is a directory (expected a scenario .toml file)") from None
    except OSError as exc:
        raise ScenarioError(name, 0, "", f"cannot read: {exc.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ScenarioError(name, line, "", "not UTF-8 text (expected a TOML file in UTF-8)") from None
    return loads(text, name, overrides, sha256=hashlib.sha256(data).hexdigest())


def loads(text: str, path: str = "<memory>", overrides: Sequence[str] = (), *, sha256: str | None = None) -> Scenario:
    """Load and validate a scenario from TOML ``text`` (``path`` names it in errors)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _toml_error(text, path, str(exc)) from None
    except ValueError:  # tomllib: an integer of more than 4300 digits
        raise _long_integer(text, path) from None
    positions = locate(text)
    overridden = apply_overrides(raw, overrides)
    try:
        doc, origins = expand(raw)
    except ExpandError as exc:
        raise _located(path, positions, overridden, exc.path, exc.message) from None
    model = scenario_model()
    try:
        validated = model.model_validate(doc)
    except ValidationError as exc:
        raise _translate(exc, doc, origins, positions, overridden, path) from None
    product_cfg = validated.product  # type: ignore[attr-defined]
    product = load_product(product_cfg, path) if product_cfg is not None else None
    programs = tuple(validated.programs) + (product.programs if product is not None else ())  # type: ignore[attr-defined]
    scn = Scenario(
        meta=validated.scenario,  # type: ignore[attr-defined]
        results=validated.results,  # type: ignore[attr-defined]
        sources=tuple(validated.sources),  # type: ignore[attr-defined]
        stations=tuple(validated.stations),  # type: ignore[attr-defined]
        sinks=tuple(validated.sinks),  # type: ignore[attr-defined]
        crews=dict(validated.crews),  # type: ignore[attr-defined]
        calendars=dict(validated.calendars),  # type: ignore[attr-defined]
        operators=dict(validated.operators),  # type: ignore[attr-defined]
        network=validated.network,  # type: ignore[attr-defined]
        computers=tuple(validated.computers),  # type: ignore[attr-defined]
        programs=programs,
        product=product,
        faults=tuple(validated.faults),  # type: ignore[attr-defined]
        economics=validated.economics,  # type: ignore[attr-defined]
        urpp=validated.urpp,  # type: ignore[attr-defined]
        path=path,
        sha256=sha256 if sha256 is not None else hashlib.sha256(text.encode()).hexdigest(),
        document=doc,
        origins=origins,
        positions=positions,
    )
    problems = check(scn)
    if problems:
        raise _problem_error(problems, scn, overridden)
    return scn


# -- overrides ---------------------------------------------------------------
_SEGMENT = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def parse_override(item: str) -> tuple[list[str | int], Any]:
    """``"stations.m1.servers=2"`` -> (["stations", "m1", "servers"], 2)."""
    if "=" not in item:
        raise ScenarioError("--set", 0, item, "missing '=' (expected key.path=value)")
    key, _, value = item.partition("=")
    key = key.strip()
    segments: list[str | int] = []
    pos = 0
    while pos < len(key):
        if key[pos] == ".":
            pos += 1
            continue
        m = _SEGMENT.match(key, pos)
        if m is None:
            raise ScenarioError("--set", 0, key, "malformed key path (expected names separated by dots, [index])")
        segments.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    if not segments:
        raise ScenarioError("--set", 0, key, "empty key path (expected key.path=value)")
    text = value.strip()
    try:
        parsed: Any = tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, ValueError):  # ValueError: an integer of more than 4300 digits
        parsed = text
    return segments, parsed


def apply_overrides(raw: dict[str, Any], overrides: Iterable[str]) -> list[Path]:
    """Apply ``--set`` overrides to ``raw`` in place; returns the file paths they set."""
    done: list[Path] = []
    for item in overrides:
        segments, value = parse_override(item)
        node: Any = raw
        concrete: list[str | int] = []
        for k, seg in enumerate(segments):
            last = k == len(segments) - 1
            if isinstance(node, list):
                idx = _select(node, seg, segments[: k + 1])
                concrete.append(idx)
                if last:
                    node[idx] = value
                else:
                    node = node[idx]
                continue
            if not isinstance(node, dict):
                raise ScenarioError(
                    "--set",
                    0,
                    format_path(tuple(segments)),
                    f"{format_path(tuple(concrete))} is not a table",
                )
            key = str(seg)
            concrete.append(key)
            if last:
                node[key] = value
            else:
                if key not in node:
                    node[key] = {}
                node = node[key]
        done.append(tuple(concrete))
    return done


def _select(items: list[Any], seg: str | int, where: list[str | int]) -> int:
    if isinstance(seg, int) or (isinstance(seg, str) and seg.isdigit()):
        idx = int(seg)
        if not 0 <= idx < len(items):
            raise ScenarioError(
                "--set",
                0,
                format_path(tuple(where)),
                f"index {idx} out of range (expected 0..{len(items) - 1})",
            )
        return idx
    for i, item in enumerate(items):
        if isinstance(item, dict) and item.get("name") == seg:
            return i
    names = ", ".join(str(t.get("name")) for t in items if isinstance(t, dict))
    raise ScenarioError("--set", 0, format_path(tuple(where)), f"no table named {seg!r} (expected one of: {names})")


# -- error translation -------------------------------------------------------
def _toml_error(text: str, path: str, message: str) -> ScenarioError:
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


def _long_integer(text: str, path: str) -> ScenarioError:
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


def _located(
    path: str, positions: dict[Path, int], overridden: list[Path], file_path: Path, message: str
) -> ScenarioError:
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


def _message(err: dict[str, Any]) -> tuple[str, list[str | int]]:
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
        return f"got {got} (expected a value {op} {bound})", []
    if kind == "string_type":
        return f"got {got} (expected a string)", []
    if kind in ("list_type", "tuple_type"):
        return f"got {got} (expected a list)", []
    if kind in ("dict_type", "model_type", "model_attributes_type", "dataclass_type"):
        return f"got {got} (expected a table)", []
    if kind in ("too_short", "too_long"):
        return f"got {got} (expected {ctx.get('min_length', ctx.get('max_length'))} items)", []
    if kind == "value_error":
        return str(ctx.get("error", err.get("msg"))), []
    return str(err.get("msg")), []


def _translate(
    exc: ValidationError,
    doc: dict[str, Any],
    origins: dict[tuple[str, int], Origin],
    positions: dict[Path, int],
    overridden: list[Path],
    path: str,
) -> ScenarioError:
    best: tuple[int, int, ScenarioError] | None = None
    for order, err in enumerate(exc.errors()):
        message, extra = _message(err)  # type: ignore[arg-type]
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
        error = _located(path, positions, overridden, _to_file_path(key, origins), message)
        rank = (error.line if error.file == path else 0, order)
        if best is None or rank < best[:2]:
            best = (*rank, error)
    assert best is not None
    return best[2]


def _problem_error(problems: list[Problem], scn: Scenario, overridden: list[Path]) -> ScenarioError:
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
        error = _located(scn.path, scn.positions, overridden, _to_file_path(key, scn.origins), message)
        rank = (error.line, order)
        if best is None or rank < best[:2]:
            best = (*rank, error)
    assert best is not None
    return best[2]

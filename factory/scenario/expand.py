"""Templates and repeats: many similar nodes declared once.

``[templates.<name>]`` holds keys shared by several nodes; a node with
``template = "<name>"`` takes them, its own keys winning (a shallow merge).
``repeat = N`` (or ``repeat = { count = N, start = 1, chain = false }``) makes N
nodes from one table. Their names come from ``name``: with a ``{i}``
placeholder it is formatted (``"R{i:02d}"``); otherwise the index is appended,
zero-padded to the width of the last index (``R`` -> ``R01`` .. ``R27``). Other
strings containing ``{i...}`` are formatted too. With ``chain = true`` each
node's ``to`` is the next node, and the last one keeps the table's ``to``.

Expansion keeps, for every node it makes, where in the file it came from, so
errors point at the right line.

Bounds, checked before anything is copied: ``count`` is at most
:data:`~factory.config.MAX_UNITS` (10,000), the tables of a scenario add up to at
most :data:`~factory.config.MAX_NODES` (100,000) nodes and computers, and a
``{i...}`` placeholder is at most :data:`MAX_FORMAT_WIDTH` characters wide.
"""

from __future__ import annotations

import copy
import re
import string
from dataclasses import dataclass
from typing import Any

from ..config import MAX_NODES, MAX_UNITS

__all__ = ["MAX_FORMAT_WIDTH", "NODE_SECTIONS", "ExpandError", "Origin", "expand"]

#: Widest field a ``{i...}`` placeholder may ask for, characters.
MAX_FORMAT_WIDTH = 100
_NUMBERS = re.compile(r"\d+")

#: Sections whose tables may use templates and repeats.
NODE_SECTIONS = ("sources", "stations", "sinks", "computers")


class ExpandError(ValueError):
    def __init__(self, path: tuple[str | int, ...], message: str) -> None:
        super().__init__(message)
        self.path = path
        self.message = message


@dataclass(frozen=True)
class Origin:
    """Where an expanded node table came from in the file."""

    section: str
    index: int
    template: str | None = None
    template_keys: frozenset[str] = frozenset()
    instance: str | None = None

    def file_path(self, key_path: tuple[str | int, ...]) -> tuple[str | int, ...]:
        """Map a path inside the expanded node to the path in the file."""
        if key_path and self.template is not None and key_path[0] in self.template_keys:
            return ("templates", self.template, *key_path)
        if key_path and key_path[0] == "name" and self.instance is not None:
            return (self.section, self.index, "name")
        return (self.section, self.index, *key_path)


def _check_widths(value: str, path: tuple[str | int, ...]) -> None:
    """Refuse placeholders wider than :data:`MAX_FORMAT_WIDTH` before formatting allocates them."""
    try:
        fields = list(string.Formatter().parse(value))
    except ValueError:
        return  # malformed: str.format says so below
    for _, _, spec, _ in fields:
        if spec and "{" in spec:
            raise ExpandError(
                path, f"cannot format {value[:40]!r}: a placeholder inside a format (expected {{i}} or {{i:02d}})"
            )
        for number in _NUMBERS.findall(spec or ""):
            if len(number) > 3 or int(number) > MAX_FORMAT_WIDTH:
                raise ExpandError(
                    path,
                    f"cannot format {value[:40]!r}: width {number[:20]} is too wide "
                    f"(expected placeholders like {{i}} or {{i:02d}}, at most {MAX_FORMAT_WIDTH} wide)",
                )


def _format(value: Any, i: int, path: tuple[str | int, ...]) -> Any:
    if isinstance(value, str) and "{i" in value:
        _check_widths(value, path)
        try:
            return value.format(i=i)
        except (KeyError, ValueError, IndexError) as exc:
            raise ExpandError(
                path,
                f"cannot format {value!r} with the index (expected placeholders like {{i}} or {{i:02d}}): {exc}",
            ) from None
    if isinstance(value, dict):
        return {k: _format(v, i, (*path, k)) for k, v in value.items()}
    if isinstance(value, list):
        return [_format(v, i, (*path, k)) for k, v in enumerate(value)]
    return value


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return "a table" if isinstance(value, dict) else "a list" if isinstance(value, list) else repr(value)


def _repeat_spec(value: Any, path: tuple[str | int, ...]) -> tuple[int, int, bool]:
    if isinstance(value, bool) or not isinstance(value, int | dict):
        raise ExpandError(
            path,
            f"got {_show(value)} (expected a count or {{ count = N, start = 1, chain = false }})",
        )
    if isinstance(value, int):
        count, start, chain = value, 1, False
    else:
        for key in value:
            if key not in ("count", "start", "chain"):
                raise ExpandError((*path, key), "unknown key (expected one of: chain, count, start)")
        if "count" not in value:
            raise ExpandError(path, "missing count (expected { count = N })")
        count, start, chain = value["count"], value.get("start", 1), value.get("chain", False)
        if isinstance(start, bool) or not isinstance(start, int) or start < 0:
            raise ExpandError((*path, "start"), f"got {_show(start)} (expected a whole number >= 0)")
        if not isinstance(chain, bool):
            raise ExpandError((*path, "chain"), f"got {_show(chain)} (expected true or false)")
    sub = path if isinstance(value, int) else (*path, "count")
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ExpandError(sub, f"got {_show(count)} (expected a whole number >= 1)")
    if count > MAX_UNITS:
        raise ExpandError(sub, f"got {count} (expected a whole number <= {MAX_UNITS})")
    if start > 10**9:
        raise ExpandError((*path, "start"), f"got {start} (expected a whole number <= 1e9)")
    return count, start, chain


def _count_nodes(doc: dict[str, Any]) -> None:
    """Refuse a document whose node tables would expand to more than :data:`~factory.config.MAX_NODES`."""
    total = 0
    for section in NODE_SECTIONS:
        tables = doc.get(section)
        if not isinstance(tables, list):
            continue
        for index, table in enumerate(tables):
            n = 1
            if isinstance(table, dict) and "repeat" in table:
                n, _, _ = _repeat_spec(table["repeat"], (section, index, "repeat"))
            total += n
            if total > MAX_NODES:
                raise ExpandError(
                    (section, index, "repeat") if isinstance(table, dict) and "repeat" in table else (section, index),
                    f"the scenario has more than {MAX_NODES} nodes and computers here "
                    f"(expected at most {MAX_NODES} in a scenario)",
                )


def expand(raw: dict[str, Any]) -> tuple[dict[str, Any], dict[tuple[str, int], Origin]]:
    """Apply templates and repeats. Returns the expanded document and the origins
    of its node tables, keyed by (section, index in the expanded document)."""
    _count_nodes(raw)
    doc = copy.deepcopy(raw)
    templates = doc.pop("templates", {})
    if not isinstance(templates, dict):
        raise ExpandError(("templates",), "expected a table of templates ([templates.<name>])")
    for tname, table in templates.items():
        if not isinstance(table, dict):
            raise ExpandError(("templates", tname), "expected a table")
        for bad in ("name", "template", "repeat"):
            if bad in table:
                raise ExpandError(
                    ("templates", tname, bad),
                    f"a template cannot set {bad!r} (expected shared keys only)",
                )
    origins: dict[tuple[str, int], Origin] = {}
    for section in NODE_SECTIONS:
        tables = doc.get(section)
        if tables is None:
            continue
        if not isinstance(tables, list):
            raise ExpandError((section,), f"expected an array of tables ([[{section}]])")
        out: list[Any] = []
        for index, table in enumerate(tables):
            if not isinstance(table, dict):
                out.append(table)
                origins[(section, len(out) - 1)] = Origin(section, index)
                continue
            tname = table.get("template")
            tkeys: frozenset[str] = frozenset()
            merged = dict(table)
            if tname is not None:
                if not isinstance(tname, str) or tname not in templates:
                    known = ", ".join(sorted(templates)) or "none defined"
                    raise ExpandError(
                        (section, index, "template"),
                        f"unknown template {tname!r} (expected one of: {known})",
                    )
                base = copy.deepcopy(templates[tname])
                tkeys = frozenset(k for k in base if k not in table)
                merged = {**base, **table}
                del merged["template"]
            if "repeat" not in merged:
                out.append(merged)
                origins[(section, len(out) - 1)] = Origin(section, index, tname, tkeys)
                continue
            count, start, chain = _repeat_spec(merged.pop("repeat"), (section, index, "repeat"))
            name = merged.get("name")
            if not isinstance(name, str):
                raise ExpandError((section, index, "name"), "a repeated table needs a name (expected a string)")
            last = start + count - 1
            width = len(str(last))
            names = [
                _format(name, i, (section, index, "name")) if "{i" in name else f"{name}{str(i).zfill(width)}"
                for i in range(start, last + 1)
            ]
            for k, i in enumerate(range(start, last + 1)):
                inst = _format({kk: vv for kk, vv in merged.items() if kk != "name"}, i, (section, index))
                inst = {"name": names[k], **inst}
                if chain and k < count - 1:
                    inst["to"] = names[k + 1]
                out.append(inst)
                origins[(section, len(out) - 1)] = Origin(section, index, tname, tkeys, names[k])
        doc[section] = out
    return doc, origins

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

from .check import check
from .errors import ScenarioError, format_path
from .expand import ExpandError, expand
from .locate import Path, locate
from .product import load_product
from .schema import Scenario, scenario_model
from .translate import located as _located
from .translate import long_integer_error as _long_integer
from .translate import problem_error as _problem_error
from .translate import toml_error as _toml_error
from .translate import translate as _translate

__all__ = ["apply_overrides", "load", "loads", "parse_override"]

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
    """Load and validate a scenario from TOML ``text`` (``path`` names it in errors).

    The files the scenario points at (its product data) are read relative to the
    folder of ``path`` (the current folder for ``"<memory>"``) and recorded in
    ``Scenario.inputs``; ``sha256`` is that of the TOML bytes (default: of ``text``).
    """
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
    product, inputs = load_product(product_cfg, path) if product_cfg is not None else (None, ())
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
        inputs=inputs,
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

"""Routing: where a node sends a finished part.

A node's ``to = ...`` is a :class:`RouteSpec` (validated by :data:`Route`): one
target, a probability table or a table by part type. At build time it becomes a
router, a callable ``router(part) -> Node``. Probability routing draws from the
node's own stream (``cells/<name>/routing``), so adding a node elsewhere never
changes the choices.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
from pydantic import PlainValidator, WithJsonSchema
from pydantic_core import PydanticCustomError

from ...config import DocType, config_error, show_value, validate_name
from ...sim.distributions import Uniform
from ...sim.part import Part
from .queues import ModelError

if TYPE_CHECKING:
    from .node import Node

__all__ = ["Route", "RouteSpec", "Router", "make_router"]


@dataclass(frozen=True)
class RouteSpec:
    """Where a node sends a finished part.

    ``kind`` is ``"fixed"`` (one target), ``"probability"`` (``targets`` with
    ``probabilities``) or ``"by_part"`` (``by_part`` maps part types to targets;
    ``"*"`` is the default).
    """

    kind: str
    targets: tuple[str, ...]
    probabilities: tuple[float, ...] = ()
    by_part: tuple[tuple[str, str], ...] = ()


def _route(value: Any) -> RouteSpec:
    if isinstance(value, RouteSpec):
        return value
    if isinstance(value, str):
        return RouteSpec("fixed", (validate_name(value),))
    if not isinstance(value, dict):
        raise config_error(
            f"got {show_value(value)} (expected a node name, a probability table "
            '{ a = 0.3, b = 0.7 } or { by_part = { type = "node" } })'
        )
    if not value:
        raise config_error("got an empty table (expected at least one target)")
    if "by_part" in value:
        if len(value) != 1:
            other = next(k for k in value if k != "by_part")
            raise config_error("a route with by_part takes no other keys (expected only by_part)", sub=str(other))
        table = value["by_part"]
        if not isinstance(table, dict) or not table:
            raise config_error(
                f"got {show_value(table)} (expected a table of part type = node name)",
                sub="by_part",
            )
        pairs = []
        for ptype, target in table.items():
            if not isinstance(target, str):
                raise config_error(f"got {show_value(target)} (expected a node name)", sub=f"by_part.{ptype}")
            try:
                validate_name(target)
            except PydanticCustomError as exc:
                raise config_error(str(exc), sub=f"by_part.{ptype}") from None
            pairs.append((str(ptype), target))
        return RouteSpec("by_part", tuple(dict.fromkeys(t for _, t in pairs)), by_part=tuple(pairs))
    names, probs = [], []
    for target, p in value.items():
        try:
            validate_name(target)
        except PydanticCustomError:
            raise config_error(f"{target!r} is not a valid node name", sub=str(target)) from None
        if isinstance(p, bool) or not isinstance(p, int | float) or not (0.0 <= float(p) <= 1.0):
            raise config_error(f"got {show_value(p)} (expected a probability between 0 and 1)", sub=str(target))
        names.append(target)
        probs.append(float(p))
    total = math.fsum(probs)
    if abs(total - 1.0) > 1e-9:
        raise config_error(f"routing probabilities sum to {total:g} (expected 1)")
    return RouteSpec("probability", tuple(names), tuple(probs))


#: A route: ``"node"``, ``{ a = 0.3, b = 0.7 }`` or ``{ by_part = { widget = "a", "*" = "b" } }``.
Route = Annotated[
    RouteSpec,
    PlainValidator(_route),
    WithJsonSchema({"type": ["string", "object"]}),
    DocType("route"),
]


Router = Callable[[Part], "Node"]


class _Fixed:
    __slots__ = ("node",)

    def __init__(self, node: Node) -> None:
        self.node = node

    def __call__(self, part: Part) -> Node:
        return self.node


class _Probability:
    __slots__ = ("_cum", "_nodes", "_u")

    def __init__(self, nodes: list[Node], probabilities: tuple[float, ...], rng: np.random.Generator) -> None:
        self._nodes = nodes
        cum = list(itertools.accumulate(probabilities))
        cum[-1] = 1.0
        self._cum = cum
        self._u = Uniform(0.0, 1.0).sampler(rng)

    def __call__(self, part: Part) -> Node:
        i = bisect.bisect_right(self._cum, self._u())
        return self._nodes[min(i, len(self._nodes) - 1)]


class _ByPart:
    __slots__ = ("_default", "_map", "_path")

    def __init__(self, path: str, mapping: dict[str, Node], default: Node | None) -> None:
        self._path = path
        self._map = mapping
        self._default = default

    def __call__(self, part: Part) -> Node:
        node = self._map.get(part.type, self._default)
        if node is None:
            raise ModelError(f"{self._path}: no route for part type {part.type!r} (add it or '*' to by_part)")
        return node


def make_router(path: str, spec: RouteSpec, nodes: Mapping[str, Node], rng: np.random.Generator) -> Router:
    """Build the router of node ``path`` from its route ``spec``."""
    if spec.kind == "fixed":
        return _Fixed(nodes[spec.targets[0]])
    if spec.kind == "probability":
        return _Probability([nodes[t] for t in spec.targets], spec.probabilities, rng)
    if spec.kind == "by_part":
        mapping = {ptype: nodes[t] for ptype, t in spec.by_part if ptype != "*"}
        default = next((nodes[t] for ptype, t in spec.by_part if ptype == "*"), None)
        return _ByPart(path, mapping, default)
    raise ValueError(f"unknown route kind {spec.kind!r}")

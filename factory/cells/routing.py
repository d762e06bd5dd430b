"""Routers: which node a finished part goes to.

A router is a callable ``router(part) -> Node``. Probability routing draws from
the node's own stream (``cells/<name>/routing``), so adding a node elsewhere
never changes the choices.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np

from ..sim.distributions import Uniform
from ..sim.part import Part
from .queues import ModelError
from .routes import RouteSpec

if TYPE_CHECKING:
    from .node import Node

__all__ = ["Router", "make_router"]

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

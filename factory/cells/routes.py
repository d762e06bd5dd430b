"""Routes: where a node sends a finished part (``to = ...`` in a scenario)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import PlainValidator, WithJsonSchema
from pydantic_core import PydanticCustomError

from ..config import DocType, config_error, show_value, validate_name

__all__ = ["Route", "RouteSpec"]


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

"""A validated campaign and its design points: what a campaign file means.

The points are the product of the factor values (in file order, the last factor
varying fastest) and the fault sets (varying fastest of all); point 0 takes the first
value of every factor and the first fault set. A point is named
``<factor>=<value>,...|<fault set>`` (e.g. ``crew=2|robots``); a campaign without
factors names its points by the fault set alone. Values are shown as written
(strings without quotes, ``true``/``false``, tables and lists as inline TOML).
Replication ``r`` (0-based) runs with seed ``seed + r`` at every design point.

>>> points = design_points((Factor("crew", "crews.maint.size", (1, 2)),), (FaultSet("none"), FaultSet("robots")))
>>> [p.name for p in points]
['crew=1|none', 'crew=1|robots', 'crew=2|none', 'crew=2|robots']
>>> points[3].overrides
('crews.maint.size=2',)
>>> render_value({"dist": "fixed", "value": 45}), show_point_value("40s")
('{ dist = "fixed", value = 45 }', '40s')
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import CampaignError

__all__ = [
    "Campaign",
    "Condition",
    "DesignPoint",
    "Factor",
    "FaultSet",
    "design_points",
    "render_value",
    "show_point_value",
]


@dataclass(frozen=True)
class Factor:
    """One factor: a scenario override key and the values it takes."""

    name: str
    key: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class FaultSet:
    """A named list of fault specs (dicts passed unchanged to ``factory.run``)."""

    name: str
    faults: tuple[dict[str, Any], ...] = ()


@dataclass(frozen=True)
class Condition:
    """A mission condition: ``min <= kpis[kpi] <= max`` (either bound optional)."""

    kpi: str
    min: float | None = None
    max: float | None = None

    def holds(self, value: Any) -> bool | None:
        """True or False; None when ``value`` is missing, not a number or NaN."""
        if isinstance(value, bool):
            value = float(value)
        if not isinstance(value, int | float) or math.isnan(value):
            return None
        return (self.min is None or value >= self.min) and (self.max is None or value <= self.max)


@dataclass(frozen=True)
class DesignPoint:
    """One design point: a value per factor and a fault set."""

    index: int
    name: str
    factors: dict[str, Any]
    fault_set: str
    overrides: tuple[str, ...]
    faults: tuple[dict[str, Any], ...]

    def manifest(self) -> dict[str, Any]:
        """The JSON form stored in ``campaign.json``."""
        return {
            "index": self.index,
            "name": self.name,
            "factors": dict(self.factors),
            "fault_set": self.fault_set,
            "overrides": list(self.overrides),
            "faults": [dict(f) for f in self.faults],
        }


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file (times in seconds; ``None`` = the scenario's)."""

    path: str
    sha256: str
    name: str
    scenario_path: str
    scenario_sha256: str
    replications: int
    until_s: float | None
    warmup_s: float | None
    seed: int
    baseline: str
    factors: tuple[Factor, ...]
    fault_sets: tuple[FaultSet, ...]
    points: tuple[DesignPoint, ...]
    mission: tuple[Condition, ...] = ()
    overrides: dict[str, Any] = field(default_factory=dict)

    def seed_of(self, replication: int) -> int:
        """The seed of replication ``replication`` (the same at every design point)."""
        return self.seed + replication

    def point(self, ref: str | int) -> DesignPoint:
        """A design point by name or index (``"3"`` is an index)."""
        if isinstance(ref, int) or ref.strip().isdigit():
            idx = int(ref)
            if 0 <= idx < len(self.points):
                return self.points[idx]
        else:
            for p in self.points:
                if p.name == ref:
                    return p
        names = ", ".join(p.name for p in self.points[:8]) + (", ..." if len(self.points) > 8 else "")
        raise CampaignError(
            "--only", 0, "", f"no design point {ref!r} (expected an index 0..{len(self.points) - 1} or one of: {names})"
        )

    def select(self, only: str | None = None) -> list[tuple[DesignPoint, int]]:
        """The (point, replication) pairs to run: all, or ``POINT:REP`` / ``POINT``."""
        if only is None:
            return [(p, r) for p in self.points for r in range(self.replications)]
        ref, sep, rep = only.rpartition(":")
        if not sep or not rep.strip().isdigit():
            return [(self.point(only), r) for r in range(self.replications)]
        r = int(rep)
        if not 0 <= r < self.replications:
            raise CampaignError("--only", 0, "", f"replication {r} out of range (expected 0..{self.replications - 1})")
        return [(self.point(ref), r)]


def render_value(value: Any) -> str:
    """``value`` as a TOML value (``"x"``, ``2``, ``true``, ``{ a = 1 }``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t") + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(render_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        items = ", ".join(f"{_render_key(str(k))} = {render_value(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def _render_key(key: str) -> str:
    return key if key and all(c.isalnum() or c in "_-" for c in key) else render_value(key)


def show_point_value(value: Any) -> str:
    """A value in a design point name (strings as they are, other values as TOML)."""
    return value if isinstance(value, str) else render_value(value)


def design_points(factors: tuple[Factor, ...], fault_sets: tuple[FaultSet, ...]) -> tuple[DesignPoint, ...]:
    """Every design point, in order (see the module's docstring).

    Raises:
        ValueError: two points have the same name (values that show alike).
    """
    points: list[DesignPoint] = []
    names: set[str] = set()
    combos = itertools.product(*(f.values for f in factors), fault_sets) if factors else ((fs,) for fs in fault_sets)
    for index, combo in enumerate(combos):
        *values, fs = combo
        assert isinstance(fs, FaultSet)
        part = ",".join(f"{f.name}={show_point_value(v)}" for f, v in zip(factors, values, strict=True))
        name = f"{part}|{fs.name}" if factors else fs.name
        if name in names:
            raise ValueError(f"two design points are named {name!r} (expected distinct values)")
        names.add(name)
        points.append(
            DesignPoint(
                index=index,
                name=name,
                factors={f.name: v for f, v in zip(factors, values, strict=True)},
                fault_set=fs.name,
                overrides=tuple(f"{f.key}={render_value(v)}" for f, v in zip(factors, values, strict=True)),
                faults=fs.faults,
            )
        )
    return tuple(points)

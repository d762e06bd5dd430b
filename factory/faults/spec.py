"""The fault specification: what fails, when, for how long.

A fault (a ``[[faults]]`` table of a scenario, or an entry of a campaign's fault
set) is::

    [[faults]]
    kind = "station-breakdown"     # a registered fault kind
    target = "cells/R*"            # an entity path or a glob over paths
    at = "2h"                      # when: a time ...
    every = { dist = "exponential", mean = "4h" }   # ... and/or again and again ...
    trigger = { event = "fail", entity = "cells/R01" }  # ... or when an event happens
    duration = "10m"               # how long (seconds or a distribution)
    count = 3                      # at most this many times per target
    params = { policy = "scrap" }  # what the kind accepts

Every target a glob matches gets its own occurrences: with ``at`` they all start
together (a common cause); with ``every`` each has its own random times, drawn
from ``faults/<name>/<target>/every`` (and durations from ``.../duration``), so
two design points of a campaign see the same faults for the same seed.

>>> spec = FaultSpec.model_validate({"kind": "link-cut", "target": "network/a-b", "at": "1h", "duration": "5m"})
>>> spec.at, spec.duration.mean, spec.occurrences
(3600.0, 300.0, 1)
"""

from __future__ import annotations

import fnmatch
import math
from typing import Any

from pydantic import Field, ValidationError, field_validator, model_validator

from ..config import Config, Dist, Name, PositiveCount, Seconds, config_error
from .registry import FAULT_KINDS, kind_names, load_builtin_kinds

__all__ = ["FaultSpec", "TriggerConfig", "matches"]


def matches(pattern: str, path: str) -> bool:
    """Whether ``path`` is ``pattern`` or matches it as a glob (``*`` does not cross ``/``)."""
    if pattern == path:
        return True
    if not any(c in pattern for c in "*?["):
        return False
    parts, pats = path.split("/"), pattern.split("/")
    return len(parts) == len(pats) and all(fnmatch.fnmatchcase(a, p) for a, p in zip(parts, pats, strict=True))


class TriggerConfig(Config):
    """Start a fault when an event is logged (``trigger = { event = "fail", entity = "cells/R01" }``)."""

    doc_title = "fault trigger"

    event: str = Field(description="Kind of event in the event log (`fail`, `crash`, `link-down`, `fault`, ...).")
    entity: str | None = Field(None, description="Path or glob of the entity that logs it (default: any entity).")
    delay: Seconds = Field(0.0, description="Time from the event to the fault, seconds.")


class FaultSpec(Config):
    """One fault of a schedule (`[[faults]]`)."""

    doc_title = "fault"

    kind: str = Field(description="Fault kind (a registered kind: see the list of fault kinds).")
    target: str = Field(description="Path or glob of what it hits (`cells/R*`, `network/area1-backbone`, `cim/cell3`).")
    name: Name | None = Field(None, description="Name (in the fault log and streams; default `<kind>-<index>`).")
    at: Seconds | None = Field(None, description="Time of the (first) start, seconds.")
    every: Dist | None = Field(
        None, description="Up time from the end of one occurrence to the next start, seconds (distribution)."
    )
    trigger: TriggerConfig | None = Field(None, description="Start when an event is logged (see *fault trigger*).")
    duration: Dist = Field(description="How long it lasts, seconds (for a breakdown: the repair time).")
    count: PositiveCount | None = Field(
        None, description="At most this many occurrences per target (default 1, unlimited with `every`)."
    )
    params: dict[str, Any] = Field(default_factory=dict, description="Parameters of the kind (see each kind).")

    @field_validator("kind")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in FAULT_KINDS:
            load_builtin_kinds()  # a kind of a module not imported yet
        if v not in FAULT_KINDS:
            raise config_error(f"unknown fault kind {v!r} (expected one of: {', '.join(kind_names())})")
        return v

    @field_validator("target")
    @classmethod
    def _target(cls, v: str) -> str:
        if not v or v.strip() != v or v.startswith("/") or v.endswith("/") or "//" in v:
            raise config_error(f"bad target {v!r} (expected a path such as cells/R07, or a glob such as cells/R*)")
        return v

    @model_validator(mode="after")
    def _when(self) -> FaultSpec:
        if self.at is None and self.every is None and self.trigger is None:
            raise config_error("no start given (expected `at`, `every` or `trigger`)", sub="at")
        if self.trigger is not None and (self.every is not None or self.at is not None):
            raise config_error("`trigger` cannot be combined with `at` or `every`", sub="trigger")
        if self.count is not None and self.count > 1 and self.every is None and self.trigger is None:
            raise config_error("more than one occurrence needs `every` or `trigger` (expected count = 1)", sub="count")
        if self.every is not None and not self.every.mean > 0:
            raise config_error("mean time between faults is 0 (expected mean > 0)", sub="every")
        model = FAULT_KINDS[self.kind].params_model
        try:
            model.model_validate(self.params)
        except ValidationError as exc:  # report its first problem
            first = exc.errors()[0]
            parts = [str(p) for p in first.get("loc", ())]
            ctx = first.get("ctx") or {}
            sub = ctx.get("sub") or ctx.get("key")
            if sub:
                parts.append(str(sub))
            loc = ".".join(parts)
            raise config_error(f"{first.get('msg', exc)}", sub=f"params.{loc}" if loc else "params") from None
        return self

    @property
    def occurrences(self) -> float:
        """The most occurrences per target (``inf`` for an unlimited recurring fault)."""
        if self.count is not None:
            return float(self.count)
        return math.inf if self.every is not None else 1

    def label(self, index: int) -> str:
        """Its name, or ``<kind>-<index>``."""
        return self.name or f"{self.kind}-{index}"

    def parsed_params(self) -> Config:
        """``params`` validated by the kind's parameters model."""
        return FAULT_KINDS[self.kind].params_model.model_validate(self.params)

"""The fault injector: resolves targets, schedules occurrences, keeps the fault log.

For every fault of a schedule the injector finds its targets among the
simulation's entities (by path or glob, keeping those the kind can hit), and for
each target runs the occurrences: at ``at``, after each ``every`` up time, or
when the ``trigger`` event is logged. Each occurrence is logged as a ``fault``
event (info ``<name>:<kind>:begin``) and a ``fault-end`` event when its effect is
over, and becomes a row of the fault log.

A fault is **detected** when, while it is in effect, the control system raises an
alarm about something it stopped: an ``alarm`` event whose info is
``<code>:<path>`` with the path of an affected entity (or one inside it). Faults
that end before any alarm are undetected (a short stop between two status
polls, a controller cut off while it happened).
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence
from dataclasses import dataclass
from typing import Any

import simpy

from ..config import Config
from ..sim.simulation import Simulation
from .registry import FAULT_KINDS, TARGET_CLASSES, FaultContext, FaultKind
from .spec import FaultSpec, matches

__all__ = ["FAULT_COLUMNS", "FaultError", "FaultInjector", "FaultRow"]

#: Columns of the fault log (``RunResult.faults``, faults.csv).
FAULT_COLUMNS = (
    "fault",
    "kind",
    "target",
    "occurrence",
    "start_s",
    "end_s",
    "duration_s",
    "detected_s",
    "detected_by",
)


class FaultError(ValueError):
    """A fault that cannot be scheduled (``field`` is its key path, e.g. ``faults.2.target``)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


@dataclass
class FaultRow:
    """One occurrence of a fault (a row of the fault log)."""

    fault: str
    kind: str
    target: str
    occurrence: int
    start_s: float
    duration_s: float
    affected: tuple[str, ...] = ()
    end_s: float = math.nan
    detected_s: float = math.nan
    detected_by: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {c: getattr(self, c) for c in FAULT_COLUMNS}


class FaultInjector:
    """Schedules the faults of ``specs`` on ``sim`` (``base`` numbers the first one).

    Raises:
        FaultError: a fault whose target matches nothing its kind can hit.
    """

    def __init__(
        self,
        sim: Simulation,
        specs: Sequence[FaultSpec],
        services: dict[str, Any] | None = None,
        *,
        field: str = "faults",
    ) -> None:
        self.sim = sim
        self.ctx = FaultContext(sim, services or {})
        self.rows: list[FaultRow] = []
        self.active: list[FaultRow] = []
        self.plan: list[tuple[FaultSpec, str, FaultKind, list[str], Config]] = []
        self._waiting: dict[int, list[simpy.Event]] = {}
        for i, spec in enumerate(specs):
            kind = FAULT_KINDS[spec.kind]
            targets = resolve(sim, spec.target, kind)
            if not targets:
                why = _refusal(sim, spec.target, kind)
                raise FaultError(
                    f"{field}.{i}.target",
                    why or f"{spec.target!r} matches no {kind.target} (expected {TARGET_CLASSES[kind.target]})",
                )
            self.plan.append((spec, spec.label(i), kind, targets, spec.parsed_params()))
        self.sim.recorder.watch("alarm", self._alarm)

    def start(self) -> None:
        """Start every fault's schedule (call once the model is built)."""
        for spec, name, kind, targets, params in self.plan:
            for target in targets:
                if spec.trigger is not None:
                    self._arm(spec, name, kind, target, params)
                else:
                    self.sim.process(self._scheduled(spec, name, kind, target, params))

    # -- schedules -----------------------------------------------------------
    def _scheduled(
        self, spec: FaultSpec, name: str, kind: FaultKind, target: str, params: Config
    ) -> Generator[simpy.Event, Any, None]:
        sim = self.sim
        base = f"faults/{name}/{target}"
        up = spec.every.sampler(sim.stream(f"{base}/every")) if spec.every is not None else None
        n = 0
        next_at = spec.at if spec.at is not None else (up() if up is not None else 0.0)
        while n < spec.occurrences:
            if next_at > sim.now:
                yield sim.timeout(next_at - sim.now)
            n += 1
            row = self._inject(spec, name, kind, target, params, n)
            if up is None:
                continue
            yield self.done(row)
            next_at = sim.now + up()

    def _arm(self, spec: FaultSpec, name: str, kind: FaultKind, target: str, params: Config) -> None:
        trig = spec.trigger
        assert trig is not None
        fired = [0]

        def on_event(kind_: str, entity: str, part: int, info: str) -> None:
            if fired[0] >= spec.occurrences or (trig.entity is not None and not matches(trig.entity, entity)):
                return
            fired[0] += 1
            n = fired[0]

            def later() -> Generator[simpy.Event, Any, None]:
                if trig.delay > 0:
                    yield self.sim.timeout(trig.delay)
                self._inject(spec, name, kind, target, params, n)

            self.sim.process(later())

        self.sim.recorder.watch(trig.event, on_event)

    def _inject(self, spec: FaultSpec, name: str, kind: FaultKind, target: str, params: Config, n: int) -> FaultRow:
        sim = self.sim
        duration = float(spec.duration.sample(sim.stream(f"faults/{name}/{target}/duration")))
        entity = sim.entities[target]
        sim.recorder.log("fault", target, -1, f"{name}:{kind.name}:begin")
        injected = kind.inject(self.ctx, entity, duration, params)
        row = FaultRow(name, kind.name, target, n, sim.now, duration, injected.affected or (target,))
        self.rows.append(row)
        self.active.append(row)

        def over(_: simpy.Event) -> None:
            row.end_s = sim.now
            self.active.remove(row)
            sim.recorder.log("fault-end", target, -1, f"{name}:{kind.name}:end")
            for ev in self._waiting.pop(id(row), []):
                ev.succeed()

        if injected.done.processed:
            over(injected.done)
        else:
            injected.done.callbacks.append(over)
        return row

    def inject_now(self, spec: FaultSpec, name: str) -> list[FaultRow]:
        """Apply ``spec`` to every target it matches, now (a fault injected from outside).

        Raises:
            FaultError: the target matches nothing the kind can hit.
        """
        kind = FAULT_KINDS[spec.kind]
        targets = resolve(self.sim, spec.target, kind)
        if not targets:
            why = _refusal(self.sim, spec.target, kind)
            raise FaultError("target", why or f"{spec.target!r} matches no {kind.target}")
        params = spec.parsed_params()
        return [self._inject(spec, name, kind, target, params, 1) for target in targets]

    def done(self, row: FaultRow) -> simpy.Event:
        """An event that fires when ``row``'s effect is over."""
        ev = self.sim.event()
        if not math.isnan(row.end_s):
            ev.succeed()
        else:
            self._waiting.setdefault(id(row), []).append(ev)
        return ev

    # -- detection -----------------------------------------------------------
    def _alarm(self, kind: str, entity: str, part: int, info: str) -> None:
        _, _, subject = info.partition(":")
        if not subject:
            return
        for row in self.active:
            if math.isnan(row.detected_s) and any(subject == a or subject.startswith(a + "/") for a in row.affected):
                row.detected_s = self.sim.now
                row.detected_by = entity

    def table(self) -> list[dict[str, Any]]:
        """The fault log: one row per occurrence (columns :data:`FAULT_COLUMNS`)."""
        return [r.as_dict() for r in self.rows]


def _refusal(sim: Simulation, pattern: str, kind: FaultKind) -> str | None:
    """Why the entity named ``pattern`` refuses ``kind`` (None if it is not one that does)."""
    entity = sim.entities.get(pattern)
    why = kind.refusal(entity) if entity is not None else None
    return None if why is None else f"{pattern!r} refuses a {kind.name}: {why}"


def resolve(sim: Simulation, pattern: str, kind: FaultKind) -> list[str]:
    """The paths of the entities ``pattern`` matches that ``kind`` can hit, sorted."""
    if pattern in sim.entities:
        return [pattern] if kind.accepts(sim.entities[pattern]) else []
    return sorted(p for p, e in sim.entities.items() if matches(pattern, p) and kind.accepts(e))

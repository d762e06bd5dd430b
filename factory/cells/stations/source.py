"""Sources: parts enter the system here.

A source creates parts of its ``part`` type (or a random ``mix`` of types) at
``interarrival`` times, or at the times of an arrival ``schedule``, and hands
each to its ``to`` node. When that node cannot take the part, the source is
blocked: it holds the part and creates nothing more until it is taken (so a tiny
interarrival time models a saturated supply), unless ``on_full = "drop"``, which
counts the part in ``parts_lost`` and goes on. A part enters the system (WIP,
lead time) when it leaves its source.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import Any, Literal

import simpy
from pydantic import Field, field_validator, model_validator

from ...config import Config, Dist, Name, PositiveCount, PositiveSeconds, Seconds, Units, config_error
from ...sim.distributions import Distribution
from ...sim.simulation import Simulation
from ...sim.states import STATE_NAMES, State, StateTracker
from ..core.node import BuildContext, Node, NodeConfig, register_node_kind
from ..core.routing import Route

__all__ = ["ScheduleEntry", "Source", "SourceConfig"]


class ScheduleEntry(Config):
    """One arrival of a schedule: ``{ at = "1h", part = "widget", qty = 3 }``."""

    doc_title = "schedule entry"

    at: Seconds = Field(description="Arrival time, seconds from the start (or from each period).")
    part: Name | None = Field(None, description="Part type (default: the source's `part`).")
    qty: Units = Field(1, description="Number of parts arriving together.")


class SourceConfig(NodeConfig):
    """A source (`[[sources]]`)."""

    doc_title = "source"

    kind: Literal["source"] = "source"
    part: Name | list[Name] | dict[Name, float] = Field(
        description=(
            "Part type created; a list `[a, b, c]` is created in turn (a kit, with `batch`); "
            "a table `{ a = 0.7, b = 0.3 }` is a random mix."
        )
    )
    interarrival: Dist | None = Field(None, description="Time between arrivals, seconds (distribution).")
    schedule: list[ScheduleEntry] | None = Field(None, description="Arrival schedule instead of `interarrival`.")
    period: PositiveSeconds | None = Field(None, description="Repeat the schedule every `period` seconds.")
    first: Seconds | None = Field(
        None,
        description="Time of the first arrival, seconds (default: one interarrival time after 0).",
    )
    batch: Units = Field(1, description="Parts created at each arrival.")
    limit: PositiveCount | None = Field(None, description="Stop after creating this many parts.")
    to: Route = Field(description="Node that takes the parts (or a routing table).")
    on_full: Literal["block", "drop"] = Field(
        "block",
        description=(
            "`block`: hold the part until taken (the next interarrival time starts then); "
            "`drop`: count it lost and go on."
        ),
    )

    @field_validator("part", mode="before")
    @classmethod
    def _mix(cls, v: Any) -> Any:
        if isinstance(v, list) and not v:
            raise config_error("got an empty list (expected part types)")
        if isinstance(v, dict):
            if not v:
                raise config_error("got an empty table (expected part types with probabilities)")
            total = 0.0
            for k, p in v.items():
                if isinstance(p, bool) or not isinstance(p, int | float) or not 0 <= p <= 1:
                    raise config_error(f"got {p!r} (expected a probability between 0 and 1)", sub=str(k))
                total += float(p)
            if abs(total - 1.0) > 1e-9:
                raise config_error(f"mix probabilities sum to {total:g} (expected 1)")
        return v

    @field_validator("interarrival")
    @classmethod
    def _positive_mean(cls, v: Distribution | None) -> Distribution | None:
        if v is not None and not v.mean > 0:
            raise config_error("mean interarrival time is 0 (expected a distribution with mean > 0)")
        return v

    @model_validator(mode="after")
    def _one_way(self) -> SourceConfig:
        if (self.interarrival is None) == (self.schedule is None):
            raise config_error(
                "give either interarrival or schedule (expected exactly one of them)",
                sub="interarrival" if self.interarrival is not None else None,
            )
        if self.period is not None and self.schedule is None:
            raise config_error("period repeats a schedule (expected a schedule too)", sub="period")
        if self.period is not None and self.schedule and max(e.at for e in self.schedule) >= self.period:
            raise config_error("a schedule entry lies at or after the period (expected at < period)", sub="period")
        return self

    def part_types(self) -> list[str]:
        """Every part type this source can create."""
        types = list(self.part) if isinstance(self.part, dict | list) else [self.part]
        for e in self.schedule or ():
            if e.part is not None and e.part not in types:
                types.append(e.part)
        return types

    def creates(self) -> set[str]:
        return set(self.part_types())

    def takes_parts(self) -> bool:
        return False

    def needs_route(self) -> bool:
        return True


@register_node_kind
class Source(Node):
    """See the module docstring."""

    kind = "source"
    section = "sources"
    config_type = SourceConfig
    config: SourceConfig

    def __init__(self, sim: Simulation, config: SourceConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        self.tracker = StateTracker(0.0, State.STARVED)
        self.n_created = 0
        self.n_lost = 0
        self._mix_rng = sim.stream(f"{self.path}/mix") if isinstance(config.part, dict) else None
        self._turn = 0

    def start(self) -> None:
        self.sim.process(self._run())

    def _next_type(self) -> str:
        part = self.config.part
        if isinstance(part, str):
            return part
        if isinstance(part, list):
            ptype = part[self._turn % len(part)]
            self._turn += 1
            return ptype
        assert self._mix_rng is not None
        u = self._mix_rng.random()
        acc = 0.0
        names = list(part)
        for name in names:
            acc += part[name]
            if u < acc:
                return name
        return names[-1]

    def _arrivals(self) -> Generator[tuple[float, str | None, int], None, None]:
        """(time, part type or None for the default, quantity) of each arrival.

        Interarrival times count from the moment the previous arrival has left the
        source (a blocked source delays what follows); schedule times are absolute.
        """
        cfg = self.config
        if cfg.schedule is not None:
            entries = sorted(cfg.schedule, key=lambda e: e.at)
            base = 0.0
            while True:
                for e in entries:
                    yield base + e.at, e.part, e.qty
                if cfg.period is None:
                    return
                base += cfg.period
        assert cfg.interarrival is not None
        ia = cfg.interarrival.sampler(self.sim.stream(f"{self.path}/interarrival"))
        t = cfg.first if cfg.first is not None else ia()
        while True:
            yield t, None, cfg.batch
            t = self.sim.now + ia()

    def _run(self) -> Generator[simpy.Event, Any, None]:
        cfg = self.config
        sim = self.sim
        rec = sim.recorder
        limit = math.inf if cfg.limit is None else cfg.limit
        drop = cfg.on_full == "drop"
        assert self.router is not None
        route = self.router
        for t, ptype, qty in self._arrivals():
            if t > sim.now:
                yield sim.timeout(t - sim.now)
            for _ in range(qty):
                if self.n_created >= limit:
                    return
                part = rec.new_part(ptype or self._next_type(), self.path)
                self.n_created += 1
                dest = route(part)
                inlet = dest.inlet
                assert inlet is not None
                if inlet.try_put(part, self.path):
                    self.n_out += 1
                    continue
                if drop:
                    self.n_lost += 1
                    rec.lost(part, self.path)
                    continue
                self._set(State.BLOCKED)
                yield inlet.put(part, self.path)
                self._set(State.STARVED)
                self.n_out += 1
            if self.n_created >= limit:
                return

    def _set(self, state: State) -> None:
        self.tracker.set(state, self.sim.now)
        self.sim.recorder.log("state", self.path, -1, STATE_NAMES[state])

    def raw_stats(self) -> dict[str, Any]:
        row = super().raw_stats()
        row["observed_s"] = self.tracker.total()
        row["blocked_s"] = self.tracker.acc[State.BLOCKED]
        row["parts_lost"] = self.n_lost
        return row

    def reset(self, now: float) -> None:
        super().reset(now)
        self.tracker.reset(now)
        self.n_lost = 0

    def close(self, now: float) -> None:
        super().close(now)
        self.tracker.close(now)

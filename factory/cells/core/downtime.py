"""Breakdowns, repair crews, scheduled maintenance and shift calendars.

* A **failure mode** has a time to failure (``ttf``) and a time to repair
  (``ttr``). Its clock runs ``always`` (calendar time) or only while the server
  is ``busy`` (working or in setup). A failure stops the server; the part in
  process is resumed, restarted or scrapped as the mode's ``policy`` says.
* A **repair crew** is a shared, limited resource: a failed server waits
  (down-waiting-repair) until a member is free, then is repaired
  (down-in-repair). Without a crew, repair starts at once.
* **Maintenance** comes every ``every`` seconds and lasts ``duration``; a server
  finishes the operation in hand first (scheduled-down).
* A **calendar** gives the working periods of a repeating period (a day by
  default); outside them servers are off-shift and work pauses.

Every server has its own failure streams,
``<server path>/failures/<mode>/ttf`` and ``.../ttr``.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from typing import Any, Literal

import simpy
from pydantic import Field, field_validator, model_validator

from ...config import (
    Config,
    Dist,
    Name,
    Period,
    PositiveSeconds,
    Seconds,
    SmallCount,
    Units,
    config_error,
)
from ...faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ...sim.distributions import Distribution
from .server import BusyClock, Server, Stop

__all__ = [
    "BreakdownParams",
    "CalendarConfig",
    "CrewConfig",
    "FailureModeConfig",
    "MaintenanceConfig",
    "RepairCrews",
    "StationBreakdown",
    "breakdown",
    "start_calendar",
    "start_failure_modes",
    "start_maintenance",
]


class FailureModeConfig(Config):
    """A failure mode of a station's servers (``failures = { ttf = ..., ttr = ... }``)."""

    doc_title = "failure mode"

    name: Name = Field("failure", description="Name of the mode (used in logs and streams).")
    ttf: Dist = Field(description="Time to failure, seconds (distribution).")
    ttr: Dist = Field(description="Time to repair once a crew has started, seconds (distribution).")
    clock: Literal["always", "busy"] = Field(
        "always",
        description="`always`: the ttf clock runs in calendar time; `busy`: only while working.",
    )
    policy: Literal["resume", "restart", "scrap"] = Field(
        "resume", description="What happens to the part in process: resume, restart or scrap it."
    )
    crew: Name | None = Field(None, description="Repair crew (`[crews.<name>]`); none = repaired at once.")

    @field_validator("ttf")
    @classmethod
    def _ttf_positive(cls, v: Distribution) -> Distribution:
        if not v.mean > 0:
            raise config_error("mean time to failure is 0 (expected a distribution with mean > 0)")
        return v


class MaintenanceConfig(Config):
    """Scheduled maintenance (``maintenance = { every = "1w", duration = "4h" }``)."""

    doc_title = "maintenance"

    every: PositiveSeconds = Field(description="Period between maintenance starts, seconds.")
    duration: Dist = Field(description="Length of one maintenance, seconds (distribution).")
    first: Seconds | None = Field(None, description="Time of the first maintenance, seconds (default: `every`).")
    crew: Name | None = Field(None, description="Crew that performs it (waited for, like a repair).")


class CalendarConfig(Config):
    """A shift calendar (``[calendars.<name>]``): working periods within a repeating period."""

    doc_title = "calendar"

    period: PositiveSeconds = Field(86400.0, description="Length of the repeating period, seconds (default 1d).")
    work: list[Period] = Field(
        description="Working periods as [start, end] offsets into the period, seconds, in order."
    )

    @model_validator(mode="after")
    def _check(self) -> CalendarConfig:
        last = 0.0
        if not self.work:
            raise config_error("no working period (expected at least one [start, end])", sub="work")
        for i, (start, end) in enumerate(self.work):
            if not end > start:
                raise config_error(f"period {i} ends before it starts (expected start < end)", sub=f"work.{i}")
            if start < last:
                raise config_error(
                    f"period {i} overlaps the one before (expected periods in order)",
                    sub=f"work.{i}",
                )
            if end > self.period:
                raise config_error(
                    f"period {i} ends after the calendar period {self.period:g} s (expected end <= period)",
                    sub=f"work.{i}",
                )
            last = end
        return self

    def off_periods(self) -> list[tuple[float, float]]:
        """Non-working intervals within one period, as (start, end) seconds."""
        out: list[tuple[float, float]] = []
        t = 0.0
        for start, end in self.work:
            if start > t:
                out.append((t, start))
            t = end
        if t < self.period:
            out.append((t, self.period))
        return out

    def working_share(self) -> float:
        """Share of the period that is working time."""
        return sum(e - s for s, e in self.work) / self.period


class CrewConfig(Config):
    """A repair crew (``[crews.<name>]``): ``size`` people shared by all stations that name it."""

    doc_title = "repair crew"

    size: Units = Field(1, description="Number of repairers working in parallel.")


class RepairCrews:
    """The crews of a model as SimPy resources, by name."""

    def __init__(self, env: simpy.Environment, crews: dict[str, CrewConfig]) -> None:
        self.resources = {name: simpy.Resource(env, capacity=c.size) for name, c in sorted(crews.items())}

    def get(self, name: str | None) -> simpy.Resource | None:
        if name is None:
            return None
        return self.resources[name]


def _fail(server: Server, stop: Stop, crew: simpy.Resource | None, interrupt: bool = True) -> None:
    """Stop ``server`` for a failure; without a crew its repair starts at once."""
    server.add_stop(stop, interrupt=interrupt, in_repair=crew is None)
    server.log_event("fail", stop.mode)


def _repair(
    server: Server,
    stop: Stop,
    ttr: Distribution | float,
    crew: simpy.Resource | None,
    rng_name: str,
) -> Generator[simpy.Event, Any, None]:
    """Wait for a crew member (if any), repair, give the server back."""
    sim = server.sim
    req = None
    if crew is not None:
        req = crew.request()
        yield req
        server.begin_repair()
    duration = ttr if isinstance(ttr, float | int) else ttr.sample(sim.stream(rng_name))
    yield sim.timeout(duration)
    server.end_repair()
    if crew is not None and req is not None:
        crew.release(req)
    server.log_event("repair", stop.mode)
    server.remove_stop(stop)


def breakdown(
    server: Server,
    ttr: Distribution | float,
    *,
    mode: str = "injected",
    policy: str = "resume",
    crew: simpy.Resource | None = None,
) -> simpy.Process:
    """Break ``server`` down now and repair it (the mechanism of sampled failures).

    ``ttr`` is a repair time in seconds or a distribution (drawn from
    ``<server>/failures/<mode>/ttr``). Returns the repair process.
    """
    stop = Stop("failure", mode, policy)
    _fail(server, stop, crew)
    return server.sim.process(_repair(server, stop, ttr, crew, f"{server.path}/failures/{mode}/ttr"))


def start_failure_modes(server: Server, modes: Sequence[FailureModeConfig], crews: RepairCrews) -> None:
    """Start the failure processes (or busy clocks) of ``server``."""
    sim = server.sim
    for mode in modes:
        base = f"{server.path}/failures/{mode.name}"
        ttf = mode.ttf.sampler(sim.stream(f"{base}/ttf"))
        crew = crews.get(mode.crew)
        if mode.clock == "always":
            sim.process(_always(server, mode, ttf, crew, base))
        else:
            server.busy_clocks.append(BusyClock(mode.name, ttf(), _busy_expiry(mode, ttf, crew, base)))


def _always(
    server: Server, mode: FailureModeConfig, ttf: Any, crew: simpy.Resource | None, base: str
) -> Generator[simpy.Event, Any, None]:
    sim = server.sim
    stop = Stop("failure", mode.name, mode.policy)
    while True:
        yield sim.timeout(ttf())
        _fail(server, stop, crew)
        yield from _repair(server, stop, mode.ttr, crew, f"{base}/ttr")


def _busy_expiry(mode: FailureModeConfig, ttf: Any, crew: simpy.Resource | None, base: str) -> Any:
    stop = Stop("failure", mode.name, mode.policy)

    def expire(server: Server) -> Stop:
        # Called by the server's own process when the clock runs out mid-work.
        _fail(server, stop, crew, interrupt=False)
        for clock in server.busy_clocks:
            if clock.mode == mode.name:
                clock.left = float("inf")  # stopped until the repair is done

        def run() -> Generator[simpy.Event, Any, None]:
            yield from _repair(server, stop, mode.ttr, crew, f"{base}/ttr")
            for clock in server.busy_clocks:
                if clock.mode == mode.name:
                    clock.left = ttf()

        server.sim.process(run())
        return stop

    return expire


def start_maintenance(server: Server, cfg: MaintenanceConfig, crews: RepairCrews) -> None:
    """Start the scheduled maintenance of ``server``."""
    sim = server.sim
    crew = crews.get(cfg.crew)
    duration = cfg.duration.sampler(sim.stream(f"{server.path}/maintenance"))

    def run() -> Generator[simpy.Event, Any, None]:
        first = cfg.every if cfg.first is None else cfg.first
        next_at = first
        while True:
            if next_at > sim.now:
                yield sim.timeout(next_at - sim.now)
            next_at += cfg.every
            req = None
            if crew is not None:
                req = crew.request()
                yield req
            yield server.request_maintenance()
            server.log_event("maintenance", "start")
            yield sim.timeout(duration())
            server.log_event("maintenance", "end")
            server.remove_stop(Stop("maintenance"))
            if crew is not None and req is not None:
                crew.release(req)

    sim.process(run())


def start_calendar(servers: Sequence[Server], cal: CalendarConfig, name: str) -> None:
    """Put ``servers`` off shift outside the working periods of ``cal``."""
    if not servers:
        return
    sim = servers[0].sim
    stop = Stop("shift", name, "resume")

    def run() -> Generator[simpy.Event, Any, None]:
        for t0, t1 in _off_timeline(cal):
            if t0 > sim.now:
                yield sim.timeout(t0 - sim.now)
            for s in servers:
                s.add_stop(stop)
            yield sim.timeout(t1 - sim.now)
            for s in servers:
                s.remove_stop(stop)

    sim.process(run())


def _off_timeline(cal: CalendarConfig) -> Generator[tuple[float, float], None, None]:
    """Off-shift intervals from t = 0 on, merged across period boundaries."""
    offs = cal.off_periods()
    if not offs:
        return
    base = 0.0
    pending: tuple[float, float] | None = None
    while True:
        for start, end in offs:
            t0, t1 = base + start, base + end
            if pending is not None and pending[1] == t0:
                pending = (pending[0], t1)
                continue
            if pending is not None:
                yield pending
            pending = (t0, t1)
        base += cal.period


# -- injected faults ----------------------------------------------------------
class BreakdownParams(Config):
    """Parameters of a `station-breakdown` fault (`params = { policy = "scrap" }`)."""

    doc_title = "station-breakdown parameters"

    policy: Literal["resume", "restart", "scrap"] = Field(
        "resume", description="What happens to the part in process: resume, restart or scrap it."
    )
    crew: Name | None = Field(None, description="Repair crew that repairs it (waited for); none = repaired at once.")
    server: SmallCount | None = Field(None, description="Index of the server that breaks (default: all of them).")


@register_fault_kind
class StationBreakdown(FaultKind):
    """A station (any node with servers) breaks down and is repaired: the mechanism of the
    sampled failures (the same interruption, part policy and crews); ``duration`` is the
    repair time once a crew member has started."""

    name = "station-breakdown"
    description = "The station's servers fail now; repaired (by the crew, if any) after `duration`."
    target = "station"
    params_model = BreakdownParams

    def accepts(self, entity: Any) -> bool:
        from .node import EquipmentNode  # the node module builds on this one

        return isinstance(entity, EquipmentNode) and bool(entity.servers)

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        assert isinstance(params, BreakdownParams)
        crews = ctx.service("crews")
        crew = crews.resources.get(params.crew) if crews is not None and params.crew is not None else None
        if params.crew is not None and crew is None:
            raise ValueError(f"{entity.path}: no repair crew {params.crew!r} in this model")
        servers = entity.servers if params.server is None else [entity.servers[params.server]]
        mode = "injected"
        procs = [breakdown(s, duration_s, mode=mode, policy=params.policy, crew=crew) for s in servers]
        done = procs[0] if len(procs) == 1 else simpy.AllOf(ctx.sim.env, procs)
        return Injected(done, (entity.path,))

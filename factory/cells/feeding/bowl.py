"""Vibratory bowl feeders: many identical small parts, oriented and fed one by one.

Parts travel round the bowl to an orientation gate at ``feed_rate_per_min``
(Boothroyd's feed rate ``F = v / l``: conveying speed over part length). A part
passes the gate correctly oriented with probability ``orientation_efficiency``
(``E``); the others fall back into the bowl and come round again, so oriented
parts leave at ``E * feed_rate_per_min`` on average (the number of gate passes
per oriented part is geometric). The feeder **jams** after a feeding time with
mean ``jams.mtbj`` (exponential, or the distribution ``jams.between``) and is
down until cleared (``jams.clear``, by a crew if one is named).

An optional **hopper** holds ``capacity`` parts; every oriented part takes one.
When the level falls to ``reorder_at`` a refill is called, which takes
``refill`` seconds (by a crew if named) and fills the hopper again; while it is
empty the feeder is starved. Without a hopper, supply is unlimited.

Oriented parts go onto the feeder's output **track** (``track`` places) from
which robots pick (``picks = [{ part = "screw", from = "bowl" }]``), or, with
``to``, straight to that node. Parts enter the system when they reach the track.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import Any, Literal

import simpy
from pydantic import Field, model_validator

from ...config import Config, Count, Dist, Fraction, Name, PositiveCount, PositiveReal, PositiveSeconds, config_error
from ...sim.distributions import Exponential
from ...sim.simulation import Simulation
from ...sim.states import State
from ..core.downtime import FailureModeConfig
from ..core.node import BuildContext, DowntimeConfig, EquipmentNode, register_node_kind
from ..core.queues import Queue
from ..core.routing import Route
from ..core.server import Server

__all__ = ["BowlFeeder", "BowlFeederConfig", "HopperConfig", "JamConfig"]


class JamConfig(Config):
    """Jams of a bowl feeder (``jams = { mtbj = "20m", clear = "45s" }``)."""

    doc_title = "jams"

    mtbj: PositiveSeconds | None = Field(None, description="Mean feeding time between jams, seconds (exponential).")
    between: Dist | None = Field(None, description="Feeding time between jams, seconds (instead of `mtbj`).")
    clear: Dist = Field(description="Time to clear a jam, seconds (distribution).")
    crew: Name | None = Field(None, description="Crew that clears jams; none = cleared at once.")

    @model_validator(mode="after")
    def _one(self) -> JamConfig:
        if (self.mtbj is None) == (self.between is None):
            raise config_error("give either mtbj or between (expected exactly one)")
        return self


class HopperConfig(Config):
    """The hopper that refills a bowl feeder."""

    doc_title = "hopper"

    capacity: PositiveCount = Field(description="Parts the hopper holds when full.")
    level: Count | None = Field(None, description="Parts in it at the start (default: full).")
    reorder_at: Count = Field(0, description="Level at which a refill is called, parts.")
    refill: Dist = Field(description="Time from the call to a full hopper, seconds (distribution).")
    crew: Name | None = Field(None, description="Crew that refills it; none = no wait for people.")

    @model_validator(mode="after")
    def _levels(self) -> HopperConfig:
        if self.level is not None and self.level > self.capacity:
            raise config_error(
                f"level {self.level} exceeds capacity {self.capacity} (expected <= capacity)",
                sub="level",
            )
        if self.reorder_at >= self.capacity:
            raise config_error(
                f"reorder_at {self.reorder_at} is not below capacity {self.capacity} (expected < capacity)",
                sub="reorder_at",
            )
        return self


class BowlFeederConfig(DowntimeConfig):
    """A vibratory bowl feeder (`kind = "bowl_feeder"`)."""

    doc_title = "bowl feeder"

    kind: Literal["bowl_feeder"] = "bowl_feeder"
    part: Name = Field(description="Part type fed.")
    feed_rate_per_min: PositiveReal = Field(description="Parts reaching the orientation gate per minute.")
    orientation_efficiency: Fraction = Field(
        1.0, description="Share of parts passing the gate correctly oriented, (0, 1]."
    )
    jams: JamConfig | None = Field(None, description="Jams (see *jams*).")
    hopper: HopperConfig | None = Field(None, description="Hopper supply (see *hopper*); none = unlimited.")
    track: PositiveCount = Field(10, description="Places on the output track, parts.")
    to: Route | None = Field(None, description="Send parts to this node instead of the track.")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        refs = super().references()
        if self.jams is not None and self.jams.crew:
            refs.append((("jams", "crew"), "crew", self.jams.crew))
        if self.hopper is not None and self.hopper.crew:
            refs.append((("hopper", "crew"), "crew", self.hopper.crew))
        return refs

    def creates(self) -> set[str]:
        return {self.part}

    def takes_parts(self) -> bool:
        return False

    def is_pick_store(self) -> bool:
        return self.to is None

    @property
    def oriented_rate_per_s(self) -> float:
        """Mean rate of oriented parts, parts/s (ignoring jams and refills)."""
        return self.orientation_efficiency * self.feed_rate_per_min / 60.0


@register_node_kind
class BowlFeeder(EquipmentNode):
    """See the module docstring."""

    kind = "bowl_feeder"
    config_type = BowlFeederConfig
    config: BowlFeederConfig

    def __init__(self, sim: Simulation, config: BowlFeederConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx, n_servers=1)
        self.track = Queue(sim, self.path, config.track)
        if config.to is None:
            self.pick_queue = self.track
        self._gate = sim.stream(f"{self.path}/orientation")
        self._pass_s = 60.0 / config.feed_rate_per_min
        hopper = config.hopper
        self.level = math.inf if hopper is None else (hopper.capacity if hopper.level is None else hopper.level)
        self._refilling = False
        self._refilled: simpy.Event = sim.event()
        self._refill_time = hopper.refill.sampler(sim.stream(f"{self.path}/refill")) if hopper else None
        self.n_fed = 0
        self.n_refills = 0

    def failure_modes(self) -> list[FailureModeConfig]:
        modes = super().failure_modes()
        jams = self.config.jams
        if jams is not None:
            between = jams.between if jams.between is not None else Exponential(jams.mtbj)  # type: ignore[arg-type]
            modes.append(FailureModeConfig(name="jam", ttf=between, ttr=jams.clear, clock="busy", crew=jams.crew))
        return modes

    def _refill(self) -> Generator[simpy.Event, Any, None]:
        hopper = self.config.hopper
        assert hopper is not None and self._refill_time is not None
        self._refilling = True
        crew = self.ctx.crews.get(hopper.crew)
        req = None
        if crew is not None:
            req = crew.request()
            yield req
        yield self.sim.timeout(self._refill_time())
        if crew is not None and req is not None:
            crew.release(req)
        self.level = hopper.capacity
        self.n_refills += 1
        self.sim.recorder.log("refill", self.path, -1, str(hopper.capacity))
        self._refilling = False
        ev, self._refilled = self._refilled, self.sim.event()
        ev.succeed()

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        sim = self.sim
        hopper = self.config.hopper
        eff = self.config.orientation_efficiency
        ptype = self.config.part
        rec = sim.recorder
        while True:
            if self.level <= 0:
                yield from server.wait_for(lambda: self._refilled, lambda ev: None, State.STARVED)
                continue
            passes = 1 if eff >= 1.0 else int(self._gate.geometric(eff))
            ok = yield from server.work(None, passes * self._pass_s)
            if not ok:  # pragma: no cover - jams resume
                continue
            self.level -= 1
            if hopper is not None and self.level <= hopper.reorder_at and not self._refilling:
                sim.process(self._refill())
            part = rec.new_part(ptype, self.path)
            self.n_fed += 1
            server.part = part
            if self.router is None:
                yield from server.deliver_to(part, self.track)
            else:
                yield from server.deliver(part, self.router(part))
            server.part = None
            self.n_out += 1

    def queue_stats(self) -> tuple[float, float, int]:
        return self.track.length.area, self.track.wait_sum, self.track.wait_n

    def raw_stats(self) -> dict[str, Any]:
        row = super().raw_stats()
        row["parts_fed"] = self.n_fed
        row["refills"] = self.n_refills
        return row

    def reset(self, now: float) -> None:
        super().reset(now)
        self.track.reset(now)
        self.n_fed = 0
        self.n_refills = 0

    def close(self, now: float) -> None:
        super().close(now)
        self.track.close(now)

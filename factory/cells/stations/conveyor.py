"""Conveyors: a belt of ``length_m`` moving at ``speed_m_per_s`` with parts at ``pitch_m``.

The conveyor holds at most ``capacity = floor(length_m / pitch_m)`` parts. A
part may be placed on the belt when it is not full and the last part placed has
moved at least one pitch. It reaches the end after ``length_m / speed_m_per_s``
seconds of belt motion.

* **Accumulating** (default): when the end is blocked the belt keeps moving
  under the waiting parts; they queue up at one pitch and each leaves one pitch
  time (``pitch_m / speed_m_per_s``) after the one before.
* **Non-accumulating**: the parts are fixed to the belt, so a blocked end stops
  the whole belt (and the time until every part arrives grows by as much).

A failure, maintenance or shift stops the belt. The conveyor has one server for
its states: productive while it carries parts, starved when empty, blocked when
the part at the end cannot leave, down while failed. ``mean_wait_s`` is the mean
time a part spent on the belt beyond the free transit time.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Generator
from typing import Any, Literal

import simpy
from pydantic import Field, model_validator
from simpy import Interrupt

from ...config import MAX_COUNT, MAX_SECONDS, Config, PositiveReal, bound_text, config_error
from ...faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ...sim.part import Part
from ...sim.simulation import Simulation
from ...sim.states import State, TimeWeighted
from ..core.downtime import breakdown
from ..core.node import BuildContext, DowntimeConfig, EquipmentNode, register_node_kind
from ..core.queues import Inlet
from ..core.routing import Route
from ..core.server import Phase, Server, Stop

__all__ = ["Conveyor", "ConveyorConfig", "ConveyorStop"]


class ConveyorConfig(DowntimeConfig):
    """A conveyor (`kind = "conveyor"`)."""

    doc_title = "conveyor"

    kind: Literal["conveyor"] = "conveyor"
    length_m: PositiveReal = Field(description="Length of the belt, m.")
    speed_m_per_s: PositiveReal = Field(description="Belt speed, m/s.")
    pitch_m: PositiveReal = Field(description="Minimum distance between parts on the belt (part + gap), m.")
    accumulating: bool = Field(True, description="Whether parts queue up at a blocked end while the belt moves.")
    to: Route = Field(description="Node at the end of the conveyor (or a routing table).")

    def input_capacity(self) -> float:
        return float(math.floor(self.length_m / self.pitch_m))

    @model_validator(mode="after")
    def _fits(self) -> ConveyorConfig:
        if self.pitch_m > self.length_m:
            raise config_error(
                f"pitch {self.pitch_m:g} m is longer than the belt {self.length_m:g} m (expected pitch <= length)",
                sub="pitch_m",
            )
        if self.length_m / self.pitch_m > MAX_COUNT:
            raise config_error(
                f"a belt of {self.length_m:g} m at a pitch of {self.pitch_m:g} m holds more than "
                f"{bound_text(MAX_COUNT)} parts (expected at most {bound_text(MAX_COUNT)})",
                sub="pitch_m",
            )
        if self.length_m / self.speed_m_per_s > MAX_SECONDS:
            raise config_error(
                f"a belt of {self.length_m:g} m at {self.speed_m_per_s:g} m/s takes more than 100 years "
                "(expected a transit of at most 100 years)",
                sub="speed_m_per_s",
            )
        return self

    @property
    def capacity(self) -> int:
        """Parts the belt holds: ``floor(length_m / pitch_m)``."""
        return max(1, math.floor(self.length_m / self.pitch_m + 1e-9))

    @property
    def transit_s(self) -> float:
        """Free transit time, seconds."""
        return self.length_m / self.speed_m_per_s


class _Item:
    __slots__ = ("part", "t_enter", "tau_enter")

    def __init__(self, part: Part, tau_enter: float, t_enter: float) -> None:
        self.part = part
        self.tau_enter = tau_enter
        self.t_enter = t_enter


class _BeltServer(Server):
    """The conveyor's server: books belt motion before every stop and restart."""

    conveyor: Conveyor

    def add_stop(self, stop: Stop, interrupt: bool = True, in_repair: bool = False) -> None:
        self.conveyor.sync()
        super().add_stop(stop, interrupt, in_repair)

    def remove_stop(self, stop: Stop) -> None:
        self.conveyor.sync()
        super().remove_stop(stop)
        if not self.stopped:
            self.conveyor.entry_changed()


class _BeltInlet(Inlet):
    def __init__(self, conveyor: Conveyor) -> None:
        self.c = conveyor
        self.n_in = 0
        self.putters: deque[tuple[simpy.Event, Part, str]] = deque()

    def try_put(self, part: Part, src: str) -> bool:
        if not self.c.entry_free():
            return False
        self.c.place(part, src)
        return True

    def put(self, part: Part, src: str) -> simpy.Event:
        ev = self.c.sim.event()
        if self.try_put(part, src):
            ev.succeed()
        else:
            self.putters.append((ev, part, src))
            self.c.entry_changed()
        return ev

    def cancel_put(self, event: simpy.Event) -> bool:
        for i, (ev, _, _) in enumerate(self.putters):
            if ev is event:
                del self.putters[i]
                return True
        return False

    def parts_in(self) -> int:
        return self.n_in


@register_node_kind
class Conveyor(EquipmentNode):
    """See the module docstring."""

    kind = "conveyor"
    config_type = ConveyorConfig
    config: ConveyorConfig

    def __init__(self, sim: Simulation, config: ConveyorConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx, n_servers=1)
        self.capacity = config.capacity
        self.transit = config.transit_s
        self.gap = config.pitch_m / config.speed_m_per_s
        self._eps = 1e-9 * max(1.0, self.transit)
        self.items: deque[_Item] = deque()
        self.tau = 0.0  # seconds of belt motion so far
        self.tau_at = 0.0
        self.blocked_stops_belt = False
        self.last_enter_tau = -math.inf
        self.last_exit_tau = -math.inf
        self._inlet = _BeltInlet(self)
        self.inlet = self._inlet
        self._arrival: simpy.Event | None = None
        self._timer_pending = False
        self.load = TimeWeighted(0.0)
        self.wait_sum = 0.0
        self.wait_n = 0

    def make_server(self, index: int) -> Server:
        srv = _BeltServer(self, index)
        srv.conveyor = self
        return srv

    # -- belt motion ---------------------------------------------------------
    @property
    def running(self) -> bool:
        """Whether the belt moves now."""
        return not self.servers[0].stopped and not self.blocked_stops_belt

    def tau_now(self) -> float:
        """Seconds of belt motion up to now."""
        if self.running:
            return self.tau + (self.sim.now - self.tau_at)
        return self.tau

    def sync(self) -> None:
        """Book belt motion up to now (before the belt starts or stops)."""
        self.tau = self.tau_now()
        self.tau_at = self.sim.now

    # -- entrance ------------------------------------------------------------
    def entry_free(self) -> bool:
        if len(self.items) >= self.capacity:
            return False
        return self.tau_now() - self.last_enter_tau >= self.gap - self._eps

    def place(self, part: Part, src: str) -> None:
        rec = self.sim.recorder
        if part.entered is None:
            rec.enter(part)
        self._inlet.n_in += 1
        rec.log("arrive", self.path, part.id, src)
        tau = self.tau_now()
        self.items.append(_Item(part, tau, self.sim.now))
        self.last_enter_tau = tau
        self.load.add(1, self.sim.now)
        if self._arrival is not None and not self._arrival.triggered:
            self._arrival.succeed()

    def entry_changed(self) -> None:
        """Admit waiting producers now, or wake up when the next pitch is free."""
        putters = self._inlet.putters
        while putters and self.entry_free():
            ev, part, src = putters.popleft()
            self.place(part, src)
            ev.succeed()
        if not putters or len(self.items) >= self.capacity or not self.running or self._timer_pending:
            return
        dt = max(self.last_enter_tau + self.gap - self.tau_now(), 0.0)
        self._timer_pending = True
        timer = self.sim.timeout(dt)
        timer.callbacks.append(self._timer)

    def _timer(self, _: simpy.Event) -> None:
        self._timer_pending = False
        self.entry_changed()

    # -- exit ----------------------------------------------------------------
    def _ready_tau(self, item: _Item) -> float:
        ready = item.tau_enter + self.transit
        if self.config.accumulating:
            ready = max(ready, self.last_exit_tau + self.gap)
        return ready

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        env = self.sim.env
        while True:
            if server.stopped:
                yield from server.wait_ready()
                continue
            if not self.items:
                server.set_activity(State.STARVED)
                self._arrival = env.event()
                server.phase = Phase.OTHER
                try:
                    yield self._arrival
                except Interrupt:
                    server.clear_interrupt()
                server.phase = Phase.IDLE
                continue
            server.set_activity(State.PRODUCTIVE)
            head = self.items[0]
            dt = self._ready_tau(head) - self.tau_now()
            if dt > self._eps:
                server.phase = Phase.OTHER
                try:
                    yield env.timeout(dt)
                except Interrupt:
                    server.clear_interrupt()
                    continue
                server.phase = Phase.IDLE
            part = head.part
            assert self.router is not None
            dest = self.router(part)
            inlet = dest.inlet
            assert inlet is not None
            if not inlet.try_put(part, self.path):
                if not self.config.accumulating:
                    self.sync()
                    self.blocked_stops_belt = True
                yield from server.deliver(part, dest)
                if not self.config.accumulating:
                    self.sync()
                    self.blocked_stops_belt = False
            self.items.popleft()
            self.last_exit_tau = self.tau_now()
            now = env.now
            self.load.add(-1, now)
            self.wait_sum += max(0.0, now - head.t_enter - self.transit)
            self.wait_n += 1
            self.n_out += 1
            self.entry_changed()

    # -- statistics ----------------------------------------------------------
    def queue_stats(self) -> tuple[float, float, int]:
        return self.load.area, self.wait_sum, self.wait_n

    def reset(self, now: float) -> None:
        super().reset(now)
        self.load.reset(now)
        self.wait_sum = 0.0
        self.wait_n = 0
        self._inlet.n_in = 0

    def close(self, now: float) -> None:
        super().close(now)
        self.load.close(now)


@register_fault_kind
class ConveyorStop(FaultKind):
    """The belt stops (an emergency stop, a jammed part on the belt) for ``duration``: the
    parts on it stay where they are and the conveyor is down; no crew is needed."""

    name = "conveyor-stop"
    description = "The belt stops for `duration`; parts stay on it."
    target = "conveyor"

    def accepts(self, entity: Any) -> bool:
        return isinstance(entity, Conveyor)

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        done = breakdown(entity.servers[0], duration_s, mode="belt-stop", policy="resume")
        return Injected(done, (entity.path,))

"""Manual stations: work that needs an operator from a shared pool.

An operator pool (``[operators.<name>]``) has ``size`` people and, optionally, a
shift ``calendar``; a manual station names its pool. Each operation takes an
operator for its whole process time (the server is starved while it waits for
one) and releases them before the part is handed on. Stations of a pool with a
calendar are off shift when the pool is (unless they have their own calendar).
Useful to compare robots with manual labour under the same arrivals.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, Literal, cast

import simpy
from pydantic import Field
from simpy.resources.resource import Request

from ...config import Config, Dist, Name, Probability, Units
from ...sim.part import Part
from ...sim.simulation import Simulation
from ...sim.states import State
from ..core.control import begin_operation
from ..core.downtime import start_calendar
from ..core.node import BuildContext, EquipmentConfig, EquipmentNode, register_node_kind
from ..core.queues import Queue
from ..core.server import Server

__all__ = ["Manual", "ManualConfig", "OperatorPoolConfig", "Rework", "ReworkConfig"]


def _cancel_request(ev: simpy.Event) -> None:
    cast(Request, ev).cancel()


class OperatorPoolConfig(Config):
    """A pool of operators (``[operators.<name>]``)."""

    doc_title = "operator pool"

    size: Units = Field(description="Number of operators.")
    calendar: Name | None = Field(None, description="Shift calendar of the pool (`[calendars.<name>]`).")


class ManualConfig(EquipmentConfig):
    """A manual station (`kind = "manual"`)."""

    doc_title = "manual"

    kind: Literal["manual"] = "manual"
    process: Dist = Field(description="Process time per part, seconds (distribution).")
    operators: Name = Field(description="Operator pool (`[operators.<name>]`).")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        return [*super().references(), (("operators",), "operators", self.operators)]


@register_node_kind
class Manual(EquipmentNode):
    """See the module docstring."""

    kind = "manual"
    config_type = ManualConfig
    config: ManualConfig

    def __init__(self, sim: Simulation, config: ManualConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        self.queue = Queue(sim, self.path, config.queue_capacity)
        self.inlet = self.queue
        self._process = config.process.sampler(sim.stream(f"{self.path}/process"))
        pools: dict[str, simpy.Resource] = ctx.extras["operators"]
        self.pool = pools[config.operators]

    def start(self) -> None:
        super().start()
        pool_cfg: OperatorPoolConfig = self.ctx.extras["operator_configs"][self.config.operators]
        if self.config.calendar is None and pool_cfg.calendar is not None:
            start_calendar(self.servers, self.ctx.calendars[pool_cfg.calendar], pool_cfg.calendar)

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        log = self.sim.recorder.log
        pool = self.pool
        while True:
            part = yield from server.acquire(self.queue)
            server.part = part
            if self.controller is not None:
                yield from begin_operation(self, server, part)
            req = cast(Request, (yield from server.wait_for(pool.request, _cancel_request, State.STARVED)))
            log("start", server.path, part.id, "")
            ok = yield from server.work(part, self._process())
            pool.release(req)
            if self.controller is not None:
                self.controller.completed(self, server, part, ok)
            if ok and self.finish(part):
                self.apply_quality(part)
                assert self.router is not None
                yield from server.deliver(part, self.router(part))
                self.n_out += 1
            server.part = None

    def finish(self, part: Part) -> bool:
        """Hook after the work on ``part``: ``False`` if it does not go on (scrapped)."""
        return True


class ReworkConfig(ManualConfig):
    """A rework station (`kind = "rework"`): an operator repairs rejected units."""

    doc_title = "rework"

    kind: Literal["rework"] = "rework"  # type: ignore[assignment]
    repair_yield: Probability = Field(0.9, description="Probability that a defective unit is repaired.")


@register_node_kind
class Rework(Manual):
    """A manual station that repairs: a defective unit comes out good with probability
    ``repair_yield`` and is scrapped otherwise; a good unit (a false reject) is
    passed on unchanged."""

    kind = "rework"
    config_type = ReworkConfig  # type: ignore[assignment]
    config: ReworkConfig

    def __init__(self, sim: Simulation, config: ReworkConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        self._repair = sim.stream(f"{self.path}/repair")
        self.n_repaired = 0

    def finish(self, part: Part) -> bool:
        if not part.defective:
            return True
        if self._repair.random() < self.config.repair_yield:
            part.defects = 0
            self.n_repaired += 1
            return True
        self.scrap(part, "not repairable")
        return False

"""Plant-wide computers: order entry, shop-floor control, machine files, material, quality.

* **Order entry** (at headquarters) takes customer orders — one pager each, with
  options drawn from the product's order mix — and sends them to shop-floor
  control.
* **Shop-floor control** (MRP) turns each order into a work order with a serial
  number, and after its release time releases it to the area controllers. It
  keeps the orders, updates their work orders from the areas' production
  reports (started, shipped), and knows when each was shipped. When an order's
  unit is scrapped it is rebuilt: a new work order and serial number for the
  same order, released at once.
* The **program server** (the machine files) answers program requests with
  the program's image.
* The **material computer** sends a material handler with a full reel or
  magazine when a cell asks; ``handlers`` of them work at once.
* The **quality computer** and **listeners** (line supervisor, planning) count
  what they are told: quality results, status reports, performance reports.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import simpy
from pydantic import Field

from ..config import Dist, Name, PositiveCount, PositiveSeconds, Units
from ..network.bus import Delivery
from ..network.messages import (
    Alarm,
    CustomerOrder,
    InventoryUpdate,
    MaterialRequest,
    OperationComplete,
    OperationStart,
    ProductionPerformance,
    ProgramDownload,
    ProgramRequest,
    QualityResult,
    WorkOrderRelease,
)
from ..sim.distributions import Fixed
from ..sim.simulation import Simulation
from .computers import CimContext, Computer, ComputerConfig, register_computer_kind
from .machine_files import MissingProgram

__all__ = [
    "ListenerComputer",
    "ListenerConfig",
    "MaterialComputer",
    "MaterialConfig",
    "OrderEntryComputer",
    "OrderEntryConfig",
    "OrderRecord",
    "ProgramServer",
    "ProgramServerConfig",
    "QualityComputer",
    "QualityConfig",
    "ShopFloorComputer",
    "ShopFloorConfig",
]


def _ref(key: str, value: str | None) -> list[tuple[tuple[str | int, ...], str, str]]:
    return [((key,), "computer", value)] if value is not None else []


class OrderEntryConfig(ComputerConfig):
    """Order entry (`kind = "order-entry"`): customer orders, one unit each."""

    doc_title = "order entry"

    kind: Literal["order-entry"] = "order-entry"
    send_to: Name = Field(description="The shop-floor computer.")
    interarrival: Dist = Field(description="Time between orders, seconds (distribution).")
    promise: PositiveSeconds = Field(7200.0, description="Promised order-to-ship time, seconds (the due date).")
    limit: PositiveCount | None = Field(None, description="Stop after this many orders.")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        return [*super().references(), *_ref("send_to", self.send_to)]


@register_computer_kind
class OrderEntryComputer(Computer):
    """See the module docstring."""

    kind = "order-entry"
    config_type = OrderEntryConfig
    config: OrderEntryConfig

    def __init__(self, sim: Simulation, config: OrderEntryConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.n_orders = 0

    def start(self) -> None:
        super().start()
        self.sim.process(self._orders())

    def _variant(self, rngs: dict[str, np.random.Generator]) -> str:
        values = []
        for opt in self.product.options:
            u = rngs[opt.name].random()
            cum = np.cumsum(opt.mix)
            values.append(opt.values[min(int(np.searchsorted(cum, u, side="right")), len(opt.values) - 1)])
        return "-".join(values)

    def _orders(self) -> Generator[simpy.Event, Any, None]:
        cfg = self.config
        ia = cfg.interarrival.sampler(self.sim.stream(f"{self.path}/interarrival"))
        rngs = {o.name: self.sim.stream(f"{self.path}/options/{o.name}") for o in self.product.options}
        limit = math.inf if cfg.limit is None else cfg.limit
        while self.n_orders < limit:
            yield self.sim.timeout(ia())
            self.n_orders += 1
            now = self.sim.now
            order = CustomerOrder(
                order_id=f"ORD-{self.n_orders:06d}",
                variant=self._variant(rngs),
                options=(),
                placed_s=now,
                due_s=now + cfg.promise,
            )
            if self.up:
                self.send(cfg.send_to, order)


@dataclass
class OrderRecord:
    """What shop-floor control knows of one order."""

    order_id: str
    variant: str
    placed_s: float
    due_s: float
    received_s: float
    work_order: str = ""
    serial: str = ""
    released_s: float = math.nan
    started_s: float = math.nan
    completed_s: float = math.nan
    status: str = "received"
    rebuilds: int = 0


class ShopFloorConfig(ComputerConfig):
    """Shop-floor control (`kind = "shopfloor"`): MRP, work orders, their release and updates."""

    doc_title = "shop-floor control"

    kind: Literal["shopfloor"] = "shopfloor"
    areas: list[Name] = Field(description="Area controllers that get every work order release.")
    release: Dist = Field(
        default_factory=lambda: Fixed(60.0), description="Time from an order to the release of its work order, seconds."
    )
    final_area: Name | None = Field(None, description="Area whose completion means shipped (default: the last one).")
    mes: Name | None = Field(None, description="The MES computer that gets a copy of every release.")
    serial_prefix: str = Field("S", description="Prefix of serial numbers.")
    planning: Name | None = Field(
        None, description="Production planning: gets a production-performance report every `report_every`."
    )
    report_every: PositiveSeconds = Field(3600.0, description="Period of the reports to planning, seconds.")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        refs = super().references()
        refs += [(("areas", i), "computer", a) for i, a in enumerate(self.areas)]
        return refs + _ref("mes", self.mes) + _ref("final_area", self.final_area) + _ref("planning", self.planning)


@register_computer_kind
class ShopFloorComputer(Computer):
    """See the module docstring."""

    kind = "shopfloor"
    config_type = ShopFloorConfig
    config: ShopFloorConfig

    def __init__(self, sim: Simulation, config: ShopFloorConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.orders: dict[str, OrderRecord] = {}
        self.by_wo: dict[str, OrderRecord] = {}
        self._release_delay = config.release.sampler(sim.stream(f"{self.path}/release"))
        self.n_work_orders = 0
        self.n_rebuilds = 0
        self.n_shipped = 0
        self.n_scrapped = 0
        self._final = config.final_area or (config.areas[-1] if config.areas else "")

    def start(self) -> None:
        super().start()
        if self.config.planning is not None:
            self.sim.process(self._reports(self.config.planning))

    def _reports(self, planning: str) -> Generator[simpy.Event, Any, None]:
        last_shipped, last_scrapped, t0 = 0, 0, self.sim.now
        while True:
            yield self.sim.timeout(self.config.report_every)
            if self.up:
                report = ProductionPerformance(
                    source=self.path,
                    period_start_s=t0,
                    period_end_s=self.sim.now,
                    produced=self.n_shipped - last_shipped,
                    scrapped=self.n_scrapped - last_scrapped,
                )
                self.send(planning, report)
                last_shipped, last_scrapped, t0 = self.n_shipped, self.n_scrapped, self.sim.now

    def on_message(self, delivery: Delivery) -> None:
        msg = delivery.message
        if isinstance(msg, CustomerOrder):
            if msg.order_id in self.orders:
                return
            rec = OrderRecord(msg.order_id, msg.variant, msg.placed_s, msg.due_s, self.sim.now)
            self._new_work_order(rec)
            self.orders[msg.order_id] = rec
            self.sim.process(self._release_later(rec))
        elif isinstance(msg, OperationStart):
            started = self.by_wo.get(msg.work_order_id)
            if started is not None and started.work_order == msg.work_order_id and math.isnan(started.started_s):
                started.started_s = msg.t_s
                started.status = "in-process"
        elif isinstance(msg, OperationComplete):
            done = self.by_wo.get(msg.work_order_id)
            if done is None or done.work_order != msg.work_order_id:
                return  # an earlier work order of a rebuilt order
            rec = done
            if msg.result == "scrap":
                self.n_scrapped += 1
                self._rebuild(rec)
            elif msg.operation == f"area:{self._final}":
                self.n_shipped += 1
                rec.status = "shipped"
                rec.completed_s = msg.t_s
            elif rec.status == "released":
                rec.status = "in-process"

    def _new_work_order(self, rec: OrderRecord) -> None:
        """Give ``rec`` its next work order and serial number."""
        self.n_work_orders += 1
        n = self.n_work_orders
        rec.work_order = f"WO-{n:06d}"
        rec.serial = f"{self.config.serial_prefix}{n:06d}"
        self.by_wo[rec.work_order] = rec

    def _rebuild(self, rec: OrderRecord) -> None:
        """The order's unit was scrapped: release a new work order for it at once."""
        rec.rebuilds += 1
        self.n_rebuilds += 1
        self.sim.recorder.log("rebuild", self.path, -1, f"{rec.order_id} {rec.work_order}")
        self._new_work_order(rec)
        rec.started_s = math.nan
        self._release(rec)

    def _release_later(self, rec: OrderRecord) -> Generator[simpy.Event, Any, None]:
        yield self.sim.timeout(self._release_delay())
        self._release(rec)

    def _release(self, rec: OrderRecord) -> None:
        rec.released_s = self.sim.now
        rec.status = "released"
        release = WorkOrderRelease(
            work_order_id=rec.work_order,
            order_id=rec.order_id,
            variant=rec.variant,
            process_plan=self.product.name,
            released_s=rec.released_s,
            serial=rec.serial,
            placed_s=rec.placed_s,
        )
        for area in self.config.areas:
            self.send(area, release)
        if self.config.mes is not None:
            self.send(self.config.mes, release)

    def order_rows(self) -> list[dict[str, Any]]:
        """One row per order (the orders table)."""
        return [
            {
                "order_id": r.order_id,
                "work_order": r.work_order,
                "serial": r.serial,
                "variant": r.variant,
                "placed_s": r.placed_s,
                "due_s": r.due_s,
                "received_s": r.received_s,
                "released_s": r.released_s,
                "started_s": r.started_s,
                "reported_s": r.completed_s,
                "status": r.status,
                "rebuilds": r.rebuilds,
            }
            for r in self.orders.values()
        ]


class ProgramServerConfig(ComputerConfig):
    """The machine files server (`kind = "program-server"`)."""

    doc_title = "program server"

    kind: Literal["program-server"] = "program-server"


@register_computer_kind
class ProgramServer(Computer):
    """See the module docstring."""

    kind = "program-server"
    config_type = ProgramServerConfig
    config: ProgramServerConfig

    def __init__(self, sim: Simulation, config: ProgramServerConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.n_served = 0

    def on_message(self, delivery: Delivery) -> None:
        msg = delivery.message
        if not isinstance(msg, ProgramRequest):
            return
        requester = delivery.header.source.removeprefix("cim/")
        try:
            prog = self.ctx.machine_files.program(msg.device, msg.program_id)
        except MissingProgram as exc:
            self.send(
                requester,
                Alarm(source=self.path, severity="critical", code="no-program", text=str(exc), t_s=self.sim.now),
            )
            return
        self.n_served += 1
        self.send(
            requester,
            ProgramDownload(
                device=prog.device,
                program_id=prog.program,
                version=prog.version,
                size_bytes=prog.size_bytes,
                checksum=f"{prog.device}:{prog.program}:v{prog.version}",
            ),
        )

    def stats(self) -> dict[str, Any]:
        return {**super().stats(), "served": self.n_served}


class MaterialConfig(ComputerConfig):
    """Material handling (`kind = "material"`): brings full reels and magazines when asked."""

    doc_title = "material computer"

    kind: Literal["material"] = "material"
    handling: Dist = Field(description="Time from a request to the refill in the feeder, seconds.")
    handlers: Units = Field(2, description="Material handlers working at once.")
    mes: Name | None = Field(None, description="The MES computer that gets an inventory update per refill.")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        return [*super().references(), *_ref("mes", self.mes)]


@register_computer_kind
class MaterialComputer(Computer):
    """See the module docstring."""

    kind = "material"
    config_type = MaterialConfig
    config: MaterialConfig

    def __init__(self, sim: Simulation, config: MaterialConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.handlers = simpy.Resource(sim.env, capacity=config.handlers)
        self._handling = config.handling.sampler(sim.stream(f"{self.path}/handling"))
        self.n_requests = 0
        self._open: set[str] = set()

    def on_message(self, delivery: Delivery) -> None:
        msg = delivery.message
        if isinstance(msg, MaterialRequest) and msg.location not in self._open:
            self._open.add(msg.location)
            self.n_requests += 1
            self.sim.process(self._bring(msg, delivery.header.source.removeprefix("cim/")))

    def _bring(self, msg: MaterialRequest, requester: str) -> Generator[simpy.Event, Any, None]:
        with self.handlers.request() as req:
            yield req
            yield self.sim.timeout(self._handling())
        self._open.discard(msg.location)
        update = InventoryUpdate(
            location=msg.location, part_number=msg.part_number, lot="", delta=msg.quantity, reason="refill"
        )
        self.send(requester, update)
        if self.config.mes is not None:
            self.send(self.config.mes, update)

    def stats(self) -> dict[str, Any]:
        return {**super().stats(), "requests": self.n_requests}


class QualityConfig(ComputerConfig):
    """The quality computer (`kind = "quality"`): counts inspection and test results."""

    doc_title = "quality computer"

    kind: Literal["quality"] = "quality"


@register_computer_kind
class QualityComputer(Computer):
    """See the module docstring."""

    kind = "quality"
    config_type = QualityConfig
    config: QualityConfig

    def __init__(self, sim: Simulation, config: QualityConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.results: dict[tuple[str, bool], int] = {}
        #: Per reporting computer (pretest stations): [components passed, components rejected].
        self.components: dict[str, list[int]] = {}

    def on_message(self, delivery: Delivery) -> None:
        msg = delivery.message
        if isinstance(msg, QualityResult):
            key = (msg.station, msg.passed)
            self.results[key] = self.results.get(key, 0) + 1
        elif isinstance(msg, ProductionPerformance):
            counts = self.components.setdefault(msg.source, [0, 0])
            counts[0] += msg.produced
            counts[1] += msg.scrapped

    def stats(self) -> dict[str, Any]:
        passed = sum(n for (_, ok), n in self.results.items() if ok)
        failed = sum(n for (_, ok), n in self.results.items() if not ok)
        return {
            **super().stats(),
            "results_passed": passed,
            "results_failed": failed,
            "components_passed": sum(c[0] for c in self.components.values()),
            "components_rejected": sum(c[1] for c in self.components.values()),
        }


class ListenerConfig(ComputerConfig):
    """A computer that takes reports (`kind = "listener"`): the line supervisor, planning."""

    doc_title = "listener"

    kind: Literal["listener"] = "listener"


@register_computer_kind
class ListenerComputer(Computer):
    """See the module docstring."""

    kind = "listener"
    config_type = ListenerConfig
    config: ListenerConfig

    def __init__(self, sim: Simulation, config: ListenerConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.heard: dict[str, int] = {}

    def on_message(self, delivery: Delivery) -> None:
        t = delivery.message.TYPE
        self.heard[t] = self.heard.get(t, 0) + 1

    def stats(self) -> dict[str, Any]:
        return {**super().stats(), "reports": sum(self.heard.values())}

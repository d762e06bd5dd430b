"""Cell controllers: they run every device of a cell.

The seed's CIM paper: a cell controller "controls all devices of a cell: device
status, production rates, production quality, program download/upload per
production run". Here a cell controller

* receives a **dispatch** from its area controller for every work order: the
  operations of the cell's devices and their programs for the order's variant;
* before a device works on a unit (a pallet, identified by its bar code) it makes
  sure the program is there — downloading it from the program server over the
  network if the cell does not have it yet — and loaded into the device (a
  changeover when the device last ran another program); then it tells the device
  what to place (the process plan's items for the variant);
* starts the AS/RS on a work order (when it controls one and the dispatch asks
  for the ``load`` operation);
* counts production and reports each work order's passage through the cell to
  its area controller (``operation-start`` when the dispatch asks for it — the
  first cell of an area does —, ``operation-complete`` when the unit is done or
  scrapped), and what the cell's robots consumed, lot by lot, to the MES;
* reports every unit one of its devices scraps (a rework terminal, say, that
  has no operations of its own in the process plan) as ``operation-complete``
  with result ``scrap``;
* asks the material computer for a refill when a feeder runs low;
* every ``status_every`` seconds reads its devices' status and sends its area a
  ``status-report``: units done and scrapped, programs downloaded, and how many
  of its devices' servers are in each state (``productive``, ``starved``,
  ``down-in-repair``, ...); a device it finds down, or a feeder it finds jammed,
  is raised once as an ``alarm`` (code ``device-down`` or ``feeder-jam``, the
  path in its text) until it is back; so is what a device's motion controller
  reports (a URPP node its diagnosis declared faulty: ``urpp-node-declared``).

A device cannot start an operation until its cell controller has the work
order's dispatch and the program (it stays *starved* meanwhile): the controller
starts and holds its devices through that.

A crashed cell controller stops its devices; the dispatches it got are kept (on
disk) and it asks again for what was in flight.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any, Literal

import simpy
from pydantic import Field

from ..cells.core.control import ControlledDevice, Recipe
from ..cells.core.server import Server
from ..cells.feeding.components import Feeder
from ..cells.robotics.placer import Placer
from ..cells.special.asrs import Asrs
from ..config import Name, PositiveSeconds, Seconds
from ..network.bus import Delivery
from ..network.messages import (
    Alarm,
    ConsumptionReport,
    Dispatch,
    InventoryUpdate,
    MaterialRequest,
    OperationComplete,
    OperationStart,
    ProgramDownload,
    ProgramRequest,
    StatusReport,
)
from ..sim.part import Part
from ..sim.simulation import Simulation
from .computers import CimContext, Computer, ComputerConfig, register_computer_kind
from .fieldbus import DOWN, Fieldbus, FieldbusIo, fieldbus_of

__all__ = ["CellController", "CellControllerConfig"]


class CellControllerConfig(ComputerConfig):
    """A cell controller (`kind = "cell"`)."""

    doc_title = "cell controller"

    kind: Literal["cell"] = "cell"
    reports_to: Name | None = Field(None, description="Its area controller (production reports).")
    programs_from: Name | None = Field(None, description="The program server it downloads programs from.")
    mes: Name | None = Field(None, description="The MES computer that gets consumption reports.")
    material: Name | None = Field(None, description="The material computer that brings refills.")
    preload: bool = Field(False, description="Start with every program of its devices already downloaded.")
    status_every: PositiveSeconds | None = Field(
        None, description="Period of the status reports to `reports_to`, seconds (none: no reports)."
    )
    io_latency: Seconds = Field(
        0.0,
        description=(
            "Fieldbus latency between it and its devices, each way, seconds (0: instantaneous local I/O;"
            " > 0 lets an agent process run it in windows, see docs/network.md)."
        ),
    )

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        refs = super().references()
        for key in ("reports_to", "programs_from", "mes", "material"):
            value = getattr(self, key)
            if value is not None:
                refs.append(((key,), "computer", value))
        return refs


@dataclass
class _Order:
    dispatch: Dispatch
    consumed: list[tuple[str, str, int, int]] = field(default_factory=list)
    done_ops: set[str] = field(default_factory=set)
    scrapped: bool = False
    started: bool = False


@register_computer_kind
class CellController(Computer):
    """See the module docstring."""

    kind = "cell"
    config_type = CellControllerConfig
    config: CellControllerConfig

    def __init__(self, sim: Simulation, config: CellControllerConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.orders: dict[str, _Order] = {}
        self.waiting: dict[str, simpy.Event] = {}  # work order -> fires on its dispatch
        self.library: set[str] = set()  # programs downloaded to the cell
        self.downloads: dict[str, simpy.Event] = {}  # program -> fires when downloaded
        self.loaded: dict[str, str] = {}  # server path -> program loaded in the device
        self.material_waits: dict[str, simpy.Event] = {}  # feeder path -> fires on refill
        self.n_units = 0
        self.n_scrapped = 0
        self.n_downloads = 0
        #: Alarms raised and not cleared yet: (code, path).
        self.alarmed: set[tuple[str, str]] = set()
        self._ops = {d.name: self._op_of(d) for d in self.devices}
        self._asrs = next((d for d in self.devices if isinstance(d, Asrs)), None)
        #: Its fieldbus (``io_latency > 0``), else None: the I/O is instantaneous.
        self.fieldbus: Fieldbus | None = None
        if config.io_latency > 0:
            self.fieldbus = fieldbus_of(sim, ctx.bus, self.path, self.devices, config.io_latency)
            bus = self.fieldbus
            io = FieldbusIo(self, self.devices, lambda message: bus.send(DOWN, message))
            bus.controller = lambda source, seq, message: io.receive(message)
            self.io = io
        if config.preload:
            for device in self.devices:
                step = self.product.step_of(device.name) if ctx.product is not None else None
                if step is not None:
                    self.library |= {self.product.program(step.operation, v) for v in self.product.variants()}

    def start(self) -> None:
        super().start()
        if self.config.status_every is not None and self.config.reports_to is not None:
            self.sim.process(self._status(self.config.reports_to, self.config.status_every))

    def _status(self, dest: str, every: float) -> Generator[simpy.Event, Any, None]:
        lag = 0.0  # how long the last poll of the devices took (a fieldbus round trip)
        while True:
            yield self.sim.timeout(every - lag)
            lag = 0.0
            if not self.up:
                continue
            polled = self.sim.now
            servers, alarms = yield from self.io.read()
            lag = self.sim.now - polled
            if not self.up:  # it crashed while the devices answered
                continue
            counts = {"units": self.n_units, "scrapped": self.n_scrapped, "downloads": self.n_downloads}
            for label, n in servers.items():
                counts[label] = counts.get(label, 0) + n
            self.send(dest, StatusReport(source=self.path, state="up", t_s=self.sim.now, counts=counts))
            self._alarms(dest, alarms)

    def _alarms(self, dest: str, now: set[tuple[str, str]]) -> None:
        """Raise an alarm for each of ``now`` (device down, feeder jammed, motion controller's)
        that did not hold at the last poll."""
        for code, path in sorted(now - self.alarmed):
            self.send(dest, Alarm(source=self.path, severity="warning", code=code, text=path, t_s=self.sim.now))
        self.alarmed = now

    def _op_of(self, device: ControlledDevice) -> str | None:
        if self.ctx.product is None:
            return None
        step = self.ctx.product.step_of(device.name)
        return step.operation if step is not None else None

    # -- messages ------------------------------------------------------------
    def on_message(self, delivery: Delivery) -> None:
        msg = delivery.message
        if isinstance(msg, Dispatch):
            self._dispatched(msg)
        elif isinstance(msg, ProgramDownload):
            self.library.add(msg.program_id)
            self.n_downloads += 1
            ev = self.downloads.pop(msg.program_id, None)
            if ev is not None:
                ev.succeed()
        elif isinstance(msg, InventoryUpdate) and msg.reason == "refill":
            ev = self.material_waits.pop(msg.location, None)
            if ev is not None:
                ev.succeed()

    def _dispatched(self, msg: Dispatch) -> None:
        if msg.work_order_id in self.orders:
            return
        self.orders[msg.work_order_id] = _Order(msg)
        for program in msg.programs:
            self._fetch(program)
        ev = self.waiting.pop(msg.work_order_id, None)
        if ev is not None:
            ev.succeed()
        if self._asrs is not None and "load" in msg.operations:
            self.io.release(
                {"work_order": msg.work_order_id, "order": msg.order_id, "variant": msg.variant, "serial": msg.serial}
            )

    def _fetch(self, program: str) -> simpy.Event | None:
        """Make sure ``program`` is downloaded: None if it is, else the event of its download."""
        if program in self.library:
            return None
        ev = self.downloads.get(program)
        if ev is None:
            ev = self.downloads[program] = self.sim.event()
            source = self.config.programs_from
            if source is None:  # no program server: the cell's own disk
                self.library.add(program)
                del self.downloads[program]
                return None
            device = next((d.name for d in self.devices if self._program_device(d.name, program)), "")
            self.send(source, ProgramRequest(device=device, program_id=program))
        return ev

    def _program_device(self, device: str, program: str) -> bool:
        return self.ctx.machine_files.has(device, program)

    def on_restart(self, down_since: float) -> None:
        # Requests that were in flight when it crashed are asked again.
        for program in list(self.downloads):
            if self.config.programs_from is not None:
                device = next((d.name for d in self.devices if self._program_device(d.name, program)), "")
                self.send(self.config.programs_from, ProgramRequest(device=device, program_id=program))
        for location, _ in list(self.material_waits.items()):
            feeder = self._feeder_at(location)
            if feeder is not None and self.config.material is not None:
                self.send(self.config.material, self._material_request(feeder))

    # -- the devices' side (local I/O) ---------------------------------------
    def authorize(self, device: ControlledDevice, server: Server, part: Part) -> Recipe | simpy.Event:
        wo = part.attrs.get("work_order") if part.attrs else None
        return self.authorize_order(device, server, None if wo is None else str(wo))

    def authorize_order(self, device: ControlledDevice, server: Server, wo: str | None) -> Recipe | simpy.Event:
        """:meth:`authorize` for a unit of work order ``wo`` (None: a unit without one)."""
        op = self._ops.get(device.name)
        if op is None or wo is None:
            return Recipe()
        order = self.orders.get(wo)
        if order is not None:
            program = self.product.program(op, order.dispatch.variant)
            if program in self.library:
                return self._recipe(device, server, op, order, program)
        return self.sim.process(self._prepare(device, server, op, wo))

    def _prepare(
        self, device: ControlledDevice, server: Server, op: str, wo: str
    ) -> Generator[simpy.Event, Any, Recipe]:
        while wo not in self.orders:
            ev = self.waiting.get(wo)
            if ev is None:
                ev = self.waiting[wo] = self.sim.event()
            yield ev
        order = self.orders[wo]
        program = self.product.program(op, order.dispatch.variant)
        while program not in self.library:
            ev2 = self._fetch(program)
            if ev2 is not None:
                yield ev2
        return self._recipe(device, server, op, order, program)

    def _recipe(self, device: ControlledDevice, server: Server, op: str, order: _Order, program: str) -> Recipe:
        prog = self.ctx.machine_files.program(device.name, program)
        changeover = 0.0 if self.loaded.get(server.path) == program else prog.load
        self.loaded[server.path] = program
        items = self.product.items(op, order.dispatch.variant) if isinstance(device, Placer) else ()
        self._started(order)
        return Recipe(program, changeover, items, order.dispatch.work_order_id)

    def _started(self, order: _Order) -> None:
        """The unit's first operation in the cell starts (or, for a unit the AS/RS has just made,
        ends): report it when the dispatch asks for it."""
        if order.started:
            return
        order.started = True
        if order.dispatch.report_start and self.config.reports_to is not None:
            start = OperationStart(
                work_order_id=order.dispatch.work_order_id,
                device=self.path,
                operation=f"cell:{self.name}",
                t_s=self.sim.now,
            )
            self.send(self.config.reports_to, start)

    def completed(self, device: ControlledDevice, server: Server, part: Part, ok: bool) -> None:
        wo = part.attrs.get("work_order") if part.attrs else None
        if wo is None or self._ops.get(device.name) is None:
            return
        used = list(device.last_consumed.get(server.index, ()))  # placement robots, the AS/RS
        self.completed_order(device, str(wo), ok, used)

    def completed_order(
        self, device: ControlledDevice, wo: str, ok: bool, consumed: list[tuple[str, str, int, int]]
    ) -> None:
        """:meth:`completed` for a unit of work order ``wo``; ``consumed``: (part number, lot,
        units, defective) the operation used."""
        op = self._ops.get(device.name)
        order = self.orders.get(wo)
        if op is None or order is None:
            return
        self._started(order)
        order.consumed.extend(consumed)
        order.done_ops.add(op)
        if not ok:
            order.scrapped = True
        cell_ops = set(order.dispatch.operations)
        if order.done_ops >= cell_ops or not ok:
            self._unit_done(order, ok)

    def scrapped(self, device: ControlledDevice, part: Part, reason: str) -> None:
        wo = part.attrs.get("work_order") if part.attrs else None
        if wo is not None:
            self.scrapped_order(device, str(wo), reason)

    def scrapped_order(self, device: ControlledDevice, wo: str, reason: str) -> None:
        """:meth:`scrapped` for a unit of work order ``wo``."""
        order = self.orders.get(wo)
        if order is not None:
            order.scrapped = True
            op = self._ops.get(device.name)
            if op is not None and op not in order.done_ops:
                return  # in the middle of its operation: completed(ok=False) follows and reports it
            self._unit_done(order, False)
            return
        self.n_scrapped += 1
        if self.config.reports_to is not None:
            self.send(
                self.config.reports_to,
                OperationComplete(
                    work_order_id=str(wo),
                    device=self.path,
                    operation=f"cell:{self.name}",
                    t_s=self.sim.now,
                    result="scrap",
                ),
            )

    def _unit_done(self, order: _Order, ok: bool) -> None:
        d = order.dispatch
        now = self.sim.now
        self.n_units += 1
        if not ok:
            self.n_scrapped += 1
        if order.consumed and self.config.mes is not None:
            self.send(
                self.config.mes,
                ConsumptionReport(
                    work_order_id=d.work_order_id,
                    source=self.path,
                    part_numbers=tuple(c[0] for c in order.consumed),
                    lots=tuple(c[1] for c in order.consumed),
                    quantities=tuple(c[2] for c in order.consumed),
                    defects=tuple(c[3] for c in order.consumed),
                    t_s=now,
                ),
            )
        if self.config.reports_to is not None:
            self.send(
                self.config.reports_to,
                OperationComplete(
                    work_order_id=d.work_order_id,
                    device=self.path,
                    operation=f"cell:{self.name}",
                    t_s=now,
                    result="ok" if ok else "scrap",
                ),
            )
        del self.orders[d.work_order_id]

    # -- material ------------------------------------------------------------
    def _feeder_at(self, location: str) -> Feeder | None:
        for device in self.devices:
            for feeder in device.feeders.values():
                if feeder.path == location:
                    return feeder
        return None

    def _material_request(self, feeder: Feeder) -> MaterialRequest:
        return MaterialRequest(
            source=self.path, part_number=feeder.part, quantity=feeder.capacity, location=feeder.path
        )

    def request_material(self, device: ControlledDevice, feeder: Feeder) -> simpy.Event:
        """A feeder of ``device`` runs low: ask the material computer (or refill locally)."""
        ev = self.sim.event()
        if self.config.material is None:
            timer = self.sim.timeout(feeder.config.refill.sample(self.sim.stream(f"{feeder.path}/refill")))
            timer.callbacks.append(lambda _: _fire(ev))
            return ev
        self.material_waits[feeder.path] = ev
        self.send(self.config.material, self._material_request(feeder))
        return ev

    def stats(self) -> dict[str, Any]:
        row = super().stats()
        row["units"] = self.n_units
        row["downloads"] = self.n_downloads
        return row


def _fire(ev: simpy.Event) -> None:
    ev.succeed()

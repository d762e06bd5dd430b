"""Area controllers: they manage the cell controllers of an area.

On every work order the shop floor releases, an area controller sends each of
its cells a dispatch with the operations of that cell's devices (from the
process plan) and their programs for the order's variant; the first of them in
the process plan is asked to report the unit's start. It collects the cells'
reports and tells the shop floor (and the MES) when a work order has started in
the area (``operation-start``), has been through the whole area or was scrapped
in it (``operation-complete``). Every ``status_every`` seconds it sends the
line supervisor a status report with its counts, and what its cells' latest
status reports say: cells reporting, cells silent (no report for two periods:
down or cut off) and servers down in the cells that report.

Alarms are logged (event ``alarm``, info ``<code>:<path>``) and passed to the
supervisor: those its cells raise (a device down, a feeder jammed) and its own
``cell-silent`` alarm when a cell that used to report has been silent for two
periods (checked every ``status_every`` seconds), and a ``controller-lost`` alarm
(critical) as soon as the process of a cell controller run by an agent vanishes
(its zenoh liveliness token is gone).
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, Literal

import simpy
from pydantic import Field

from ..config import Name, PositiveSeconds
from ..network.bus import Delivery
from ..network.messages import Alarm, Dispatch, OperationComplete, OperationStart, StatusReport, WorkOrderRelease
from ..sim.simulation import Simulation
from .computers import CimContext, Computer, ComputerConfig, register_computer_kind

__all__ = ["AreaController", "AreaControllerConfig"]


class AreaControllerConfig(ComputerConfig):
    """An area controller (`kind = "area"`)."""

    doc_title = "area controller"

    kind: Literal["area"] = "area"
    cells: list[Name] = Field(description="Its cell controllers.")
    reports_to: Name = Field(description="The shop-floor computer.")
    mes: Name | None = Field(None, description="The MES computer that gets a copy of the area's reports.")
    supervisor: Name | None = Field(None, description="The line supervisor that gets status reports.")
    status_every: PositiveSeconds = Field(300.0, description="Period of status reports, seconds.")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        refs = super().references()
        refs += [(("cells", i), "computer", c) for i, c in enumerate(self.cells)]
        refs.append((("reports_to",), "computer", self.reports_to))
        for key in ("mes", "supervisor"):
            value = getattr(self, key)
            if value is not None:
                refs.append(((key,), "computer", value))
        return refs


@register_computer_kind
class AreaController(Computer):
    """See the module docstring."""

    kind = "area"
    config_type = AreaControllerConfig
    config: AreaControllerConfig

    def __init__(self, sim: Simulation, config: AreaControllerConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.open: dict[str, set[str]] = {}  # work order -> cells not done yet
        self.started: set[str] = set()  # open work orders that have started in the area
        self.n_released = 0
        self.n_started = 0
        #: The latest status report of each cell (by path): (when, its counts).
        self.cell_status: dict[str, tuple[float, dict[str, int]]] = {}
        self.n_done = 0
        self.n_scrapped = 0
        #: Cells found silent and not heard from since.
        self.silent: set[str] = set()
        #: Cells whose controller process vanished.
        self.lost: set[str] = set()
        self.n_alarms = 0

    def start(self) -> None:
        super().start()
        if self.config.supervisor is not None:
            self.sim.process(self._status())
        self.sim.process(self._watch_cells())
        self.ctx.bus.presence_hooks.append(self._vanished)

    def _vanished(self, path: str) -> None:
        """A cell controller's process is gone (its liveliness token vanished): it is
        marked silent and a critical ``controller-lost`` alarm is raised, once."""
        if path in {f"cim/{c}" for c in self.config.cells} and path not in self.lost:
            self.lost.add(path)
            self.silent.add(path)
            self._alarm("controller-lost", path, "critical")

    def _alarm(self, code: str, subject: str, severity: str = "warning") -> None:
        """Log an alarm about ``subject`` (a path) and pass it to the supervisor."""
        self.n_alarms += 1
        self.sim.recorder.log("alarm", self.path, -1, f"{code}:{subject}")
        if self.config.supervisor is not None:
            alarm = Alarm(source=self.path, severity=severity, code=code, text=subject, t_s=self.sim.now)
            self.send(self.config.supervisor, alarm)

    def _watch_cells(self) -> Generator[simpy.Event, Any, None]:
        """Every ``status_every``: a cell that has reported before and now has been silent for
        two periods (down, or cut off) raises a ``cell-silent`` alarm, once."""
        period = self.config.status_every
        while True:
            yield self.sim.timeout(period)
            if not self.up:
                continue
            horizon = self.sim.now - 2 * period
            for cell, (t, _) in sorted(self.cell_status.items()):
                if t < horizon and cell not in self.silent:
                    self.silent.add(cell)
                    self._alarm("cell-silent", cell, "critical")

    def _cell_ops(self, cell: str, variant: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
        comp = self.ctx.computers.get(cell)
        devices = comp.config.controls if comp is not None else []
        ops, programs = [], []
        for step in self.product.plan:
            if step.device in devices:
                ops.append(step.operation)
                programs.append(self.product.program(step.operation, variant))
        return tuple(ops), tuple(programs)

    def _first_cell(self) -> str | None:
        """The cell of the area that does the first operation of the process plan."""
        for step in self.product.plan:
            for cell in self.config.cells:
                comp = self.ctx.computers.get(cell)
                if comp is not None and step.device in comp.config.controls:
                    return cell
        return None

    def on_message(self, delivery: Delivery) -> None:
        msg = delivery.message
        if isinstance(msg, WorkOrderRelease):
            if msg.work_order_id in self.open:
                return
            self.n_released += 1
            waiting: set[str] = set()
            first = self._first_cell()
            for cell in self.config.cells:
                ops, programs = self._cell_ops(cell, msg.variant)
                if not ops:
                    continue
                waiting.add(f"cell:{cell}")
                self.send(
                    cell,
                    Dispatch(
                        work_order_id=msg.work_order_id,
                        cell=cell,
                        operations=ops,
                        programs=programs,
                        variant=msg.variant,
                        serial=msg.serial,
                        order_id=msg.order_id,
                        report_start=cell == first,
                    ),
                )
            self.open[msg.work_order_id] = waiting
        elif isinstance(msg, StatusReport) and msg.state == "up":
            self.cell_status[msg.source] = (msg.t_s, dict(msg.counts))
            self.silent.discard(msg.source)
        elif isinstance(msg, Alarm):
            self._alarm(msg.code, msg.text, msg.severity)
        elif isinstance(msg, OperationStart) and msg.work_order_id in self.open:
            if msg.work_order_id in self.started:
                return
            self.started.add(msg.work_order_id)
            self.n_started += 1
            start = OperationStart(
                work_order_id=msg.work_order_id, device=self.path, operation=f"area:{self.name}", t_s=msg.t_s
            )
            self.send(self.config.reports_to, start)
            if self.config.mes is not None:
                self.send(self.config.mes, start)
        elif isinstance(msg, OperationComplete) and msg.result == "scrap" and msg.work_order_id not in self.open:
            # scrapped after it was through the area (at an inspection's rework station): pass it on
            report = OperationComplete(
                work_order_id=msg.work_order_id,
                device=self.path,
                operation=f"area:{self.name}",
                t_s=self.sim.now,
                result="scrap",
            )
            self.n_scrapped += 1
            self.send(self.config.reports_to, report)
            if self.config.mes is not None:
                self.send(self.config.mes, report)
        elif isinstance(msg, OperationComplete) and msg.work_order_id in self.open:
            waiting = self.open[msg.work_order_id]
            waiting.discard(msg.operation)
            if msg.result == "scrap" or not waiting:
                del self.open[msg.work_order_id]
                self.started.discard(msg.work_order_id)
                if msg.result == "scrap":
                    self.n_scrapped += 1
                else:
                    self.n_done += 1
                report = OperationComplete(
                    work_order_id=msg.work_order_id,
                    device=self.path,
                    operation=f"area:{self.name}",
                    t_s=self.sim.now,
                    result=msg.result,
                )
                self.send(self.config.reports_to, report)
                if self.config.mes is not None:
                    self.send(self.config.mes, report)

    def _status(self) -> Generator[simpy.Event, Any, None]:
        assert self.config.supervisor is not None
        while True:
            yield self.sim.timeout(self.config.status_every)
            if self.up:
                report = StatusReport(source=self.path, state="up", t_s=self.sim.now, counts=self.status_counts())
                self.send(self.config.supervisor, report)

    def status_counts(self) -> dict[str, int]:
        """What its status report says now: work orders, and its cells' latest reports
        (a cell whose last report is older than two periods is *silent*: down, or cut off)."""
        horizon = self.sim.now - 2 * self.config.status_every
        fresh = [c for t, c in self.cell_status.values() if t >= horizon]
        return {
            "released": self.n_released,
            "started": self.n_started,
            "in_process": len(self.started),
            "done": self.n_done,
            "cells_reporting": len(fresh),
            "cells_silent": len(self.cell_status) - len(fresh),
            "servers_down": sum(c.get("down-in-repair", 0) + c.get("down-waiting-repair", 0) for c in fresh),
            "scrapped": self.n_scrapped,
            "open": len(self.open),
        }

"""Computers of inspection, test and pretest stations.

* An **inspection computer** (`kind = "inspect"`) runs a vision or test station:
  before each unit it loads the program for the unit's variant (read from the
  pallet's bar code: ``RF-{band}`` tunes the test to the band) — a changeover
  when the program changes — and after each inspection it sends the result to
  every computer in ``reports_to`` (in the Bandit line the quality computer and
  the MES).
* A **pretest computer** (`kind = "pretest"`) runs pretest stations and every
  ``report_every`` seconds reports how many components passed and how many were
  rejected.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, Literal

import simpy
from pydantic import Field

from ..cells.core.control import ControlledDevice, Recipe
from ..cells.core.server import Server
from ..cells.special.pretest import Pretest
from ..config import Name, PositiveSeconds
from ..network.messages import ProductionPerformance, QualityResult
from ..sim.part import Part
from ..sim.simulation import Simulation
from .computers import CimContext, Computer, ComputerConfig, register_computer_kind

__all__ = ["InspectComputer", "InspectConfig", "PretestComputer", "PretestComputerConfig"]


class InspectConfig(ComputerConfig):
    """An inspection or test computer (`kind = "inspect"`)."""

    doc_title = "inspection computer"

    kind: Literal["inspect"] = "inspect"
    reports_to: list[Name] = Field(default_factory=list, description="Computers that get every result.")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        return [*super().references(), *((("reports_to", i), "computer", r) for i, r in enumerate(self.reports_to))]


@register_computer_kind
class InspectComputer(Computer):
    """See the module docstring."""

    kind = "inspect"
    config_type = InspectConfig
    config: InspectConfig

    def __init__(self, sim: Simulation, config: InspectConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.loaded: dict[str, str] = {}
        self.n_results = 0

    def authorize(self, device: ControlledDevice, server: Server, part: Part) -> Recipe | simpy.Event:
        step = self.product.step_of(device.name)
        variant = part.attrs.get("variant") if part.attrs else None
        if step is None or variant is None:
            return Recipe()
        program = self.product.program(step.operation, str(variant))
        prog = self.ctx.machine_files.program(device.name, program)
        changeover = 0.0 if self.loaded.get(server.path) == program else prog.load
        self.loaded[server.path] = program
        return Recipe(program, changeover, (), str(part.attrs.get("work_order", "")) if part.attrs else "")

    def inspected(self, device: ControlledDevice, part: Part, outcome: str) -> None:
        step = self.product.step_of(device.name)
        wo = str(part.attrs.get("work_order", "")) if part.attrs else ""
        result = QualityResult(
            work_order_id=wo,
            station=device.name,
            test=step.operation if step is not None else device.name,
            passed=outcome in ("passed", "escaped"),
            t_s=self.sim.now,
            result=outcome,
        )
        self.n_results += 1
        for dest in self.config.reports_to:
            self.send(dest, result)


class PretestComputerConfig(ComputerConfig):
    """A pretest computer (`kind = "pretest"`)."""

    doc_title = "pretest computer"

    kind: Literal["pretest"] = "pretest"
    reports_to: list[Name] = Field(default_factory=list, description="Computers that get the periodic reports.")
    report_every: PositiveSeconds = Field(900.0, description="Period of the pretest reports, seconds.")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        return [*super().references(), *((("reports_to", i), "computer", r) for i, r in enumerate(self.reports_to))]


@register_computer_kind
class PretestComputer(Computer):
    """See the module docstring."""

    kind = "pretest"
    config_type = PretestComputerConfig
    config: PretestComputerConfig

    def start(self) -> None:
        super().start()
        if self.config.reports_to:
            self.sim.process(self._reports())

    def _reports(self) -> Generator[simpy.Event, Any, None]:
        last = dict.fromkeys(("passed", "rejected"), 0)
        t0 = self.sim.now
        while True:
            yield self.sim.timeout(self.config.report_every)
            outcomes: dict[str, int] = {}
            for device in self.devices:
                if isinstance(device, Pretest):
                    for k, v in device.totals.items():
                        outcomes[k] = outcomes.get(k, 0) + v
            passed = outcomes.get("passed", 0) + outcomes.get("escaped", 0)
            rejected = outcomes.get("detected", 0) + outcomes.get("false_reject", 0)
            if not self.up:
                continue  # the counts carry over to the next report
            report = ProductionPerformance(
                source=self.path,
                period_start_s=t0,
                period_end_s=self.sim.now,
                produced=passed - last["passed"],
                scrapped=rejected - last["rejected"],
            )
            for dest in self.config.reports_to:
                self.send(dest, report)
            last = {"passed": passed, "rejected": rejected}
            t0 = self.sim.now

"""The flexible workcell's host computer and its vision computer.

The seed: "Above the conveyance system a vision processor recognizes the part
and informs the host computer. The host computer then sends the information to
the feeding robot on how to pick the part and then how to orient it".

* The **vision computer** controls the vision station. For every part it
  inspects it sends a ``quality-result`` (test ``recognition``) to the host over
  the bus.
* The **host** controls the feeding robot (its ``pickers``) and the manual
  identification station. The robot may pick a part only once the host knows
  what it is — from the vision computer's message, or from the operator who
  identified an unrecognised part at the identification station (the host's
  own terminal, local I/O). The host then loads the pick program for that part
  type from the machine files into the robot (a changeover when the program
  changes). A part type without a program is refused when the scenario is
  loaded.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

import simpy
from pydantic import Field

from ..cells.core.control import ControlledDevice, Recipe
from ..cells.core.server import Server
from ..config import Name
from ..network.bus import Delivery
from ..network.messages import QualityResult
from ..sim.part import Part
from ..sim.simulation import Simulation
from .computers import CimContext, Computer, ComputerConfig, register_computer_kind

__all__ = ["HostComputer", "HostConfig", "VisionComputer", "VisionComputerConfig", "part_ref"]


def part_ref(part: Part) -> str:
    """How messages refer to a single part (``part-<id>``)."""
    return f"part-{part.id}"


class HostConfig(ComputerConfig):
    """The cell host (`kind = "host"`): tells its pickers how to pick each recognised part."""

    doc_title = "host computer"

    kind: Literal["host"] = "host"
    pickers: list[Name] = Field(
        default_factory=list,
        description="Devices among `controls` that may pick a part only once it is identified.",
    )

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        refs = super().references()
        refs += [(("pickers", i), "controlled", p) for i, p in enumerate(self.pickers)]
        return refs

    def programs_needed(self, arriving: Mapping[str, set[str]]) -> list[tuple[str, str, tuple[str | int, ...]]]:
        return [(d, t, ("pickers", i)) for i, d in enumerate(self.pickers) for t in sorted(arriving.get(d, set()))]


@register_computer_kind
class HostComputer(Computer):
    """See the module docstring."""

    kind = "host"
    config_type = HostConfig
    config: HostConfig

    def __init__(self, sim: Simulation, config: HostConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.known: dict[str, str] = {}  # part ref -> identified type
        self.waiting: dict[str, tuple[simpy.Event, ControlledDevice, Server]] = {}
        self.loaded: dict[str, str] = {}  # server path -> program
        self._pickers = set(config.pickers)
        self.n_identified = 0

    def _identified(self, ref: str, ptype: str) -> None:
        self.n_identified += 1
        waiting = self.waiting.pop(ref, None)
        if waiting is None:
            self.known[ref] = ptype  # the part has not reached its picker yet
            return
        done, device, server = waiting
        done.succeed(self._recipe(device, server, ptype))

    def on_message(self, delivery: Delivery) -> None:
        msg = delivery.message
        if isinstance(msg, QualityResult) and msg.test == "recognition" and msg.passed:
            self._identified(msg.work_order_id, msg.result)

    def authorize(self, device: ControlledDevice, server: Server, part: Part) -> Recipe | simpy.Event:
        if device.name not in self._pickers:
            return Recipe()
        ref = part_ref(part)
        if ref in self.known:
            return self._recipe(device, server, self.known.pop(ref))
        done = self.sim.event()
        self.waiting[ref] = (done, device, server)
        return done

    def _recipe(self, device: ControlledDevice, server: Server, ptype: str) -> Recipe:
        program = self.ctx.machine_files.for_part(device.name, ptype)
        changeover = 0.0 if self.loaded.get(server.path) == program.program else program.load
        self.loaded[server.path] = program.program
        return Recipe(program.program, changeover)

    def completed(self, device: ControlledDevice, server: Server, part: Part, ok: bool) -> None:
        # The identification station: the operator keyed the part in at the host.
        if ok and device.name not in self._pickers:
            self._identified(part_ref(part), part.type)


class VisionComputerConfig(ComputerConfig):
    """A vision computer (`kind = "vision"`): reports each recognised part to a host."""

    doc_title = "vision computer"

    kind: Literal["vision"] = "vision"
    reports_to: Name = Field(description="Computer that gets the recognition results.")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        return [*super().references(), (("reports_to",), "computer", self.reports_to)]


@register_computer_kind
class VisionComputer(Computer):
    """See the module docstring."""

    kind = "vision"
    config_type = VisionComputerConfig
    config: VisionComputerConfig

    def inspected(self, device: ControlledDevice, part: Part, outcome: str) -> None:
        recognised = outcome != "unrecognised"
        result = QualityResult(
            work_order_id=part_ref(part),
            station=device.name,
            test="recognition",
            passed=recognised,
            t_s=self.sim.now,
            result=part.type if recognised else "",
        )
        self.send(self.config.reports_to, result)

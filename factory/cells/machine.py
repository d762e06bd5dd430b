"""The machine: a station with parallel servers, an input queue and a process time.

Each server takes the next part from the input queue (starved while there is
none), sets up if the part type changed and a setup time is declared, works for
a process time drawn from ``cells/<name>/process``, and hands the part on,
blocked while the next node cannot take it (blocking after service).

>>> from factory.cells.machine import MachineConfig
>>> MachineConfig(name="m1", process={"dist": "exponential", "mean": "50s"}).process.mean
50.0
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import Any, Literal

import simpy
from pydantic import Field

from ..sim.simulation import Simulation
from ..sim.states import State
from .config import Dist
from .node import BuildContext, EquipmentConfig, EquipmentNode, register_node_kind
from .queues import Queue
from .server import Server

__all__ = ["Machine", "MachineConfig"]


class MachineConfig(EquipmentConfig):
    """A machine (``kind = "machine"``, the default kind of `[[stations]]`)."""

    doc_title = "machine"

    kind: Literal["machine"] = "machine"
    process: Dist = Field(description="Process time per part, seconds (distribution).")


@register_node_kind
class Machine(EquipmentNode):
    """See the module docstring."""

    kind = "machine"
    config_type = MachineConfig
    config: MachineConfig

    def __init__(self, sim: Simulation, config: MachineConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        cap = math.inf if config.buffer is None else config.buffer
        self.queue = Queue(sim, self.path, cap)
        self.inlet = self.queue
        self._process = config.process.sampler(sim.stream(f"{self.path}/process"))

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        queue = self.queue
        process = self._process
        log = self.sim.recorder.log
        last_type: str | None = None
        while True:
            part = yield from server.acquire(queue)
            server.part = part
            if self._setup is not None and last_type is not None and part.type != last_type:
                yield from server.work(part, self._setup(), State.SETUP)
            last_type = part.type
            log("start", server.path, part.id, "")
            ok = yield from server.work(part, process())
            if ok:
                self.apply_quality(part)
                assert self.router is not None
                yield from server.deliver(part, self.router(part))
                self.n_out += 1
            server.part = None

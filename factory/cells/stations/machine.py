"""The machine: a station with parallel servers, an input queue and a process time.

Each server takes the next part from the input queue (starved while there is
none), sets up if the part type changed and a setup time is declared, works for
a process time drawn from ``cells/<name>/process``, and hands the part on,
blocked while the next node cannot take it (blocking after service).

>>> from factory.cells.stations.machine import MachineConfig
>>> MachineConfig(name="m1", process={"dist": "exponential", "mean": "50s"}).process.mean
50.0
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, Literal, cast

import simpy
from pydantic import Field
from simpy import Interrupt

from ...config import Dist
from ...sim.simulation import Simulation
from ...sim.states import State
from ..core.control import begin_operation
from ..core.node import BuildContext, EquipmentConfig, EquipmentNode, register_node_kind
from ..core.queues import Queue
from ..core.server import Phase, Server, Stop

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
        self.queue = Queue(sim, self.path, config.queue_capacity)
        self.inlet = self.queue
        self._process = config.process.sampler(sim.stream(f"{self.path}/process"))

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        queue = self.queue
        process = self._process
        log = self.sim.recorder.log
        env = self.sim.env
        router = self.router
        assert router is not None
        spath = server.path
        last_type: str | None = None
        while True:
            # Fast paths (same events, fewer generator frames): a part is waiting,
            # the server runs with no busy-time clock, the next node has room.
            part = queue.try_get() if server.ready else None
            if part is None:
                part = yield from server.acquire(queue)
            server.part = part
            if self.controller is not None:
                yield from begin_operation(self, server, part)
            if self._setup is not None and last_type is not None and part.type != last_type:
                yield from server.work(part, self._setup(), State.SETUP)
            last_type = part.type
            log("start", spath, part.id, "")
            duration = process()
            if server.busy_clocks or server.n_stops:
                ok = yield from server.work(part, duration)
            else:
                server.set_activity(State.PRODUCTIVE)
                server.phase = Phase.WORK
                t0 = env.now
                try:
                    yield env.timeout(duration)
                    server.phase = Phase.IDLE
                    ok = True
                except Interrupt as exc:
                    server.clear_interrupt()
                    stop = cast(Stop, exc.cause)
                    ok = yield from server.work_interrupted(part, duration, env.now - t0, stop)
            if self.controller is not None:
                self.controller.completed(self, server, part, ok)
            if ok:
                self.apply_quality(part)
                inlet = router(part).inlet
                assert inlet is not None
                if server.n_stops or not inlet.try_put(part, self.path):
                    yield from server.deliver_to(part, inlet)
                self.n_out += 1
            server.part = None

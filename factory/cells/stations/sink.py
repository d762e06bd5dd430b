"""Sinks: finished parts leave the system here (``parts_out``)."""

from __future__ import annotations

from typing import Literal

import simpy

from ...sim.part import Part
from ...sim.simulation import Simulation
from ..core.node import BuildContext, Node, NodeConfig, register_node_kind
from ..core.queues import Inlet

__all__ = ["Sink", "SinkConfig"]


class SinkConfig(NodeConfig):
    """A sink (`[[sinks]]`)."""

    doc_title = "sink"

    kind: Literal["sink"] = "sink"


class _SinkInlet(Inlet):
    __slots__ = ("n_in", "sink")

    def __init__(self, sink: Sink) -> None:
        self.sink = sink
        self.n_in = 0

    def try_put(self, part: Part, src: str) -> bool:
        self.sink.absorb(part, src)
        return True

    def put(self, part: Part, src: str) -> simpy.Event:
        self.sink.absorb(part, src)
        ev = self.sink.sim.event()
        ev.succeed()
        return ev

    def cancel_put(self, event: simpy.Event) -> bool:
        return False

    def parts_in(self) -> int:
        return self.n_in


@register_node_kind
class Sink(Node):
    """Absorbs every part it is given."""

    kind = "sink"
    section = "sinks"
    config_type = SinkConfig

    def __init__(self, sim: Simulation, config: SinkConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        self._inlet = _SinkInlet(self)
        self.inlet = self._inlet
        self._rec = sim.recorder

    def absorb(self, part: Part, src: str) -> None:
        """``part`` leaves the system here."""
        rec = self._rec
        if part.entered is None:
            rec.enter(part)
        self._inlet.n_in += 1
        self.n_out += 1
        rec.leave(part, "out", self.path, src)

    def reset(self, now: float) -> None:
        super().reset(now)
        self._inlet.n_in = 0

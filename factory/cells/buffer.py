"""Buffers and magazines: places where parts wait without being worked on.

A buffer with ``to`` passes its parts on in FIFO order as fast as the next node
takes them; the part at its head counts as in the buffer until it has left. A
buffer without ``to`` is a *pick-from* store: robots and other consumers name it
in their ``picks`` and take the parts they need by type. A **magazine** is a
buffer of ``slots`` places from which a robot picks oriented parts.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import Any, Literal

import simpy
from pydantic import Field

from ..sim.simulation import Simulation
from .config import Count, PositiveCount, Route
from .node import BuildContext, Node, NodeConfig, register_node_kind
from .queues import Queue

__all__ = ["Buffer", "BufferConfig", "Magazine", "MagazineConfig"]


class BufferConfig(NodeConfig):
    """A buffer (`kind = "buffer"`)."""

    doc_title = "buffer"

    kind: Literal["buffer"] = "buffer"
    capacity: Count | None = Field(None, description="Places, parts; omitted = unbounded.")
    to: Route | None = Field(None, description="Where parts go next; omitted = a pick-from store.")

    def is_pick_store(self) -> bool:
        return self.to is None


class MagazineConfig(NodeConfig):
    """A magazine buffer (`kind = "magazine"`): a fixed number of slots for oriented parts."""

    doc_title = "magazine"

    kind: Literal["magazine"] = "magazine"
    slots: PositiveCount = Field(description="Number of slots, parts.")
    to: Route | None = Field(None, description="Where parts go next; omitted = robots pick from it.")

    def is_pick_store(self) -> bool:
        return self.to is None


class _BufferBase(Node):
    def __init__(self, sim: Simulation, config: NodeConfig, ctx: BuildContext, capacity: float) -> None:
        super().__init__(sim, config, ctx)
        self.queue = Queue(sim, self.path, capacity)
        self.inlet = self.queue
        #: The queue robots pick from (only a buffer without ``to``).
        self.pick_queue: Queue | None = self.queue if getattr(config, "to", None) is None else None

    def start(self) -> None:
        if self.router is not None:
            self.sim.process(self._move())

    def _move(self) -> Generator[simpy.Event, Any, None]:
        queue = self.queue
        route = self.router
        assert route is not None
        src = self.path
        while True:
            part = queue.try_get(hold=True)
            if part is None:
                part = yield queue.get(hold=True)
            inlet = route(part).inlet
            assert inlet is not None
            if not inlet.try_put(part, src):
                yield inlet.put(part, src)
            queue.release(part)
            self.n_out += 1


@register_node_kind
class Buffer(_BufferBase):
    """See the module docstring."""

    kind = "buffer"
    config_type = BufferConfig

    def __init__(self, sim: Simulation, config: BufferConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx, math.inf if config.capacity is None else config.capacity)


@register_node_kind
class Magazine(_BufferBase):
    """See the module docstring."""

    kind = "magazine"
    config_type = MagazineConfig

    def __init__(self, sim: Simulation, config: MagazineConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx, config.slots)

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

from ...config import Count, Name, PositiveCount
from ...sim.simulation import Simulation
from ..core.node import BuildContext, Node, NodeConfig, register_node_kind
from ..core.queues import Queue, TypedQueue
from ..core.routing import Route

__all__ = ["Buffer", "BufferConfig", "Magazine", "MagazineConfig"]


class BufferConfig(NodeConfig):
    """A buffer (`kind = "buffer"`)."""

    doc_title = "buffer"

    kind: Literal["buffer"] = "buffer"
    capacity: Count | None = Field(None, description="Places, parts; omitted = unbounded.")
    to: Route | None = Field(None, description="Where parts go next; omitted = a pick-from store.")

    def is_pick_store(self) -> bool:
        return self.to is None

    def input_capacity(self) -> float:
        return math.inf if self.capacity is None else self.capacity


class MagazineConfig(NodeConfig):
    """A magazine buffer (`kind = "magazine"`): a fixed number of slots for oriented parts."""

    doc_title = "magazine"

    kind: Literal["magazine"] = "magazine"
    slots: PositiveCount | dict[Name, PositiveCount] = Field(
        description="Number of slots, parts; or slots per part type `{ housing = 4, cover = 4 }`."
    )
    to: Route | None = Field(None, description="Where parts go next; omitted = robots pick from it.")

    def is_pick_store(self) -> bool:
        return self.to is None

    def input_capacity(self) -> float:
        return float(sum(self.slots.values()) if isinstance(self.slots, dict) else self.slots)

    def accepted_types(self) -> set[str] | None:
        return set(self.slots) if isinstance(self.slots, dict) else None


class _BufferBase(Node):
    def __init__(self, sim: Simulation, config: NodeConfig, ctx: BuildContext, capacity: float) -> None:
        super().__init__(sim, config, ctx)
        self.queue = Queue(sim, self.path, capacity)
        self.inlet = self.queue
        #: The queue robots pick from (only a buffer without ``to``).
        if config.is_pick_store():
            self.pick_queue = self.queue

    def start(self) -> None:
        if self.router is not None:
            self.sim.process(_move(self, self.queue))

    def raw_stats(self) -> dict[str, Any]:
        return _picked_stats(self, super().raw_stats())


def _picked_stats(node: Node, row: dict[str, Any]) -> dict[str, Any]:
    # A pick-from store has no mover: its parts leave when robots pick them.
    if node.pick_queue is not None:
        _, _, row["parts_out"] = node.queue_stats()
    return row


def _move(node: Node, queue: Queue) -> Generator[simpy.Event, Any, None]:
    """Pass the parts of ``queue`` on in FIFO order; the head counts until it has left."""
    route = node.router
    assert route is not None
    src = node.path
    while True:
        part = queue.try_get(hold=True)
        if part is None:
            part = yield queue.get(hold=True)
        inlet = route(part).inlet
        assert inlet is not None
        if not inlet.try_put(part, src):
            yield inlet.put(part, src)
        queue.release(part)
        node.n_out += 1


@register_node_kind
class Buffer(_BufferBase):
    """See the module docstring."""

    kind = "buffer"
    config_type = BufferConfig

    def __init__(self, sim: Simulation, config: BufferConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx, math.inf if config.capacity is None else config.capacity)


@register_node_kind
class Magazine(Node):
    """See the module docstring. With slots per type, each type has its own lane."""

    kind = "magazine"
    config_type = MagazineConfig
    config: MagazineConfig

    def __init__(self, sim: Simulation, config: MagazineConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        slots = config.slots
        self.store: Queue | TypedQueue = (
            TypedQueue(sim, self.path, slots, slots) if isinstance(slots, dict) else Queue(sim, self.path, slots)
        )
        self.inlet = self.store
        if config.to is None:
            self.pick_queue = self.store

    def start(self) -> None:
        if self.router is not None:
            lanes = self.store.lanes.values() if isinstance(self.store, TypedQueue) else [self.store]
            for lane in lanes:
                self.sim.process(_move(self, lane))

    def raw_stats(self) -> dict[str, Any]:
        return _picked_stats(self, super().raw_stats())

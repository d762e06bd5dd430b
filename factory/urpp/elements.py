"""Switches and links of the URPP network model, and the bookkeeping of message copies in them
(seconds, bits); see :mod:`factory.urpp.switching`."""

from __future__ import annotations

import math
import sys
from collections import deque
from typing import TYPE_CHECKING

import simpy

from .records import MessageRecord
from .topology import Node, Route

if TYPE_CHECKING:
    from .switching import SwitchNetwork

__all__ = ["BufferEntry", "Copy", "Element", "Hold", "LinkElement", "Plan", "SwitchElement"]

_INF = math.inf
_UNBOUNDED = sys.maxsize


# -- network elements --------------------------------------------------------------------


class BufferEntry:
    """One element occupied by one copy until ``leave`` (seconds; ``inf``: not yet known)."""

    __slots__ = ("copy", "elem", "leave")

    def __init__(self, elem: Element, copy: Copy, leave: float) -> None:
        self.elem = elem
        self.copy = copy
        self.leave = leave


class Element:
    """A failable element: its name, its failure depth and the copies in it."""

    __slots__ = ("_down", "name", "network", "occupants")

    def __init__(self, name: str, network: SwitchNetwork) -> None:
        self.name = name
        self.network = network
        self._down = 0
        self.occupants: list[BufferEntry] = []

    @property
    def failed(self) -> bool:
        """Whether the element is down (failed and not yet repaired)."""
        return self._down > 0

    def occupy(self, copy: Copy, leave: float, now: float) -> BufferEntry:
        occ = self.occupants
        if len(occ) >= 48:
            occ[:] = [e for e in occ if e.leave > now and not (e.copy.dead or e.copy.done)]
        e = BufferEntry(self, copy, leave)
        occ.append(e)
        copy.entries.append(e)
        return e


class SwitchElement(Element):
    """A 2x2 switch of the network (an entity ``urpp/sw/<stage>-<index>``).

    Attributes:
        name: its house name. node: its graph node ``("sw", stage, index)``.
        network: the :class:`SwitchNetwork` it belongs to.
        inputs, outputs: the links into it and out of it.
    """

    __slots__ = ("inputs", "node", "outputs")

    def __init__(self, name: str, node: Node, network: SwitchNetwork) -> None:
        super().__init__(name, network)
        self.node = node
        self.inputs: list[LinkElement] = []
        self.outputs: list[LinkElement] = []


class LinkElement(Element):
    """A directed link and the input buffer it fills at its far end (an entity ``urpp/link/...``).

    A message may start on the link when the link is idle and the far end's buffer has a
    free slot (a link into a destination processor has unbounded room). Messages that
    cannot start wait first come, first served.

    Attributes:
        name: its house name. edge: its graph edge ``(from_node, to_node)``.
        network: the :class:`SwitchNetwork` it belongs to.
        capacity: message slots of the far end's input buffer (``sys.maxsize``: unbounded).
        high_water: most slots ever taken at once.
        busy: whether a message is on the link.
        free_slots: free slots of the far end's input buffer.
    """

    __slots__ = (
        "_bounded",
        "_busy_until",
        "_wake_for",
        "capacity",
        "edge",
        "free_slots",
        "high_water",
        "waiters",
        "waiters_high_water",
    )

    def __init__(self, name: str, edge: tuple[Node, Node], capacity: int, network: SwitchNetwork) -> None:
        super().__init__(name, network)
        self.edge = edge
        self.capacity = capacity
        self.free_slots = capacity
        self._bounded = capacity != _UNBOUNDED
        self.high_water = 0
        # the tail of the message on the link leaves at _busy_until (s): -inf when idle,
        # inf while granted to a message that has not started yet
        self._busy_until = -_INF
        self._wake_for = math.nan  # the _busy_until a wake-up is scheduled for (nan: none)
        self.waiters: deque[tuple[simpy.Event, Copy]] = deque()
        self.waiters_high_water = 0

    @property
    def busy(self) -> bool:
        """Whether a message is on the link (or about to start on it)."""
        return self.network.env.now < self._busy_until

    @property
    def waiting(self) -> int:
        """Messages waiting to start on the link (in the switch or send queue before it)."""
        return len(self.waiters)

    def _take(self) -> None:
        self._busy_until = _INF
        if self._bounded:
            self.free_slots -= 1
            used = self.capacity - self.free_slots
            if used > self.high_water:
                self.high_water = used

    def acquire(self, copy: Copy) -> simpy.Event | None:
        """Take the link and a far-end slot now (``None``) or return the event of the grant."""
        if not self.waiters and self.free_slots > 0 and self.network.env.now >= self._busy_until:
            self._take()
            return None
        ev = self.network.env.event()
        self.waiters.append((ev, copy))
        if len(self.waiters) > self.waiters_high_water:
            self.waiters_high_water = len(self.waiters)
        self._grant()
        return ev

    def start(self, until: float) -> None:
        """The granted message has started; its tail leaves the link at ``until`` (s)."""
        self._busy_until = until
        if self.waiters:
            self._grant()

    def _grant(self) -> None:
        if not self.waiters or self.free_slots <= 0:
            return
        env = self.network.env
        busy_until = self._busy_until
        if env.now >= busy_until:
            ev, _ = self.waiters.popleft()
            self._take()
            ev.succeed()
        elif busy_until < _INF and self._wake_for != busy_until:
            # wake up when the tail has left (no event at all while nobody waits)
            self._wake_for = busy_until
            env.timeout(busy_until - env.now, busy_until).callbacks.append(self._wake)

    def _wake(self, ev: simpy.Event) -> None:
        target = ev.value  # the end of transmission this wake-up was scheduled for
        if self._busy_until == target:
            self._busy_until = -_INF  # exactly at the scheduled end, whatever the rounding of now
        if self._wake_for == target:
            self._wake_for = math.nan
        self._grant()

    def release(self) -> None:
        """The link is idle now (a worm dropped before its header arrived)."""
        self._busy_until = -_INF
        self._grant()

    def free_slot(self) -> None:
        """A message has started leaving the far end's buffer."""
        self.free_slots += 1
        self._grant()

    def cancel_grant(self) -> None:
        """Give back a grant that was not used."""
        self._busy_until = -_INF
        if self._bounded:
            self.free_slots += 1
        self._grant()


class Hold:
    """A slot of a switch input buffer held by the copies of one message (shared at a fork)."""

    __slots__ = ("link", "refs")

    def __init__(self, link: LinkElement) -> None:
        self.link = link
        self.refs = 1

    def drop(self) -> None:
        self.refs -= 1
        if self.refs == 0:
            self.link.free_slot()


class Plan:
    """A route with its elements: ``links[i]`` leads from node ``i`` to node ``i + 1``;
    ``switches[i]`` is the switch at node ``i`` (``None`` at the processors)."""

    __slots__ = ("links", "route", "switches", "tag")

    def __init__(self, route: Route, links: tuple[LinkElement, ...], switches: tuple[SwitchElement | None, ...]):
        self.route = route
        self.tag = route.tag
        self.links = links
        self.switches = switches


class Copy:
    """One copy of a message on its way (a multicast copy before its fork stands for both)."""

    __slots__ = ("cut", "dead", "done", "entries", "hold", "hops", "msg", "plans", "sw_entry", "wait", "worm")

    def __init__(self, msg: MessageRecord, plans: tuple[Plan, ...]) -> None:
        self.msg = msg
        self.plans = plans
        self.dead = False
        self.done = False
        self.hold: Hold | None = None
        self.wait: tuple[simpy.Event, LinkElement] | None = None
        self.entries: list[BufferEntry] = []
        self.sw_entry: BufferEntry | None = None
        self.hops = 0
        self.cut = 0
        self.worm: list[tuple[LinkElement, float, BufferEntry, BufferEntry | None]] | None = None

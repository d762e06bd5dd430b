"""SimPy model of the URPP network's switches and links: virtual cut-through,
store-and-forward and wormhole switching over the extra-stage delta network.

The seed's URPP paper routes messages over the extra-stage delta network (ESDN) of
:mod:`factory.urpp.topology` by **virtual cut-through**: a switch forwards a message
as it arrives unless its output is busy, and then queues it in the node; and it
**multicasts every message over all redundant paths**, so a single internal fault
never loses a message. :class:`SwitchNetwork` models that at message granularity
(no flits are simulated: the times at which a message's header and tail pass each
element are computed exactly).

Timing, with ``H`` = ``header_bits``, ``B`` = ``bandwidth_bps`` (every link),
``t_route`` = ``route_delay_s`` and ``L`` the message length in bits:

* a link carries one message at a time, for ``L/B`` seconds from the moment the
  message starts on it;
* **virtual cut-through** (``"vct"``): the header is through a link ``H/B`` after the
  message started on it; ``t_route`` later the switch has routed it and, if the
  output link is free and the next switch's input buffer has room for the whole
  message, the message starts on the output link at once and its body streams
  behind (a hop *cut through*). Otherwise the message waits in the switch's input
  buffer until the output is free and there is room downstream (a hop *buffered*);
  it then leaves at once, streaming what has not arrived yet. Zero-load latency:
  ``switches x t_route + links x H/B + (L - H)/B``;
* **store-and-forward** (``"saf"``): a switch receives the whole message (``L/B``)
  before it routes it (``t_route``) and forwards it; every hop counts as buffered.
  Zero-load latency: ``switches x t_route + links x L/B``;
* **wormhole** (``"wormhole"``): like cut-through without message buffers: a blocked
  header stalls the worm, which keeps every link it holds (released when its tail
  has passed, computed when the header reaches the destination). Single-path
  traffic only (multicast worms over two paths could hold each other's links):
  ``send(..., multicast=True)`` is refused with ``ValueError``.

"links" counts every link from the source processor to the destination processor,
the processor links included (``switches + 1``). A switch input buffer holds
``buffer_messages`` whole messages; a message may start on a link only when the
buffer at the far end has room for it, so a full buffer holds messages back in the
switch before it, and so on up to the sending processor, whose send queue is
unbounded: backpressure, nothing is ever dropped for lack of room. Messages in a
buffer leave in any order, each as soon as its own output is free (no head-of-line
blocking); the messages waiting for one output are served first come, first served.

**Multicast.** ``send(src, dst, L)`` sends one copy into the processor link; the
first-stage switch forks it onto both disjoint paths of the extra-stage network
(which share only the first- and last-stage switches), and both copies reach the
destination. The receiver keeps the first and counts the other as a duplicate.
With ``multicast=False`` a message takes one path, the sender alternating between
the two (round robin per sender, no randomness).

**Faults.** :meth:`SwitchNetwork.fail_switch` and :meth:`SwitchNetwork.fail_link`
take an element down (by its house name, ``urpp/sw/1-3``, ``urpp/link/sw1.3-sw2.6``)
until the matching ``repair_*``: a failed element drops every message copy that is
in it at that instant (a copy whose tail has not yet passed it, even if its head is
further on: the truncated copy is discarded) and every copy that reaches it later.
A copy that waits in a switch for a failed link is dropped too. The other path's
copy survives an internal fault; survival is observed (see :attr:`SwitchNetwork.stats`),
not enforced. Fault kinds ``urpp-switch`` and ``urpp-link`` are defined here
(:class:`UrppSwitchFault`, :class:`UrppLinkFault`); :func:`register_urpp_fault_kinds`
registers them once the fault registry knows the ``urpp`` target class
(:data:`URPP_TARGET_CLASS`).

Only faults, repairs and lost messages are written to the event log (kinds
``urpp-fail``, ``urpp-repair``, ``urpp-lost``); per-message facts are kept in
:attr:`SwitchNetwork.records` and counters in :attr:`SwitchNetwork.stats`.

>>> from factory.sim.simulation import Simulation
>>> from factory.urpp.topology import build_esdn
>>> sim = Simulation(seed=1)
>>> cfg = SwitchingConfig(header_bits=32, bandwidth_bps=1e8, route_delay_s=1e-7, buffer_messages=2)
>>> net = SwitchNetwork(sim, build_esdn(8), cfg)
>>> done = net.send(5, 2, 1024)
>>> sim.run(until=1.0)
>>> rec = done.value
>>> # 4 switches x 0.1 us + 5 links x 0.32 us + (1024 - 32) bits / 100 Mb/s = 11.92 us
>>> round(rec.latency_s * 1e6, 6), rec.tag, rec.hops_cut_through, rec.duplicates
(11.92, (0, 0, 1, 0), 4, 1)
>>> round(zero_load_latency_s(cfg, 1024, switches=4) * 1e6, 6)
11.92
"""

from __future__ import annotations

import logging
import math
import sys
from collections.abc import Generator
from typing import TYPE_CHECKING, Any, Literal

import simpy
from pydantic import Field

from ..config import Config, PositiveCount, PositiveReal, Seconds
from ..sim.simulation import Simulation
from .elements import BufferEntry, Copy, Element, Hold, LinkElement, Plan, SwitchElement
from .records import MessageRecord, NetworkStats
from .topology import Node, Route, disjoint_paths

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["SWITCHING_MODES", "SwitchNetwork", "SwitchingConfig", "zero_load_latency_s"]

log = logging.getLogger(__name__)

#: The switching techniques :class:`SwitchNetwork` models.
SWITCHING_MODES = ("vct", "saf", "wormhole")


_INF = math.inf
_UNBOUNDED = sys.maxsize


class SwitchingConfig(Config):
    """How the URPP network switches messages (one value for every switch and link).

    Attributes:
        switching: ``"vct"`` (virtual cut-through), ``"saf"`` (store-and-forward) or
            ``"wormhole"`` (single-path traffic only).
        header_bits: header length H, bits (what a switch needs to route a message).
        bandwidth_bps: bandwidth B of every link, bits per second.
        route_delay_s: routing delay t_route of a switch, seconds.
        buffer_messages: capacity of each switch input buffer, in whole messages
            (virtual cut-through and store-and-forward; wormhole keeps no messages).
    """

    doc_title = "URPP network switching"

    switching: Literal["vct", "saf", "wormhole"] = Field(
        "vct",
        description="`vct` virtual cut-through, `saf` store-and-forward, or `wormhole` (single-path traffic only).",
    )
    header_bits: PositiveCount = Field(32, description="Header length H, bits.")
    bandwidth_bps: PositiveReal = Field(1.0e8, description="Bandwidth B of every link, bits/s.")
    route_delay_s: Seconds = Field(1.0e-7, description="Routing delay of a switch t_route, seconds.")
    buffer_messages: PositiveCount = Field(
        2, description="Capacity of a switch input buffer, whole messages (backpressure when full)."
    )


def zero_load_latency_s(config: SwitchingConfig, length_bits: int, switches: int, links: int | None = None) -> float:
    """Latency (seconds) of one message of ``length_bits`` through an idle network.

    ``switches`` on the path, ``links`` from source to destination processor
    (default ``switches + 1``). Cut-through and wormhole:
    ``switches x t_route + links x H/B + (L - H)/B``; store-and-forward:
    ``switches x t_route + links x L/B``.

    >>> cfg = SwitchingConfig(switching="saf", header_bits=16, bandwidth_bps=1e6, route_delay_s=1e-6)
    >>> round(zero_load_latency_s(cfg, 1000, switches=3) * 1e3, 9)  # 3 us + 4 x 1 ms
    4.003
    """
    k = switches + 1 if links is None else links
    b = config.bandwidth_bps
    if config.switching == "saf":
        return switches * config.route_delay_s + k * length_bits / b
    return switches * config.route_delay_s + k * config.header_bits / b + (length_bits - config.header_bits) / b


# -- the network -------------------------------------------------------------------------


class SwitchNetwork:
    """The URPP network's switches and links on a :class:`~factory.sim.simulation.Simulation`.

    Args:
        sim: the simulation (time in seconds).
        G: the network graph, from :func:`factory.urpp.topology.build_esdn`.
        config: the switching technique and its parameters.

    Every switch and link is registered as an entity of ``sim`` under its house name
    (``urpp/sw/1-3``, ``urpp/link/sw1.3-sw2.6``), the targets of the ``urpp-switch`` and
    ``urpp-link`` fault kinds. The counters in :attr:`stats` start over at the end of
    the warm-up; :attr:`records` keeps every message.

    Attributes:
        sim, graph, config: as given. n_ports: processors.
        switches, links: the elements by name.
        records: one :class:`MessageRecord` per message sent, in order.
        stats: the :class:`NetworkStats`.
    """

    def __init__(self, sim: Simulation, G: nx.DiGraph, config: SwitchingConfig | None = None) -> None:
        self.sim = sim
        self.env = sim.env
        self.graph = G
        self.config = config if config is not None else SwitchingConfig()
        self.n_ports: int = int(G.graph["n_ports"])
        cfg = self.config
        self._mode = cfg.switching
        self._hb = cfg.header_bits / cfg.bandwidth_bps
        self.switches: dict[str, SwitchElement] = {}
        self.links: dict[str, LinkElement] = {}
        self._sw_at: dict[Node, SwitchElement] = {}
        self._link_at: dict[tuple[Node, Node], LinkElement] = {}
        for node in sorted(n for n, kind in G.nodes(data="kind") if kind == "sw"):
            sw = SwitchElement(G.nodes[node]["name"], node, self)
            self.switches[sw.name] = sw
            self._sw_at[node] = sw
        for u, v in sorted(G.edges):
            capacity = cfg.buffer_messages if v[0] == "sw" and self._mode != "wormhole" else _UNBOUNDED
            link = LinkElement(G.edges[u, v]["name"], (u, v), capacity, self)
            self.links[link.name] = link
            self._link_at[(u, v)] = link
            if u in self._sw_at:
                self._sw_at[u].outputs.append(link)
            if v in self._sw_at:
                self._sw_at[v].inputs.append(link)
        for name, elem in (*self.switches.items(), *self.links.items()):
            sim.register(name, elem)
        self._plans: dict[tuple[int, int], tuple[Plan, ...]] = {}
        self._rr = [0] * self.n_ports
        self.records: list[MessageRecord] = []
        self.stats = NetworkStats()
        sim.recorder.register(self)

    # -- statistics hooks (factory.sim.recorder.Resettable) ------------------------------
    def reset(self, now: float) -> None:
        """End of the warm-up: the counters start over (records are kept)."""
        self.stats = NetworkStats()

    def close(self, now: float) -> None:
        """End of the run (nothing to close)."""

    # -- queries -------------------------------------------------------------------------
    def routes(self, src: int, dst: int) -> tuple[Route, ...]:
        """The paths a message from ``src`` to ``dst`` is multicast over, by ascending tag."""
        return tuple(p.route for p in self._plan(src, dst))

    def buffer_high_water(self) -> dict[str, int]:
        """Most messages ever held at once by each switch input buffer, by the name of its link."""
        return {name: link.high_water for name, link in self.links.items() if link.capacity != _UNBOUNDED}

    def send_queue_high_water(self) -> dict[int, int]:
        """Most messages ever waiting at once in each processor's send queue."""
        return {
            i: self._link_at[(("src", i), next(iter(self.graph.successors(("src", i)))))].waiters_high_water
            for i in range(self.n_ports)
        }

    def in_flight(self) -> int:
        """Messages sent but neither delivered nor lost."""
        return sum(1 for r in self.records if not r.delivered and r.outstanding > 0)

    def _plan(self, src: int, dst: int) -> tuple[Plan, ...]:
        key = (src, dst)
        plans = self._plans.get(key)
        if plans is None:
            routes = disjoint_paths(self.graph, src, dst)
            plans = tuple(
                Plan(
                    r,
                    tuple(self._link_at[e] for e in r.links),
                    tuple(self._sw_at.get(n) for n in r.nodes),
                )
                for r in routes
            )
            self._plans[key] = plans
        return plans

    # -- sending -------------------------------------------------------------------------
    def send(self, src: int, dst: int, length_bits: int, multicast: bool = True) -> simpy.Event:
        """Send a message of ``length_bits`` from processor ``src`` to processor ``dst`` now.

        With ``multicast`` (the URPP's way) it goes over every path; otherwise over one
        (alternating per sender). Returns an event that succeeds with the message's
        :class:`MessageRecord` when its first copy arrives (never, if all are lost).

        Raises ``ValueError`` for a bad processor, a length below the header or not a
        whole number of bits, and for multicast under wormhole switching.
        """
        n = self.n_ports
        for what, p in (("src", src), ("dst", dst)):
            if isinstance(p, bool) or not isinstance(p, int) or not 0 <= p < n:
                raise ValueError(f"{what} must be a processor in [0, {n}), got {p!r}")
        if isinstance(length_bits, bool) or not isinstance(length_bits, int):
            raise ValueError(f"length_bits must be a whole number of bits, got {length_bits!r}")
        if length_bits < self.config.header_bits:
            raise ValueError(
                f"length_bits must be at least the header ({self.config.header_bits} bits), got {length_bits}"
            )
        if multicast and self._mode == "wormhole":
            raise ValueError(
                "wormhole switching carries single-path traffic only: send with multicast=False "
                "(or use switching 'vct' for multicast over both paths)"
            )
        plans = self._plan(src, dst)
        if not multicast and len(plans) > 1:
            k = self._rr[src]
            self._rr[src] = k + 1
            plans = (plans[k % len(plans)],)
        env = self.env
        msg = MessageRecord(
            id=len(self.records),
            src=src,
            dst=dst,
            length_bits=length_bits,
            multicast=multicast,
            copies=len(plans),
            sent_s=env.now,
            delivered_event=env.event(),
        )
        self.records.append(msg)
        self.stats.sent += 1
        copy = Copy(msg, plans)
        if self._mode == "wormhole":
            env.process(self._worm(copy))
        else:
            env.process(self._flow(copy, 0))
        return msg.delivered_event

    # -- message movement ------------------------------------------------------------------
    def _fork(self, parent: Copy, plans: tuple[Plan, ...], now: float) -> Copy:
        """A new copy for ``plans``, leaving the switch where ``parent`` is (shares its slot)."""
        child = Copy(parent.msg, plans)
        parent.msg.outstanding += 1
        hold = parent.hold
        if hold is not None:
            hold.refs += 1
            child.hold = hold
        for e in parent.entries:
            if e.leave > now:
                ce = e.elem.occupy(child, e.leave, now)
                if e is parent.sw_entry:
                    child.sw_entry = ce
        return child

    def _flow(self, c: Copy, i: int) -> Generator[simpy.Event, Any, None]:
        """Cut-through and store-and-forward: move copy ``c`` on from node ``i`` of its path."""
        if c.dead:
            return
        env = self.env
        stats = self.stats
        t_msg = c.msg.length_bits / self.config.bandwidth_bps
        vct = self._mode == "vct"
        step = (self._hb if vct else t_msg) + self.config.route_delay_s
        while True:
            plans = c.plans
            link = plans[0].links[i]
            if len(plans) > 1:
                mine = tuple(p for p in plans if p.links[i] is link)
                if len(mine) < len(plans):
                    c.plans = mine
                    rest = [p for p in plans if p.links[i] is not link]
                    now = env.now
                    while rest:
                        first = rest[0].links[i]
                        group = tuple(p for p in rest if p.links[i] is first)
                        rest = [p for p in rest if p.links[i] is not first]
                        env.process(self._flow(self._fork(c, group, now), i))
                    plans = mine
            nxt = plans[0].switches[i + 1]
            if link.failed or (nxt is not None and nxt.failed):
                self._kill(c)
                return
            ev = link.acquire(c)
            waited = ev is not None
            if ev is not None:
                c.wait = (ev, link)
                yield ev
                c.wait = None
                if c.dead:
                    return
                if link.failed or (nxt is not None and nxt.failed):
                    link.cancel_grant()
                    self._kill(c)
                    return
            now = env.now
            hold = c.hold
            if hold is not None:
                c.hold = None
                hold.drop()
            if i == 0:
                if math.isnan(c.msg.injected_s):
                    c.msg.injected_s = now
            else:
                c.hops += 1
                stats.hops += 1
                if vct and not waited:
                    c.cut += 1
                    stats.hops_cut_through += 1
                if c.sw_entry is not None:
                    c.sw_entry.leave = now + t_msg
            end = now + t_msg
            link.start(end)
            link.occupy(c, end, now)
            if nxt is None:
                yield env.timeout(t_msg)
                if not c.dead:
                    self._deliver(c)
                return
            c.sw_entry = nxt.occupy(c, _INF, now)
            c.hold = Hold(link)
            i += 1
            yield env.timeout(step)
            if c.dead:
                return

    def _worm(self, c: Copy) -> Generator[simpy.Event, Any, None]:
        """Wormhole: the header takes the links one by one; the worm holds them until its tail passes."""
        env = self.env
        stats = self.stats
        plan = c.plans[0]
        t_msg = c.msg.length_bits / self.config.bandwidth_bps
        step = self._hb + self.config.route_delay_s
        held: list[tuple[LinkElement, float, BufferEntry, BufferEntry | None]] = []
        c.worm = held
        i = 0
        while True:
            link = plan.links[i]
            nxt = plan.switches[i + 1]
            if link.failed or (nxt is not None and nxt.failed):
                self._kill(c)
                return
            ev = link.acquire(c)
            waited = ev is not None
            if ev is not None:
                c.wait = (ev, link)
                yield ev
                c.wait = None
                if c.dead:
                    return
                if link.failed or (nxt is not None and nxt.failed):
                    link.cancel_grant()
                    self._kill(c)
                    return
            now = env.now
            if i == 0:
                if math.isnan(c.msg.injected_s):
                    c.msg.injected_s = now
            else:
                c.hops += 1
                stats.hops += 1
                if not waited:
                    c.cut += 1
                    stats.hops_cut_through += 1
            link.start(_INF)  # held until the releases are known
            lentry = link.occupy(c, _INF, now)
            sentry = nxt.occupy(c, _INF, now) if nxt is not None else None
            held.append((link, now, lentry, sentry))
            if nxt is None:
                c.worm = None  # from here on the releases are scheduled
                deliver = now + t_msg
                k = len(held)
                for j, (lk, start, le, se) in enumerate(held):
                    release = max(start + t_msg, deliver - (k - 1 - j) * step, now)
                    le.leave = release
                    if se is not None:
                        se.leave = release
                    lk.start(release)
                yield env.timeout(t_msg)
                if not c.dead:
                    self._deliver(c)
                return
            i += 1
            yield env.timeout(step)
            if c.dead:
                return

    def _deliver(self, c: Copy) -> None:
        c.done = True
        msg = c.msg
        msg.outstanding -= 1
        stats = self.stats
        if msg.delivered:
            msg.duplicates += 1
            stats.duplicates += 1
            return
        now = self.env.now
        msg.delivered_s = now
        msg.tag = c.plans[0].tag
        msg.hops_cut_through = c.cut
        msg.hops_buffered = c.hops - c.cut
        stats.delivered += 1
        stats.latency_sum_s += now - msg.sent_s
        self.on_delivery(msg)
        msg.delivered_event.succeed(msg)

    def on_delivery(self, record: MessageRecord) -> None:
        """Hook: the receiver has taken message ``record`` (its first copy), now.

        Called exactly once per delivered message, before its ``delivered_event``
        fires; duplicates never reach it. The default does nothing; subclass to
        hand messages to the receiving processor's software.
        """

    def _kill(self, c: Copy) -> None:
        """Drop copy ``c``: give back what it holds or waits for."""
        if c.dead or c.done:
            return
        c.dead = True
        wait = c.wait
        if wait is not None:
            c.wait = None
            ev, link = wait
            if ev.triggered:
                link.cancel_grant()
            else:
                link.waiters.remove((ev, c))
        hold = c.hold
        if hold is not None:
            c.hold = None
            hold.drop()
        if c.worm is not None:  # a worm still growing: its links are free at once
            for lk, _, le, se in c.worm:
                lk.release()
                le.leave = self.env.now
                if se is not None:
                    se.leave = self.env.now
            c.worm = None
        msg = c.msg
        msg.outstanding -= 1
        msg.dropped += 1
        self.stats.copies_dropped += 1
        if msg.outstanding == 0 and not msg.delivered:
            self.stats.lost += 1
            self.sim.recorder.log("urpp-lost", f"urpp/src/{msg.src}", -1, f"#{msg.id}>{msg.dst}")

    # -- faults --------------------------------------------------------------------------
    def _element(self, name: str, table: dict[str, Any], what: str) -> Any:
        elem = table.get(name)
        if elem is None:
            raise ValueError(f"no URPP {what} named {name!r} (e.g. {next(iter(table), '?')!r})")
        return elem

    def _kill_in(self, elem: Element) -> int:
        now = self.env.now
        victims = [e.copy for e in elem.occupants if e.leave > now and not (e.copy.dead or e.copy.done)]
        elem.occupants = [e for e in elem.occupants if e.leave > now and not (e.copy.dead or e.copy.done)]
        for c in victims:
            self._kill(c)
        return len(victims)

    def _kill_waiting(self, link: LinkElement) -> int:
        victims = [c for _, c in link.waiters]
        for c in victims:
            self._kill(c)
        return len(victims)

    def fail_switch(self, name: str) -> int:
        """Take switch ``name`` down: drop the copies in it and, until repaired, those reaching it.

        Failures nest (two faults need two repairs). Returns the copies dropped now.
        """
        sw: SwitchElement = self._element(name, self.switches, "switch")
        sw._down += 1
        dropped = self._kill_in(sw)
        for link in sw.inputs:
            dropped += self._kill_waiting(link)
        self.sim.recorder.log("urpp-fail", name, -1, str(dropped))
        log.debug("%s failed at %s s, %d copies dropped", name, self.env.now, dropped)
        return dropped

    def repair_switch(self, name: str) -> None:
        """Bring switch ``name`` back (undo one :meth:`fail_switch`)."""
        sw: SwitchElement = self._element(name, self.switches, "switch")
        if sw._down == 0:
            raise ValueError(f"{name} is not failed")
        sw._down -= 1
        self.sim.recorder.log("urpp-repair", name)

    def fail_link(self, name: str) -> int:
        """Take link ``name`` down: drop the copies on it and, until repaired, those that would
        start on it (including those waiting for it now). Failures nest. Returns the copies dropped now."""
        link: LinkElement = self._element(name, self.links, "link")
        link._down += 1
        dropped = self._kill_in(link) + self._kill_waiting(link)
        self.sim.recorder.log("urpp-fail", name, -1, str(dropped))
        log.debug("%s failed at %s s, %d copies dropped", name, self.env.now, dropped)
        return dropped

    def repair_link(self, name: str) -> None:
        """Bring link ``name`` back (undo one :meth:`fail_link`)."""
        link: LinkElement = self._element(name, self.links, "link")
        if link._down == 0:
            raise ValueError(f"{name} is not failed")
        link._down -= 1
        self.sim.recorder.log("urpp-repair", name)

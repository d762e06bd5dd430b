"""The plant network: departmental sub-networks attached to a backbone.

The seed's CIM paper: "departmental sub-networks attached to a company
backbone; a single flat network costs 2-3x more and carries more traffic". Each
area has a LAN (a switch ``area/<name>``) to which its computers attach; each
LAN has an uplink to the ``backbone`` switch, to which plant-wide hosts attach.
Links are named ``network/<a>-<b>`` (``network/area1-backbone``,
``network/cell3-area1``).

A message travels hop by hop, store and forward: on each link it waits until
the link is free (FIFO per direction), takes ``size x 8 / bandwidth`` to send,
and ``latency`` to arrive. A **cut** link queues what reaches it, up to its
``buffer`` messages, and drops the rest (each drop is reported with the link);
when it is restored the queue is sent in order. Only messages routed over the
cut link are affected.

>>> from factory.sim import Simulation
>>> net = PlantNetwork(Simulation(), NetworkConfig(areas={"a1": AreaConfig()}))
>>> net.add_host("cim/cell1", "a1"); net.add_host("cim/mes", None)
>>> [link.name for link in net.route("cim/cell1", "cim/mes")]
['network/cell1-a1', 'network/a1-backbone', 'network/backbone-mes']
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import networkx as nx
import simpy
from pydantic import Field

from ..config import Config, Count, Name, PositiveReal, PositiveSeconds, Seconds
from ..faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ..sim.simulation import Simulation

__all__ = [
    "AreaConfig",
    "Link",
    "LinkConfig",
    "LinkCut",
    "NetworkConfig",
    "OutageConfig",
    "PlantNetwork",
    "Transfer",
]

BACKBONE = "backbone"


class LinkConfig(Config):
    """A link type: latency, bandwidth and the messages it queues while cut."""

    doc_title = "link"

    latency: Seconds = Field(0.0005, description="Propagation and switching delay per hop, seconds.")
    bandwidth_mbps: PositiveReal = Field(10.0, description="Bandwidth, Mbit/s (10 Mbit/s: 1980s Ethernet).")
    buffer: Count = Field(64, description="Messages a cut link holds before it drops them.")


class AreaConfig(Config):
    """An area's sub-network: the LAN links of its hosts and the uplink to the backbone."""

    doc_title = "area network"

    lan: LinkConfig = Field(default_factory=LinkConfig, description="Links from the area's hosts to its switch.")
    uplink: LinkConfig = Field(
        default_factory=lambda: LinkConfig(latency=0.001), description="Link from the area switch to the backbone."
    )


class OutageConfig(Config):
    """A scheduled link cut (``{ link = "network/area1-backbone", at = "2h", duration = "10m" }``)."""

    doc_title = "link outage"

    link: str = Field(description="Link name, `network/<a>-<b>`.")
    at: Seconds = Field(description="When the link is cut, seconds.")
    duration: PositiveSeconds = Field(description="How long it stays cut, seconds.")


class NetworkConfig(Config):
    """The `[network]` table."""

    doc_title = "network"

    backbone: LinkConfig = Field(
        default_factory=lambda: LinkConfig(latency=0.001), description="Links of hosts attached to the backbone."
    )
    areas: dict[Name, AreaConfig] = Field(default_factory=dict, description="Sub-networks by area name.")
    outages: list[OutageConfig] = Field(default_factory=list, description="Scheduled link cuts.")


@dataclass(slots=True)
class Transfer:
    """One message in flight: its route, size and what to do when it arrives or is lost."""

    size_bytes: int
    hops: list[tuple[Link, int]]
    on_arrival: Callable[[], None]
    on_drop: Callable[[str], None]
    hop: int = 0
    queued_s: float = 0.0
    #: The callback of its hop timers (made once per transfer).
    hop_done: Callable[[Any], None] | None = None
    #: Called with the arrival time, seconds, when it starts its last hop (see :meth:`PlantNetwork.transmit`).
    on_last_hop: Callable[[float], None] | None = None


@dataclass(slots=True)
class Link:
    """A full-duplex link between two network nodes."""

    name: str
    a: str
    b: str
    latency_s: float
    bandwidth_bps: float
    buffer: int
    up: bool = True
    busy_until: list[float] = field(default_factory=lambda: [0.0, 0.0])
    queued: deque[tuple[int, Transfer]] = field(default_factory=deque)
    n_sent: int = 0
    n_dropped: int = 0
    n_queued: int = 0

    def direction(self, frm: str) -> int:
        return 0 if frm == self.a else 1


def _short(node: str) -> str:
    return node.rsplit("/", 1)[-1]


class PlantNetwork:
    """The simulated network; see the module docstring."""

    def __init__(self, sim: Simulation, config: NetworkConfig) -> None:
        self.sim = sim
        self.config = config
        self.graph = nx.Graph()
        self.links: dict[str, Link] = {}
        self._hosts: dict[str, str] = {}
        self._routes: dict[tuple[str, str], list[tuple[Link, int]]] = {}
        self.graph.add_node(BACKBONE)
        for area, acfg in sorted(config.areas.items()):
            switch = f"area/{area}"
            self.graph.add_node(switch)
            self._link(switch, BACKBONE, acfg.uplink, f"network/{area}-{BACKBONE}")

    def _link(self, a: str, b: str, cfg: LinkConfig, name: str) -> Link:
        link = Link(name, a, b, cfg.latency, cfg.bandwidth_mbps * 1e6, cfg.buffer)
        if name in self.links:
            raise ValueError(f"duplicate link {name!r}")
        self.links[name] = link
        self.graph.add_edge(a, b, link=link, weight=cfg.latency)
        self.sim.register(name, link)
        return link

    def add_host(self, host: str, area: str | None) -> None:
        """Attach computer ``host`` (a path like ``cim/cell3``) to ``area``'s LAN, or to the backbone."""
        if host in self._hosts:
            raise ValueError(f"host {host!r} is already attached")
        if area is None:
            self._link(BACKBONE, host, self.config.backbone, f"network/{BACKBONE}-{_short(host)}")
        else:
            if area not in self.config.areas:
                raise ValueError(f"unknown area {area!r} for host {host!r}")
            self._link(host, f"area/{area}", self.config.areas[area].lan, f"network/{_short(host)}-{area}")
        self._hosts[host] = area or BACKBONE
        self._routes.clear()

    def host_link(self, host: str) -> Link:
        """The link attaching ``host`` to its switch: the last hop of every message to it."""
        for link in self.links.values():
            if host in (link.a, link.b):
                return link
        raise KeyError(f"no host {host!r} on the network")

    def area_of(self, host: str) -> str:
        """The area a host is attached to (``backbone`` for plant-wide hosts)."""
        return self._hosts[host]

    def route(self, src: str, dst: str) -> list[Link]:
        """The links a message from ``src`` to ``dst`` crosses, in order (least latency)."""
        return [link for link, _ in self._hops(src, dst)]

    def _hops(self, src: str, dst: str) -> list[tuple[Link, int]]:
        key = (src, dst)
        hops = self._routes.get(key)
        if hops is None:
            nodes = nx.shortest_path(self.graph, src, dst, weight="weight")
            hops = []
            for u, v in itertools.pairwise(nodes):
                link: Link = self.graph.edges[u, v]["link"]
                hops.append((link, link.direction(u)))
            self._routes[key] = hops
        return hops

    # -- transmission --------------------------------------------------------
    def transmit(
        self,
        src: str,
        dst: str,
        size_bytes: int,
        on_arrival: Callable[[], None],
        on_drop: Callable[[str], None],
        on_last_hop: Callable[[float], None] | None = None,
    ) -> Transfer:
        """Send ``size_bytes`` from host ``src`` to host ``dst``; calls ``on_arrival()`` when it
        arrives, or ``on_drop(link name)`` if a cut link had no room for it.

        ``on_arrival`` is called as the only callback of a kernel event (the last hop's
        timer), so it may act as the last thing of that event. ``on_last_hop(arrival_s)``
        is called when the message starts its last hop: from then on nothing (no cut)
        changes when it arrives, at least the last link's latency later."""
        t = Transfer(size_bytes, self._hops(src, dst), on_arrival, on_drop, on_last_hop=on_last_hop)
        t.hop_done = lambda _: self._hop_done(t)
        if not t.hops:
            if on_last_hop is not None:
                on_last_hop(self.sim.now)
            timer = self.sim.timeout(0.0)
            timer.callbacks.append(lambda _: on_arrival())
        else:
            self._offer(t)
        return t

    def _offer(self, t: Transfer) -> None:
        link, d = t.hops[t.hop]
        if not link.up:
            if len(link.queued) >= link.buffer:
                link.n_dropped += 1
                self.sim.recorder.log("drop", link.name, -1, str(t.size_bytes))
                t.on_drop(link.name)
                return
            link.n_queued += 1
            t.queued_s = self.sim.now
            link.queued.append((d, t))
            return
        self._send(link, d, t)

    def _send(self, link: Link, d: int, t: Transfer) -> None:
        env = self.sim.env
        now = env.now
        busy = link.busy_until
        done = (now if now > busy[d] else busy[d]) + t.size_bytes * 8.0 / link.bandwidth_bps
        busy[d] = done
        link.n_sent += 1
        if t.on_last_hop is not None and t.hop == len(t.hops) - 1:
            t.on_last_hop(done + link.latency_s)
        timer = simpy.Timeout(env, done + link.latency_s - now)
        timer.callbacks.append(t.hop_done)  # type: ignore[arg-type]

    def _hop_done(self, t: Transfer) -> None:
        t.hop += 1
        if t.hop == len(t.hops):
            t.on_arrival()
        else:
            self._offer(t)

    # -- failures ------------------------------------------------------------
    def cut(self, name: str) -> None:
        """Cut link ``name``: what reaches it is queued (up to its buffer) or dropped."""
        link = self.links[name]
        if link.up:
            link.up = False
            self.sim.recorder.log("link-down", name)

    def restore(self, name: str) -> None:
        """Restore link ``name`` and send its queue in order."""
        link = self.links[name]
        if not link.up:
            link.up = True
            self.sim.recorder.log("link-up", name, -1, str(len(link.queued)))
            while link.queued:
                d, t = link.queued.popleft()
                self._send(link, d, t)

    def cut_off(self, name: str) -> list[str]:
        """The hosts that cannot reach the backbone while link ``name`` is cut, sorted."""
        link = self.links[name]
        g = self.graph.copy()
        g.remove_edge(link.a, link.b)
        reach = nx.node_connected_component(g, BACKBONE)
        return sorted(h for h in self._hosts if h not in reach)

    def start(self) -> None:
        """Schedule the configured outages (call once every host is attached).

        Raises:
            ValueError: an outage names a link that does not exist.
        """
        for outage in self.config.outages:
            if outage.link not in self.links:
                raise ValueError(f"unknown link {outage.link!r} (expected one of: {', '.join(sorted(self.links))})")
        for outage in self.config.outages:
            self.sim.process(self._outage(outage))

    def _outage(self, outage: OutageConfig) -> Any:
        yield self.sim.timeout(outage.at)
        self.cut(outage.link)
        yield self.sim.timeout(outage.duration)
        self.restore(outage.link)

    def link_table(self) -> list[dict[str, Any]]:
        """One row per link: messages sent, queued while cut and dropped."""
        return [
            {
                "link": link.name,
                "latency_s": link.latency_s,
                "bandwidth_mbps": link.bandwidth_bps / 1e6,
                "sent": link.n_sent,
                "queued": link.n_queued,
                "dropped": link.n_dropped,
                "up": link.up,
            }
            for link in self.links.values()
        ]


@register_fault_kind
class LinkCut(FaultKind):
    """A network link is cut for ``duration``: messages that reach it are queued (up to its
    buffer) or dropped, and sent in order when it is restored (see :class:`PlantNetwork`)."""

    name = "link-cut"
    description = "The link is cut for `duration`: traffic over it is queued up to its buffer, the rest dropped."
    target = "link"

    def accepts(self, entity: Any) -> bool:
        return isinstance(entity, Link)

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        network = ctx.service("network")
        if not isinstance(network, PlantNetwork):
            raise ValueError(f"{entity.name}: a link-cut needs the model's plant network")
        network.cut(entity.name)
        done = ctx.sim.timeout(duration_s)
        done.callbacks.append(lambda _: network.restore(entity.name))
        return Injected(done, (entity.name, *network.cut_off(entity.name)))

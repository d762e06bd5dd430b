"""The plant network: departmental sub-networks attached to a backbone.

The seed's CIM paper: "departmental sub-networks attached to a company
backbone; a single flat network costs 2-3x more and carries more traffic". Each
area has a LAN (a switch ``area/<name>``) to which its computers attach; each
LAN has an uplink to the ``backbone`` switch, to which plant-wide hosts attach.
Links are named ``network/<a>-<b>`` (``network/area1-backbone``,
``network/cell3-area1``).

A message (a :class:`Transfer`) travels hop by hop over the links of its route;
what a link does with it is the link's **kind**, a registered subclass of
:class:`Link` chosen per link type in the ``[network]`` table (``kind``, default
``switched``). The interface of a kind is small: :meth:`Link.offer` (a transfer
reaches the link: send it, queue it or drop it, and have ``t.hop_done`` called
when it is across), :meth:`Link.cut`,
:meth:`Link.restore` and :meth:`Link.stats` (its row of the links table); see
docs/network.md ("A new link kind").

The one kind today, ``switched`` (:class:`SwitchedLink`): store and forward; on
each link a message waits until the link is free (FIFO per direction), takes
``size x 8 / bandwidth`` to send, and ``latency`` to arrive. A **cut** link queues
what reaches it, up to its ``buffer`` messages, and drops the rest (each drop is
reported with the link); when it is restored the queue is sent in order. Only
messages routed over the cut link are affected.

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
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import simpy
from pydantic import Field, field_validator

from ..config import Config, Count, Name, PositiveReal, PositiveSeconds, Seconds, config_error
from ..faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ..sim.simulation import Simulation

__all__ = [
    "LINK_KINDS",
    "AreaConfig",
    "Link",
    "LinkConfig",
    "LinkCut",
    "NetworkConfig",
    "OutageConfig",
    "PlantNetwork",
    "SwitchedLink",
    "Transfer",
    "register_link_kind",
]

BACKBONE = "backbone"


class LinkConfig(Config):
    """A link type: its kind, latency, bandwidth and the messages it queues while cut."""

    doc_title = "link"

    kind: str = Field("switched", description="Link kind (how it carries messages): `switched`.")
    latency: Seconds = Field(0.0005, description="Propagation and switching delay per hop, seconds.")
    bandwidth_mbps: PositiveReal = Field(10.0, description="Bandwidth, Mbit/s (10 Mbit/s: 1980s Ethernet).")
    buffer: Count = Field(64, description="Messages a cut link holds before it drops them.")

    @field_validator("kind", mode="plain")
    @classmethod
    def _registered(cls, value: Any) -> str:
        if not isinstance(value, str) or value not in LINK_KINDS:
            raise config_error(f"got {value!r} (expected one of: {', '.join(LINK_KINDS)})")
        return value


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
    #: The callback of its hop timers, ``hop_done(event)`` (made once per transfer: it calls
    #: :meth:`PlantNetwork.hop_done`).
    hop_done: Callable[[Any], None] | None = None
    #: Called with the arrival time, seconds, when it starts its last hop (see :meth:`PlantNetwork.transmit`).
    on_last_hop: Callable[[float], None] | None = None


class Link:
    """A full-duplex link between two network nodes ``a`` and ``b``: the interface of a link kind.

    A kind subclasses it, sets :attr:`kind` and implements :meth:`offer`; it may
    extend :meth:`cut`, :meth:`restore` and :meth:`stats`, and is registered with
    :func:`register_link_kind`. The network makes one per link, with the link type's
    :class:`LinkConfig`, and calls :meth:`offer` for every transfer that reaches it
    (direction ``d``: 0 from ``a`` to ``b``, 1 from ``b`` to ``a``). The counters
    (:attr:`n_sent`, :attr:`n_queued`, :attr:`n_dropped`) are the kind's to keep.
    """

    __slots__ = (
        "a",
        "b",
        "bandwidth_bps",
        "buffer",
        "latency_s",
        "n_dropped",
        "n_queued",
        "n_sent",
        "name",
        "network",
        "sim",
        "up",
    )

    #: The registered name (``kind`` in a link table).
    kind: ClassVar[str] = ""

    def __init__(self, network: PlantNetwork, name: str, a: str, b: str, config: LinkConfig) -> None:
        self.network = network
        self.sim = network.sim
        self.name = name
        self.a = a
        self.b = b
        self.latency_s = float(config.latency)
        self.bandwidth_bps = config.bandwidth_mbps * 1e6
        self.buffer = config.buffer
        self.up = True
        self.n_sent = 0
        self.n_dropped = 0
        self.n_queued = 0

    def direction(self, frm: str) -> int:
        """0 for traffic from :attr:`a`, 1 from :attr:`b`."""
        return 0 if frm == self.a else 1

    def offer(self, t: Transfer, d: int) -> None:  # pragma: no cover - abstract
        """Transfer ``t`` reaches this link in direction ``d``: carry it and, when it is
        across, have ``t.hop_done`` called as the only callback of a kernel event (a timer;
        it calls :meth:`PlantNetwork.hop_done`), or drop it (``t.on_drop(self.name)``). On the last hop of its route
        (``t.hop == len(t.hops) - 1``) call ``t.on_last_hop(arrival_s)``, if set, as soon
        as its arrival time is certain."""
        raise NotImplementedError

    def cut(self) -> None:
        """The link goes down (logged ``link-down``); what it does with traffic meanwhile is the kind's."""
        if self.up:
            self.up = False
            self.sim.recorder.log("link-down", self.name)

    def restore(self) -> None:
        """The link is back (logged ``link-up``)."""
        if not self.up:
            self.up = True
            self.sim.recorder.log("link-up", self.name)

    def stats(self) -> dict[str, Any]:
        """The link's row of the links table."""
        return {
            "link": self.name,
            "latency_s": self.latency_s,
            "bandwidth_mbps": self.bandwidth_bps / 1e6,
            "sent": self.n_sent,
            "queued": self.n_queued,
            "dropped": self.n_dropped,
            "up": self.up,
        }


#: Registered link kinds by name.
LINK_KINDS: dict[str, type[Link]] = {}

L = TypeVar("L", bound=type[Link])


def register_link_kind(cls: L) -> L:
    """Class decorator: register a :class:`Link` subclass under its ``kind``."""
    if not cls.kind:
        raise ValueError(f"{cls.__name__} has no kind")
    if cls.kind in LINK_KINDS and LINK_KINDS[cls.kind] is not cls:
        raise ValueError(f"link kind {cls.kind!r} is already registered ({LINK_KINDS[cls.kind].__name__})")
    LINK_KINDS[cls.kind] = cls
    return cls


@register_link_kind
class SwitchedLink(Link):
    """A switched, store-and-forward link (the default kind): FIFO per direction, each
    message takes ``size x 8 / bandwidth`` to send and ``latency`` to arrive; while cut it
    queues up to ``buffer`` messages and drops the rest, and sends the queue in order
    when restored."""

    __slots__ = ("busy_until", "queued")
    kind = "switched"

    def __init__(self, network: PlantNetwork, name: str, a: str, b: str, config: LinkConfig) -> None:
        super().__init__(network, name, a, b, config)
        #: When each direction is free again, seconds.
        self.busy_until = [0.0, 0.0]
        #: What reached the link while it was cut: (direction, transfer), in order.
        self.queued: deque[tuple[int, Transfer]] = deque()

    def offer(self, t: Transfer, d: int) -> None:
        if not self.up:
            if len(self.queued) >= self.buffer:
                self.n_dropped += 1
                self.sim.recorder.log("drop", self.name, -1, str(t.size_bytes))
                t.on_drop(self.name)
                return
            self.n_queued += 1
            t.queued_s = self.sim.now
            self.queued.append((d, t))
            return
        self._send(d, t)

    def _send(self, d: int, t: Transfer) -> None:
        env = self.sim.env
        now = env.now
        busy = self.busy_until
        done = (now if now > busy[d] else busy[d]) + t.size_bytes * 8.0 / self.bandwidth_bps
        busy[d] = done
        self.n_sent += 1
        if t.on_last_hop is not None and t.hop == len(t.hops) - 1:
            t.on_last_hop(done + self.latency_s)
        timer = simpy.Timeout(env, done + self.latency_s - now)
        timer.callbacks.append(t.hop_done)  # type: ignore[arg-type]

    def restore(self) -> None:
        """Restore the link and send its queue in order (logged ``link-up`` with the queue's length)."""
        if not self.up:
            self.up = True
            self.sim.recorder.log("link-up", self.name, -1, str(len(self.queued)))
            while self.queued:
                d, t = self.queued.popleft()
                self._send(d, t)


def _short(node: str) -> str:
    return node.rsplit("/", 1)[-1]


class PlantNetwork:
    """The simulated network; see the module docstring."""

    def __init__(self, sim: Simulation, config: NetworkConfig) -> None:
        self.sim = sim
        self.config = config
        import networkx as nx  # here, not with the module: a model without a network imports no networkx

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
        if name in self.links:
            raise ValueError(f"duplicate link {name!r}")
        link = LINK_KINDS[cfg.kind](self, name, a, b, cfg)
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
            import networkx as nx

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
        t.hop_done = lambda _: self.hop_done(t)
        if not t.hops:
            if on_last_hop is not None:
                on_last_hop(self.sim.now)
            timer = self.sim.timeout(0.0)
            timer.callbacks.append(lambda _: on_arrival())
        else:
            link, d = t.hops[0]
            link.offer(t, d)
        return t

    def hop_done(self, t: Transfer) -> None:
        """``t`` is across its current link: offer it to the next, or it has arrived."""
        t.hop += 1
        if t.hop == len(t.hops):
            t.on_arrival()
        else:
            link, d = t.hops[t.hop]
            link.offer(t, d)

    # -- failures ------------------------------------------------------------
    def cut(self, name: str) -> None:
        """Cut link ``name`` (what it then does with traffic is its kind's: a switched link
        queues up to its buffer and drops the rest)."""
        self.links[name].cut()

    def restore(self, name: str) -> None:
        """Restore link ``name`` (a switched link sends its queue in order)."""
        self.links[name].restore()

    def cut_off(self, name: str) -> list[str]:
        """The hosts that cannot reach the backbone while link ``name`` is cut, sorted."""
        link = self.links[name]
        g = self.graph.copy()
        g.remove_edge(link.a, link.b)
        import networkx as nx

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
        """One row per link (:meth:`Link.stats`): messages sent, queued while cut and dropped."""
        return [link.stats() for link in self.links.values()]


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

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
from collections.abc import Callable
from typing import Any

import simpy
from pydantic import Field, field_validator

from ..config import Config, Count, Name, PositiveReal, PositiveSeconds, Seconds, config_error
from ..faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ..sim.simulation import Simulation
from .links import LINK_KINDS, Link, SwitchedLink, Transfer, register_link_kind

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
        self._serial = itertools.count()
        #: Per route (the id of its cached hops): the kind of all its links, or Link (mixed).
        self._kinds: dict[int, type[Link]] = {}
        #: Transfers delivered with one timer over reserved links, and those recalled.
        self.n_reserved = 0
        self.n_recalled = 0
        self._recalled: list[tuple[float, Transfer]] = []
        self._recall_depth = 0
        #: Per (link, direction): the recalled transfers whose timers bring them to it, (time s, transfer).
        self._due: dict[tuple[Link, int], list[tuple[float, Transfer]]] = {}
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
        self._kinds.clear()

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
        t.serial = next(self._serial)
        if not t.hops:
            if on_last_hop is not None:
                on_last_hop(self.sim.now)
            timer = self.sim.timeout(0.0)
            timer.callbacks.append(lambda _: on_arrival())
        elif on_last_hop is not None or len(t.hops) == 1 or not self._reserve(t):
            t.hop_done = lambda _: self.hop_done(t)
            if self._due:
                self._early(t, 0)
            link, d = t.hops[0]
            link.offer(t, d)
        return t

    def _reserve(self, t: Transfer) -> bool:
        """Deliver ``t`` with one timer if every link of its route can hold it ahead
        (:meth:`Link.reservable`): the same times as hop by hop, one kernel event."""
        env = self.sim.env
        now = env.now
        kind = self._kinds.get(id(t.hops))
        if kind is None:
            kinds = {type(link) for link, _ in t.hops}
            kind = self._kinds[id(t.hops)] = kinds.pop() if len(kinds) == 1 else Link
        arrival = kind.reserve_route(t, now)
        if arrival is None:
            return False
        t.arrivals.append(arrival)
        t.reserved = True
        self.n_reserved += 1
        epoch = t.epoch
        timer = simpy.Timeout(env, arrival - now)
        timer.callbacks.append(lambda _: self._arrived(t, epoch))
        return True

    def _arrived(self, t: Transfer, epoch: int) -> None:
        if t.epoch == epoch:  # not recalled
            t.reserved = False
            t.hop = len(t.hops)
            t.on_arrival()

    def recall(self, transfers: list[Transfer], at: Link) -> None:
        """The reservations of ``transfers`` at link ``at`` cannot hold (the link's kind says
        so): from where each is now it goes hop by hop, at the times it would have had
        (``at`` it has not reached yet, even if it would now)."""
        outer = self._recall_depth == 0
        self._recall_depth += 1
        for t in transfers:
            self._recall(t, at)
        self._recall_depth -= 1
        if outer and self._recalled:  # the timers, in the order hop by hop has them
            batch = sorted(self._recalled, key=lambda at: (at[0], *at[1].key(at[1].hop + 1)))
            self._recalled.clear()
            env = self.sim.env
            now = env.now
            for across, t in batch:
                # its current hop's timer, at the time hop by hop it has (exact: see _reserve)
                timer = simpy.Timeout(env, across - now)
                timer.callbacks.append(self._due_timer(t))
                if t.hop + 1 < len(t.hops):
                    # hop by hop its timer is older than those made since: at a tie at the next
                    # link it may have to come first (see _early)
                    self._due.setdefault(t.hops[t.hop + 1], []).append((across, t))

    def _due_timer(self, t: Transfer) -> Callable[[Any], None]:
        epoch = t.epoch

        def due(_: Any) -> None:
            if t.epoch == epoch:
                self._forget_due(t)
                self.hop_done(t)

        return due

    def _forget_due(self, t: Transfer) -> None:
        if t.hop + 1 < len(t.hops):
            key = t.hops[t.hop + 1]
            due = self._due[key]
            due[:] = [e for e in due if e[1] is not t]
            if not due:
                del self._due[key]

    def _early(self, t: Transfer, hop: int) -> None:
        """``t`` reaches link ``hop`` of its route now: first the recalled transfers whose
        timers (made at the recall) fire now too but, hop by hop, would have fired first."""
        due = self._due.get(t.hops[hop])
        if due:
            now = self.sim.now
            mine = (now, *t.key(hop))
            first = sorted(((a, *o.key(o.hop + 1)), o) for a, o in due if (a, *o.key(o.hop + 1)) < mine)
            for _, other in first:
                other.epoch += 1  # its timer does nothing
                self._forget_due(other)
                self.hop_done(other)

    def _recall(self, t: Transfer, at: Link) -> None:
        if not t.reserved:
            return
        now = self.sim.now
        arr = t.arrivals  # one more than its links: the last is its arrival
        hops = t.hops
        hop = 0  # the hop it is on: the last link it has reached
        while hop + 1 < len(hops) and (arr[hop + 1] < now or (arr[hop + 1] == now and hops[hop + 1][0] is not at)):
            hop += 1
        if hop + 1 == len(hops):
            return  # on its last link: nothing ahead to recall
        t.reserved = False
        t.epoch += 1
        self.n_recalled += 1
        if t.hop_done is None:
            t.hop_done = lambda _: self.hop_done(t)
        for k in range(len(hops) - 1, hop, -1):
            link, d = hops[k]
            link.unreserve(t, d, k)
        t.hop = hop
        self._recalled.append((arr[hop + 1], t))
        del arr[hop + 1 :]

    def hop_done(self, t: Transfer) -> None:
        """``t`` is across its current link: offer it to the next, or it has arrived."""
        t.hop += 1
        if t.hop == len(t.hops):
            t.on_arrival()
        else:
            if self._due:
                self._early(t, t.hop)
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

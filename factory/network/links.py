"""Link kinds of the plant network: the :class:`Link` interface, the registry and the
default kind, :class:`SwitchedLink` (see :mod:`factory.network.topology`).

A message in flight is a :class:`Transfer`. Hop by hop, the network offers it to
each link of its route in turn (:meth:`Link.offer`), one kernel event per hop. A
kind that can say in advance when a message will be across it, and hold itself
for it, offers a fast path (:meth:`Link.reservable`, :meth:`Link.reserve`,
:meth:`Link.unreserve`): when every link of a route can, the network delivers
the message with one timer, at the same times as hop by hop, and the kind recalls
the reservation (:meth:`~factory.network.topology.PlantNetwork.recall`) when
other traffic or a cut would change them. A switched link can.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar, cast

import simpy

if TYPE_CHECKING:
    from .topology import LinkConfig, PlantNetwork

__all__ = ["LINK_KINDS", "Link", "SwitchedLink", "Transfer", "register_link_kind"]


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
    #: When it reached (or, reserved, will reach) each link of its route so far, seconds.
    arrivals: list[float] = field(default_factory=list)
    #: The order of its :meth:`PlantNetwork.transmit` call in the run.
    serial: int = 0
    #: Its links are reserved ahead and one timer delivers it (see :meth:`Link.reservable`).
    reserved: bool = False
    #: Counts the recalls of its reservations (a timer of an earlier one does nothing).
    epoch: int = 0

    def key(self, hop: int) -> tuple[float, ...]:
        """Where it stands among transfers reaching link ``hop`` of its route at the same
        instant: hop by hop, they are offered in the order of the timers of their previous
        hops, that is of when those were offered (latest first compared), then of their
        transmissions."""
        arr = self.arrivals
        return (*arr[hop - 1 :: -1], float(self.serial)) if hop else (float(self.serial),)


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

    def reservable(self, t: Transfer, d: int, hop: int, arrival_s: float) -> float | None:
        """Fast path: when ``t``, reaching this link (hop ``hop`` of its route) in direction
        ``d`` at ``arrival_s`` (now for the first hop, else later), would be across (latency
        included), if the kind can say so now and hold the link for it (:meth:`reserve`);
        None (the default): it cannot, the transfer goes hop by hop. A kind that reserves
        must recall the reservation (:meth:`PlantNetwork.recall`) whenever something makes
        it wrong before ``t`` gets there (other traffic that comes first, a cut), so that
        the times are always those of the hop-by-hop :meth:`offer`."""
        return None

    def reserve(self, t: Transfer, d: int, hop: int, arrival_s: float) -> None:  # pragma: no cover - abstract
        """Hold the link for ``t`` as :meth:`reservable` said (it just said a time)."""
        raise NotImplementedError

    @classmethod
    def reserve_route(cls, t: Transfer, now: float) -> float | None:
        """Reserve every link of ``t``'s route (all of this kind) if each can hold it
        (:meth:`reservable`, :meth:`reserve`): its arrival time, seconds, with
        ``t.arrivals`` its arrival at each link; or None, nothing reserved (also when the
        times could differ from hop by hop's in the last bit). A kind may override it with
        a faster loop giving the same result."""
        arr = t.arrivals
        arrival = now
        for hop, (link, d) in enumerate(t.hops):
            arr.append(arrival)
            across = link.reservable(t, d, hop, arrival)
            if across is None:
                arr.clear()
                return None
            arrival = across
        # Hop by hop, a hop's timer fires at (offer time + (across - offer time)): that is
        # ``across`` exactly when the subtraction is (Sterbenz: offer >= across / 2), and so
        # is a recall's timer (now + (across - now)) after ``now``: only then the same times.
        if not (arrival <= 2.0 * now):
            arr.clear()
            return None
        for hop, (link, d) in enumerate(t.hops):
            link.reserve(t, d, hop, arr[hop])
        return arrival

    def unreserve(self, t: Transfer, d: int, hop: int) -> None:  # pragma: no cover - abstract
        """Drop the reservation of ``t`` at hop ``hop`` (it was recalled: it goes hop by hop)."""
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

    __slots__ = ("ahead", "busy_until", "queued")
    kind = "switched"
    #: Whether it holds messages ahead (:meth:`reservable`): a subclass that changes
    #: :meth:`offer` (and not :meth:`reservable`) does not, so every message is offered to it.
    reserves: ClassVar[bool] = True

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "offer" in vars(cls) and "reservable" not in vars(cls):
            cls.reserves = False

    def __init__(self, network: PlantNetwork, name: str, a: str, b: str, config: LinkConfig) -> None:
        super().__init__(network, name, a, b, config)
        #: When each direction is free again, seconds.
        self.busy_until = [0.0, 0.0]
        #: What reached the link while it was cut: (direction, transfer), in order.
        self.queued: deque[tuple[int, Transfer]] = deque()
        #: Per direction, the reservations of transfers that may not have reached it yet, in
        #: the order they reach it: (arrival s, busy_until before, transfer, hop); among those
        #: that reach it at the same instant, in the order of their keys (:meth:`Transfer.key`).
        self.ahead: tuple[list[_Ahead], list[_Ahead]] = ([], [])

    def _pending(self, d: int, now: float) -> list[_Ahead]:
        """The reservations of direction ``d`` not passed at ``now`` (those passed are forgotten)."""
        ahead = self.ahead[d]
        if ahead and ahead[0][0] < now:
            i = 1
            while i < len(ahead) and ahead[i][0] < now:
                i += 1
            del ahead[:i]
        return ahead

    def reservable(self, t: Transfer, d: int, hop: int, arrival_s: float) -> float | None:
        """A switched link holds a message ahead when it is up and every transfer it holds
        reaches it first (so hop by hop it would meet the same queue)."""
        if not self.up or not self.reserves:
            return None
        ahead = self.ahead[d]
        if ahead:
            ahead = self._pending(d, self.sim.env.now)
            if ahead:
                if hop == 0:
                    return None
                last = ahead[-1]
                if last[0] > arrival_s or (last[0] == arrival_s and last[2].key(last[3]) >= t.key(hop)):
                    return None
        busy = self.busy_until[d]
        return (arrival_s if arrival_s > busy else busy) + t.size_bytes * 8.0 / self.bandwidth_bps + self.latency_s

    @classmethod
    def reserve_route(cls, t: Transfer, now: float) -> float | None:
        """:meth:`Link.reserve_route` in one loop per pass, with the arithmetic of :meth:`_send`."""
        if not cls.reserves:
            return None
        arr = t.arrivals
        arrival = now
        bits = t.size_bytes * 8.0
        hops = cast("list[tuple[SwitchedLink, int]]", t.hops)  # the network calls it when all are
        for hop, (link, d) in enumerate(hops):
            arr.append(arrival)
            if link.ahead[d]:  # the general test, with what it holds
                across = link.reservable(t, d, hop, arrival)
                if across is None:
                    arr.clear()
                    return None
                arrival = across
                continue
            if not link.up:
                arr.clear()
                return None
            busy = link.busy_until[d]
            arrival = (arrival if arrival > busy else busy) + bits / link.bandwidth_bps + link.latency_s
        if not (arrival <= 2.0 * now):  # see Link.reserve_route
            arr.clear()
            return None
        for hop, (link, d) in enumerate(hops):
            a = arr[hop]
            free = link.busy_until
            before = free[d]
            free[d] = (a if a > before else before) + bits / link.bandwidth_bps
            link.n_sent += 1
            if hop:
                link.ahead[d].append((a, before, t, hop))
        return arrival

    def reserve(self, t: Transfer, d: int, hop: int, arrival_s: float) -> None:
        busy = self.busy_until
        before = busy[d]
        busy[d] = (arrival_s if arrival_s > before else before) + t.size_bytes * 8.0 / self.bandwidth_bps
        self.n_sent += 1
        if hop:
            self.ahead[d].append((arrival_s, before, t, hop))

    def unreserve(self, t: Transfer, d: int, hop: int) -> None:
        ahead = self.ahead[d]
        for i, (_, before, other, _) in enumerate(ahead):
            if other is t:
                # what was reserved after it counted on it: those go hop by hop too
                self.network.recall([e[2] for e in ahead[i + 1 :][::-1]], self)
                self.busy_until[d] = before
                self.n_sent -= 1
                del ahead[i]
                return

    def _recall_from(self, d: int, t: Transfer) -> None:
        """``t`` reaches the link now: the reservations that, hop by hop, it would come before go hop by hop."""
        now = self.sim.now
        ahead = self._pending(d, now)
        if ahead:
            mine = t.key(t.hop)
            first = [e[2] for e in ahead if e[0] > now or (e[0] == now and e[2].key(e[3]) > mine)]
            self.network.recall(first[::-1], self)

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
        if self.ahead[d]:
            self._recall_from(d, t)
        env = self.sim.env
        now = env.now
        t.arrivals.append(now)
        busy = self.busy_until
        done = (now if now > busy[d] else busy[d]) + t.size_bytes * 8.0 / self.bandwidth_bps
        busy[d] = done
        self.n_sent += 1
        if t.on_last_hop is not None and t.hop == len(t.hops) - 1:
            t.on_last_hop(done + self.latency_s)
        timer = simpy.Timeout(env, done + self.latency_s - now)
        timer.callbacks.append(t.hop_done)  # type: ignore[arg-type]

    def cut(self) -> None:
        """Cut the link: the transfers it holds ahead go hop by hop (they will find it cut)."""
        super().cut()
        now = self.sim.now
        for d in (0, 1):
            self.network.recall([e[2] for e in self._pending(d, now) if e[0] >= now][::-1], self)

    def stats(self) -> dict[str, Any]:
        row = super().stats()
        now = self.sim.now  # reserved, not there yet: not sent yet
        row["sent"] -= sum(1 for ahead in self.ahead for e in ahead if e[0] >= now)
        return row

    def restore(self) -> None:
        """Restore the link and send its queue in order (logged ``link-up`` with the queue's length)."""
        if not self.up:
            self.up = True
            self.sim.recorder.log("link-up", self.name, -1, str(len(self.queued)))
            while self.queued:
                d, t = self.queued.popleft()
                self._send(d, t)


#: A switched link's reservation: (arrival s, busy_until before, transfer, hop).
_Ahead = tuple[float, float, Transfer, int]

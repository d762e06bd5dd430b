"""The message bus: controllers talk to each other only through it.

A controller (a path such as ``cim/area1``) attaches to the bus at its host on the
plant network and registers a handler. ``send`` encodes the message, hands the
bytes to the transport, and returns its :class:`Header`: (source path, per-source
sequence, destination, type, send time, key expression). When the bytes reach the
destination host, the delivery enters the simulation through **one admission step
per simulated instant**: after every other event of that instant, the deliveries
due are sorted by (delivery time, source path, per-source sequence), decoded
from their bytes and handed to their handlers in that order. Nothing depends on
arrival order or wall clock, so a transport that really moves the bytes (zenoh)
can replace :class:`LocalBus` with bit-identical results.

:class:`LocalBus` moves the bytes through the simulated :class:`PlantNetwork`
(latency, bandwidth, cut links); without a network every delivery takes a fixed
``latency_s``.

A :class:`~factory.network.transport.Transport` opens the bus of a run; besides
:meth:`Bus.transport`, a bus has four hooks with defaults for what only some
transports do: where it listens (:meth:`Bus.listening_on`), its own KPIs
(:meth:`Bus.kpis`), faults published from outside (:meth:`Bus.take_injections`)
and the hub of agent processes (:meth:`Bus.agent_hub`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import simpy

from ..sim.recorder import FLUSH_ROWS, RowSink
from ..sim.simulation import Simulation
from .messages import Message, canonical, decode, shareable
from .topology import PlantNetwork
from .transport import TransportError

if TYPE_CHECKING:
    from .transport import AgentHost

__all__ = [
    "HEADER_BYTES",
    "Bus",
    "Delivery",
    "Handler",
    "Header",
    "LocalBus",
    "MessageRecord",
    "MessageRecords",
    "Posted",
    "record_columns",
]

#: Bytes of framing counted on top of a message's encoding (addresses, sequence, checksum).
HEADER_BYTES = 64
#: Decoded payloads kept for other receivers of the same bytes.
_DECODE_CACHE = 256


class Header(NamedTuple):
    """What travels with every message besides its body."""

    source: str
    dest: str
    seq: int
    msg_id: int
    attempt: int
    type: str
    sent_s: float
    key: str


class Delivery(NamedTuple):
    """A message as its receiver gets it."""

    header: Header
    message: Message
    delivered_s: float


Handler = Callable[[Delivery], None]


class Posted(NamedTuple):
    """The key of something other than a bus message admitted with the deliveries of an
    instant (a fieldbus message, :meth:`Bus.post`): sorted with them by (source, seq)."""

    source: str
    seq: int


@dataclass(slots=True)
class MessageRecord:
    """The fate of one transmission (a row of the messages table)."""

    seq: int
    msg_id: int
    attempt: int
    source: str
    dest: str
    type: str
    size_bytes: int
    sent_s: float
    delivered_s: float = math.nan
    status: str = "in-flight"
    link: str = ""

    @property
    def latency_s(self) -> float:
        return self.delivered_s - self.sent_s


class MessageRecords(list[MessageRecord]):
    """The records of the transmissions, in the order they were sent (the messages table).

    With a sink (:meth:`stream`; ``factory.api`` gives it the writer of messages.parquet),
    every ``flush_rows`` records the longest run of finished ones
    (delivered or dropped) from the oldest on is handed to it, column by column, and no
    longer held: what is held is bounded by the messages in flight, not by the horizon.
    :meth:`drain` with ``final`` hands over the rest at the end of the run.
    """

    def __init__(self) -> None:
        super().__init__()
        self.sink: RowSink | None = None
        self.flush_rows = FLUSH_ROWS
        self._next_drain = FLUSH_ROWS

    def stream(self, sink: RowSink, flush_rows: int = FLUSH_ROWS) -> None:
        """Hand the finished records to ``sink`` every ``flush_rows`` records from now on."""
        if flush_rows < 1:
            raise ValueError(f"flush_rows must be >= 1, got {flush_rows}")
        self.sink, self.flush_rows = sink, flush_rows
        self._next_drain = max(flush_rows, 2 * len(self))

    def append(self, record: MessageRecord) -> None:
        super().append(record)
        if self.sink is not None and len(self) >= self._next_drain:
            self.drain()

    def drain(self, final: bool = False) -> None:
        """Hand the finished records from the oldest on (all of them if ``final``) to the sink."""
        if self.sink is None:
            return
        n = len(self)
        if not final:
            n = next((i for i, r in enumerate(self) if r.status == "in-flight"), n)
        if n:
            self.sink.write(record_columns(self[:n]))
            del self[:n]
        self._next_drain = max(self.flush_rows, 2 * len(self))


def record_columns(recs: list[MessageRecord]) -> dict[str, list[Any]]:
    """The messages table's columns of ``recs`` (docs/results.md, messages)."""
    return {
        "seq": [r.seq for r in recs],
        "msg_id": [r.msg_id for r in recs],
        "attempt": [r.attempt for r in recs],
        "source": [r.source for r in recs],
        "dest": [r.dest for r in recs],
        "type": [r.type for r in recs],
        "size_bytes": [r.size_bytes for r in recs],
        "sent_s": [r.sent_s for r in recs],
        "delivered_s": [r.delivered_s for r in recs],
        "latency_s": [r.delivered_s - r.sent_s for r in recs],
        "status": [r.status for r in recs],
        "link": [r.link for r in recs],
    }


class Bus:
    """The interface every transport implements; see the module docstring.

    Subclasses implement :meth:`transport`, which must eventually call
    :meth:`arrive` (at the simulated delivery time) or :meth:`lost`.
    """

    def __init__(self, sim: Simulation, run: str = "run") -> None:
        self.sim = sim
        self.run = run
        self.handlers: dict[str, Handler] = {}
        self.hosts: dict[str, str] = {}
        self.records = MessageRecords()
        self._seq: dict[str, int] = {}
        self._pending: dict[float, list[tuple[Header, bytes]]] = {}
        self._armed: set[float] = set()
        #: Recently decoded payloads (a message sent to several receivers is decoded once;
        #: decoding is a pure function of the bytes, so this changes nothing else), and
        #: the canonical messages sent (:func:`~factory.network.messages.canonical`), which
        #: stand for the decoding of their own bytes.
        self._decoded: dict[bytes, Message] = {}
        #: Called with a controller's path when its process has vanished (see :meth:`vanished`).
        self.presence_hooks: list[Callable[[str], None]] = []
        #: Destination path -> ``hook(header, payload, arrival_s)``, called as soon as the arrival
        #: time of a message to it is certain (it started its last hop): a controller in another
        #: process learns of it ahead (see :mod:`factory.cim.remote`).
        self.lookahead: dict[str, Callable[[Header, bytes, float], None]] = {}

    # -- endpoints -----------------------------------------------------------
    def attach(self, path: str, handler: Handler, host: str | None = None) -> None:
        """Deliver messages addressed to ``path`` to ``handler``; ``path`` runs on ``host``."""
        if path in self.handlers:
            raise ValueError(f"{path!r} is already attached to the bus")
        self.handlers[path] = handler
        self.hosts[path] = host or path

    def key(self, dest: str, mtype: str) -> str:
        """The key expression of a message: ``factory/<run>/<dest path>/<type>``."""
        return f"factory/{self.run}/{dest}/{mtype}"

    # -- sending -------------------------------------------------------------
    def send(self, source: str, dest: str, msg: Message, *, msg_id: int | None = None, attempt: int = 0) -> Header:
        """Send ``msg`` from ``source`` to ``dest``; ``msg_id`` marks a retry of an earlier send."""
        if source not in self.handlers:
            raise ValueError(f"{source!r} is not attached to the bus")
        if dest not in self.handlers:
            raise ValueError(f"{source}: no receiver {dest!r} on the bus")
        seq = self._seq.get(source, 0)
        self._seq[source] = seq + 1
        header = Header(
            source,
            dest,
            seq,
            seq if msg_id is None else msg_id,
            attempt,
            msg.TYPE,
            self.sim.now,
            self.key(dest, msg.TYPE),
        )
        payload = msg.encode()
        if canonical(msg):
            # the receiver of these very bytes gets the message itself (what decoding them
            # would give: an equal message, values of the same types), not a decoded copy
            cache = self._decoded
            if len(cache) >= _DECODE_CACHE:
                cache.clear()
            cache[payload] = msg
        size = len(payload) + msg.payload_size() + HEADER_BYTES
        record = MessageRecord(seq, header.msg_id, attempt, source, dest, msg.TYPE, size, header.sent_s)
        self.records.append(record)
        self.transport(header, payload, size, record)
        return header

    def transport(self, header: Header, payload: bytes, size: int, record: MessageRecord) -> None:  # pragma: no cover
        """Move ``payload`` to ``header.dest``'s host; call :meth:`arrive` or :meth:`lost`."""
        raise NotImplementedError

    # -- receiving -----------------------------------------------------------
    def arrive(self, header: Header, payload: bytes, record: MessageRecord, *, sole: bool = False) -> None:
        """The bytes reached the destination host now; they are admitted this instant.

        ``sole``: the caller is the only callback of the kernel event being
        processed. Then, if nothing else is scheduled for this instant and no
        other delivery is waiting for it, the admission step runs at once: what
        happens is exactly what the deferred admission would do (it would be the
        next event), one kernel event sooner.
        """
        now = self.sim.now
        record.delivered_s = now
        record.status = "delivered"
        batch = self._pending.get(now)
        if batch is not None:
            batch.append((header, payload))
            return
        if sole and self.sim.env.peek() > now:
            self._admit(now, [(header, payload)])
            return
        self._pending[now] = [(header, payload)]
        self._armed.add(now)
        self._defer_admission()

    def post(self, source: str, seq: int, action: Callable[[], None], *, sole: bool = False) -> None:
        """Admit ``action`` now, with this instant's deliveries, in (``source``, ``seq``) order
        among them: how a fieldbus message reaches its receiver (:mod:`factory.cim.fieldbus`).
        ``sole``: as in :meth:`arrive`."""
        now = self.sim.now
        item = (Posted(source, seq), action)
        batch = self._pending.get(now)
        if batch is not None:
            batch.append(item)  # type: ignore[arg-type]
            return
        if sole and self.sim.env.peek() > now:
            self._admit(now, [item])  # type: ignore[list-item]
            return
        self._pending[now] = [item]  # type: ignore[list-item]
        self._armed.add(now)
        self._defer_admission()

    def announcer(self, header: Header, payload: bytes) -> Callable[[float], None] | None:
        """The ``on_last_hop`` callback of a transmission (None when nobody looks ahead at
        ``header.dest``): transports pass it to :meth:`PlantNetwork.transmit`."""
        hook = self.lookahead.get(header.dest)
        if hook is None:
            return None
        return lambda arrival_s: hook(header, payload, arrival_s)

    def lost(self, record: MessageRecord, link: str) -> None:
        """The message was dropped at ``link``."""
        record.status = "dropped"
        record.link = link

    def _defer_admission(self) -> None:
        ev = self.sim.event()
        ev.callbacks.append(self._admission)
        ev.succeed()

    def _admission(self, _: simpy.Event) -> None:
        env = self.sim.env
        now = env.now
        if env.peek() == now:  # other events of this instant first
            self._defer_admission()
            return
        self._armed.discard(now)
        self._admit(now, self._pending.pop(now, []))

    def _admit(self, now: float, due: list[tuple[Header, bytes]]) -> None:
        """The admission step of instant ``now``: decode and hand over in (source, seq) order."""
        if len(due) > 1:
            due.sort(key=lambda hp: (hp[0].source, hp[0].seq))
        log = self.sim.recorder.log
        cache = self._decoded
        receive, delivered = self.receive, self.delivered
        for header, payload in due:
            if type(header) is Posted:
                payload()
                continue
            payload = receive(header, payload)
            message = cache.get(payload)
            if message is None:
                message = decode(payload)
                if shareable(type(message)):
                    if len(cache) >= _DECODE_CACHE:
                        cache.clear()
                    cache[payload] = message
            log("deliver", header.dest, -1, f"{header.type} {header.source}#{header.seq}")
            delivered(header, payload, now)
            self.handlers[header.dest](Delivery(header, message, now))

    def receive(self, header: Header, payload: bytes) -> bytes:
        """Hook: the bytes the receiver gets for ``header`` (a transport that moves them for
        real returns what it moved; the default, the bytes sent)."""
        return payload

    def delivered(self, header: Header, payload: bytes, now: float) -> None:
        """Hook: called for every delivery, before the handler (telemetry)."""

    def vanished(self, path: str) -> None:
        """The controller at ``path`` is gone (its process died: its liveliness token
        vanished); tell whoever watches presence (area controllers)."""
        self.sim.recorder.log("vanished", path)
        for hook in tuple(self.presence_hooks):
            hook(path)

    def close(self) -> None:
        """Release what the transport holds (sessions, sockets); the default holds nothing."""

    # -- what only some transports do ------------------------------------------
    def listening_on(self) -> str | None:
        """Where this bus listens for tools and agents from outside (an endpoint such as
        ``tcp/127.0.0.1:7447``), or None (default): nowhere."""
        return None

    def kpis(self) -> dict[str, Any]:
        """The transport's own KPIs of the run (added to ``RunResult.kpis``); default none."""
        return {}

    def take_injections(self, offer: Callable[[bytes], object]) -> None:
        """Hand every fault published from outside to ``offer`` (bytes of a JSON table; see
        :class:`~factory.faults.live.LiveFaults`), also those that came before. Only a bus
        whose transport :meth:`~factory.network.transport.Transport.accepts_injections`
        is asked; the default refuses."""
        raise TransportError(f"{type(self).__name__} receives no injections from outside")

    def agent_hub(self) -> AgentHost:
        """The hub agent processes of this run connect to (a bus whose transport has
        :meth:`~factory.network.transport.Transport.agents` overrides it); the default refuses."""
        raise TransportError(f"{type(self).__name__} cannot host agent processes (bus='zenoh' can)")

    # -- results -------------------------------------------------------------
    def columns(self) -> dict[str, list[Any]]:
        """The messages table as columns (the rows of :meth:`table`, column by column; with a
        sink on :attr:`records`, only the records it still holds)."""
        return record_columns(self.records)

    def table(self) -> list[dict[str, Any]]:
        """One row per transmission (see docs/results.md, messages; with a sink on
        :attr:`records`, only the records it still holds)."""
        return [
            {
                "seq": r.seq,
                "msg_id": r.msg_id,
                "attempt": r.attempt,
                "source": r.source,
                "dest": r.dest,
                "type": r.type,
                "size_bytes": r.size_bytes,
                "sent_s": r.sent_s,
                "delivered_s": r.delivered_s,
                "latency_s": r.latency_s,
                "status": r.status,
                "link": r.link,
            }
            for r in self.records
        ]


class LocalBus(Bus):
    """Delivers through the simulated plant network (or with a fixed latency without one)."""

    def __init__(
        self, sim: Simulation, network: PlantNetwork | None = None, run: str = "run", latency_s: float = 0.001
    ) -> None:
        super().__init__(sim, run)
        self.network = network
        self.latency_s = latency_s

    def transport(self, header: Header, payload: bytes, size: int, record: MessageRecord) -> None:
        if self.network is None:
            timer = self.sim.timeout(self.latency_s)
            timer.callbacks.append(lambda _: self.arrive(header, payload, record, sole=True))
            return
        self.network.transmit(
            self.hosts[header.source],
            self.hosts[header.dest],
            size,
            lambda: self.arrive(header, payload, record, sole=True),
            lambda link: self.lost(record, link),
            self.announcer(header, payload),
        )

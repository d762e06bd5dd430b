"""A controller's connection to the bus: commands acknowledged and retried, duplicates dropped.

Commands (message types with ``ACK = True``) are acknowledged by the receiver
with an :class:`Ack` naming the command's ``(source, msg_id)``. The sender waits
``ack_timeout_s``; without an ack it sends the command again (same ``msg_id``,
next ``attempt``), up to ``retries`` times, then gives up: the event returned by
:meth:`Endpoint.send` fires with ``False`` and a ``give-up`` event is logged.
A receiver hands each command to its controller once, however many copies
arrive, and acknowledges every copy (the first ack may have been lost).

Nothing is lost to a crash of the receiver: the endpoint keeps the commands it
gave up on, and a journal of the other messages it sent in the last
``journal_s`` seconds. When a destination says it is back from a crash (down
since ``since_s``), :meth:`Endpoint.resend` sends it again the commands given up
on and the journaled messages sent from ``since_s - JOURNAL_GRACE_S`` on (the
grace covers messages in flight when it went down), all with their own
``msg_id``, so a copy the receiver did get is dropped as a duplicate. While the
endpoint itself is down (``alive`` false) its timers do nothing;
:meth:`Endpoint.resume` sends every command still unacknowledged again when it
is back. Messages dropped by a cut link are retried only if they are commands.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import simpy

from .bus import Bus, Delivery
from .messages import Ack, Message

__all__ = ["JOURNAL_GRACE_S", "Endpoint"]

#: How far before a destination's crash the journal is replayed to it, seconds.
JOURNAL_GRACE_S = 5.0


@dataclass
class _Pending:
    dest: str
    message: Message
    event: simpy.Event
    attempt: int = 0  # of the last transmission (numbers every copy sent)
    tries: int = 0  # retries in this round (resend and resume start a new round)


class Endpoint:
    """``path`` on ``bus`` at ``host``; ``on_message(delivery)`` gets each message once."""

    def __init__(
        self,
        bus: Bus,
        path: str,
        on_message: Callable[[Delivery], None],
        *,
        host: str | None = None,
        ack_timeout_s: float = 0.5,
        retries: int = 3,
        journal_s: float = 3600.0,
    ) -> None:
        if ack_timeout_s <= 0:
            raise ValueError(f"{path}: ack_timeout_s must be > 0")
        self.bus = bus
        self.sim = bus.sim
        self.path = path
        self.on_message = on_message
        self.ack_timeout_s = ack_timeout_s
        self.retries = retries
        self._pending: dict[int, _Pending] = {}
        self._given_up: dict[int, _Pending] = {}
        self.journal_s = journal_s
        #: Per destination: (sent at s, msg_id, message) of the messages that are not commands.
        self._journal: dict[str, deque[tuple[float, int, Message]]] = {}
        #: Per source, one bit per msg_id received (ids are the sender's send sequence,
        #: 0, 1, 2, ...): a bitmap instead of a set of (source, id) pairs, so remembering
        #: every message received costs 1 bit per id a sender used, not ~100 bytes.
        self._seen: dict[str, bytearray] = {}
        self.n_duplicates = 0
        self.n_retries = 0
        self.n_given_up = 0
        self.n_resent = 0
        #: Whether the controller behind this endpoint is running (a crashed one hears nothing).
        self.alive = True
        self._sent: simpy.Event | None = None
        bus.attach(path, self._receive, host)

    def send(self, dest: str, message: Message) -> simpy.Event:
        """Send ``message``; for a command the event fires with ``True`` once it is
        acknowledged, or ``False`` when the retries are used up. For other messages
        (fire and forget) it is an event that has already succeeded with ``True``,
        shared by all such sends of this endpoint: ``yield`` it, do not add callbacks."""
        header = self.bus.send(self.path, dest, message)
        if not message.ACK:
            journal = self._journal.get(dest)
            if journal is None:
                journal = self._journal[dest] = deque()
            now = header.sent_s
            journal.append((now, header.msg_id, message))
            horizon = now - self.journal_s
            while journal[0][0] < horizon:
                journal.popleft()
            if self._sent is None:
                self._sent = self.sim.event().succeed(True)
            return self._sent
        ev = self.sim.event()
        pending = _Pending(dest, message, ev)
        self._pending[header.msg_id] = pending
        self._arm(header.msg_id, 0)
        return ev

    def _arm(self, msg_id: int, attempt: int) -> None:
        timer = self.sim.timeout(self.ack_timeout_s)
        timer.callbacks.append(lambda _: self._timeout(msg_id, attempt))

    def _timeout(self, msg_id: int, attempt: int) -> None:
        pending = self._pending.get(msg_id)
        if pending is None or pending.attempt != attempt:
            return  # acknowledged, or a newer attempt is under way
        if not self.alive:
            return
        if pending.tries >= self.retries:
            del self._pending[msg_id]
            self._given_up[msg_id] = pending
            self.n_given_up += 1
            self.sim.recorder.log("give-up", self.path, -1, f"{pending.message.TYPE}#{msg_id}>{pending.dest}")
            if not pending.event.triggered:
                pending.event.succeed(False)
            return
        pending.tries += 1
        self.n_retries += 1
        self._transmit(msg_id, pending)

    def _transmit(self, msg_id: int, pending: _Pending) -> None:
        """Send another copy of a command (the next attempt) and wait for its ack."""
        pending.attempt += 1
        self.bus.send(self.path, pending.dest, pending.message, msg_id=msg_id, attempt=pending.attempt)
        self._arm(msg_id, pending.attempt)

    @property
    def given_up(self) -> int:
        """Commands given up on and not sent again since."""
        return len(self._given_up)

    def resend(self, dest: str, since_s: float) -> int:
        """``dest`` is back from a crash (down since ``since_s``): send it again the commands
        given up on (with a fresh round of retries) and the journaled messages sent since
        ``since_s - JOURNAL_GRACE_S``; returns how many."""
        again = [(i, p) for i, p in self._given_up.items() if p.dest == dest]
        for msg_id, pending in again:
            del self._given_up[msg_id]
            pending.tries = 0
            self._pending[msg_id] = pending
            self._transmit(msg_id, pending)
        start = since_s - JOURNAL_GRACE_S
        replay = [(i, m) for t, i, m in self._journal.get(dest, ()) if t >= start]
        for msg_id, message in replay:
            self.bus.send(self.path, dest, message, msg_id=msg_id, attempt=1)
        n = len(again) + len(replay)
        if n:
            self.n_resent += n
            self.sim.recorder.log("resend", self.path, -1, f"{n}>{dest}")
        return n

    def resume(self) -> int:
        """Back after being down: send every command not acknowledged yet again (those
        whose timers ran out while it was down, and those given up on); returns how many."""
        for msg_id, pending in self._given_up.items():
            self._pending[msg_id] = pending
        self._given_up.clear()
        for msg_id, pending in sorted(self._pending.items()):
            pending.tries = 0
            self._transmit(msg_id, pending)
        return len(self._pending)

    def _receive(self, delivery: Delivery) -> None:
        if not self.alive:
            return
        msg = delivery.message
        header = delivery.header
        if isinstance(msg, Ack):
            if msg.of_source != self.path:
                return
            pending = self._pending.pop(msg.of_id, None) or self._given_up.pop(msg.of_id, None)
            if pending is not None and not pending.event.triggered:
                pending.event.succeed(msg.status == "ok")
            return
        if msg.ACK:
            self.bus.send(self.path, header.source, Ack(of_source=header.source, of_id=header.msg_id))
        if _seen_before(self._seen, header.source, header.msg_id):
            self.n_duplicates += 1
            return
        self.on_message(delivery)


def _seen_before(seen: dict[str, bytearray], source: str, msg_id: int) -> bool:
    """Whether ``msg_id`` of ``source`` was received before; marks it received.

    >>> seen: dict[str, bytearray] = {}
    >>> [_seen_before(seen, "a", i) for i in (0, 9, 0, 9, 10)]
    [False, False, True, True, False]
    >>> _seen_before(seen, "b", 0), len(seen["a"]) >= 2
    (False, True)
    """
    if msg_id < 0:
        raise ValueError(f"{source}: message id {msg_id} is negative")
    bits = seen.get(source)
    if bits is None:
        bits = seen[source] = bytearray(64)
    byte = msg_id >> 3
    if byte >= len(bits):
        # grow by at least half again, so a long run extends its bitmaps a few dozen times
        bits.extend(bytes(max(byte + 1 - len(bits), len(bits) >> 1)))
    mask = 1 << (msg_id & 7)
    if bits[byte] & mask:
        return True
    bits[byte] |= mask
    return False

"""A controller's connection to the bus: commands acknowledged and retried, duplicates dropped.

Commands (message types with ``ACK = True``) are acknowledged by the receiver
with an :class:`Ack` naming the command's ``(source, msg_id)``. The sender waits
``ack_timeout_s``; without an ack it sends the command again (same ``msg_id``,
next ``attempt``), up to ``retries`` times, then gives up: the event returned by
:meth:`Endpoint.send` fires with ``False`` and a ``give-up`` event is logged.
A receiver hands each command to its controller once, however many copies
arrive, and acknowledges every copy (the first ack may have been lost).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import simpy

from .bus import Bus, Delivery
from .messages import Ack, Message

__all__ = ["Endpoint"]


@dataclass
class _Pending:
    dest: str
    message: Message
    event: simpy.Event
    attempt: int = 0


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
        self._seen: set[tuple[str, int]] = set()
        self.n_duplicates = 0
        self.n_retries = 0
        self.n_given_up = 0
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
        if attempt >= self.retries:
            del self._pending[msg_id]
            self.n_given_up += 1
            self.sim.recorder.log("give-up", self.path, -1, f"{pending.message.TYPE}#{msg_id}>{pending.dest}")
            pending.event.succeed(False)
            return
        pending.attempt += 1
        self.n_retries += 1
        self.bus.send(self.path, pending.dest, pending.message, msg_id=msg_id, attempt=pending.attempt)
        self._arm(msg_id, pending.attempt)

    def _receive(self, delivery: Delivery) -> None:
        if not self.alive:
            return
        msg = delivery.message
        header = delivery.header
        if isinstance(msg, Ack):
            pending = self._pending.pop(msg.of_id, None)
            if pending is not None and msg.of_source == self.path:
                pending.event.succeed(msg.status == "ok")
            return
        if msg.ACK:
            self.bus.send(self.path, header.source, Ack(of_source=header.source, of_id=header.msg_id))
        key = (header.source, header.msg_id)
        if key in self._seen:
            self.n_duplicates += 1
            return
        self._seen.add(key)
        self.on_message(delivery)

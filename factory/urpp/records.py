"""Records and counters of the URPP network model (seconds, bits); see :mod:`factory.urpp.switching`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import simpy

__all__ = ["MessageRecord", "NetworkStats"]


# -- records and statistics -------------------------------------------------------------


@dataclass(slots=True, eq=False)
class MessageRecord:
    """What happened to one message (times in seconds of simulated time).

    Attributes:
        id: sequence number in the network (from 0).
        src, dst: sending and receiving processor.
        length_bits: message length L, bits.
        multicast: whether it was sent over every path.
        copies: copies sent (paths taken).
        sent_s: time of :meth:`SwitchNetwork.send`.
        injected_s: time the message started on the sender's processor link
            (after waiting in the send queue); ``nan`` if it never did.
        delivered_s: time the first copy's tail reached the receiver; ``nan`` if none did.
        tag: routing tag of the path of the first copy delivered (``None`` until then).
        hops_cut_through, hops_buffered: that copy's switch hops cut through and buffered.
        duplicates: copies received after the first.
        dropped: copies dropped by failed elements.
        delivered_event: succeeds with this record when the first copy arrives.
    """

    id: int
    src: int
    dst: int
    length_bits: int
    multicast: bool
    copies: int
    sent_s: float
    delivered_event: simpy.Event = field(repr=False)
    injected_s: float = math.nan
    delivered_s: float = math.nan
    tag: tuple[int, ...] | None = None
    hops_cut_through: int = 0
    hops_buffered: int = 0
    duplicates: int = 0
    dropped: int = 0
    outstanding: int = field(default=1, repr=False)

    @property
    def delivered(self) -> bool:
        """Whether a copy has reached the receiver."""
        return not math.isnan(self.delivered_s)

    @property
    def lost(self) -> bool:
        """Whether every copy has been dropped (the message will never arrive)."""
        return self.outstanding == 0 and not self.delivered

    @property
    def latency_s(self) -> float:
        """Delivery time minus send time, seconds (``nan`` if not delivered)."""
        return self.delivered_s - self.sent_s


@dataclass(slots=True)
class NetworkStats:
    """Counters of a :class:`SwitchNetwork` (since the start or the end of the warm-up).

    A *hop* is one message copy passing one switch; it is *cut through* when the copy
    left on its output link without waiting (never, for store-and-forward).

    Attributes:
        sent: messages sent. delivered: messages whose first copy arrived.
        duplicates: copies received after the first. lost: messages all of whose copies
        were dropped. copies_dropped: copies dropped by failed elements.
        hops, hops_cut_through: switch hops, and those cut through.
        latency_sum_s: sum of the latencies of the delivered messages, seconds.
    """

    sent: int = 0
    delivered: int = 0
    duplicates: int = 0
    lost: int = 0
    copies_dropped: int = 0
    hops: int = 0
    hops_cut_through: int = 0
    latency_sum_s: float = 0.0

    @property
    def hops_buffered(self) -> int:
        """Hops that waited in a switch buffer (all hops, for store-and-forward)."""
        return self.hops - self.hops_cut_through

    @property
    def cut_through_fraction(self) -> float:
        """Share of hops cut through (``nan`` before the first hop)."""
        return self.hops_cut_through / self.hops if self.hops else math.nan

    @property
    def latency_mean_s(self) -> float:
        """Mean latency of the delivered messages, seconds (``nan`` if none)."""
        return self.latency_sum_s / self.delivered if self.delivered else math.nan

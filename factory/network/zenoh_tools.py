"""Tools that talk to a running zenoh simulation from outside: watch it, inject faults.

* :func:`watch` connects a client session to a simulation's hub, subscribes to the
  telemetry key of every run (``factory/*/@telemetry``) through a ring buffer (a
  slow reader loses the oldest lines, it never holds the simulation up), and
  writes one JSON line per delivered message whose key matches ``keyexpr``
  (simulated time ``t_s``, ``key``, ``type``, ``source``, ``dest``, ``payload``,
  the running number ``n``). It counts the lines it missed from the gaps in ``n``.
* :func:`inject` publishes one fault table (JSON) on ``factory/<run>/@inject``
  (or ``factory/@inject``, heard by every run of the hub).

Both connect only where they are told (no scouting) and close their session.
"""

from __future__ import annotations

import json
import time
from typing import Any, TextIO

from .zenoh_bus import client_config

__all__ = ["WatchStats", "inject", "watch"]


class WatchStats:
    """What a watcher saw: lines written, lines missed (gaps in the running number)."""

    def __init__(self) -> None:
        self.written = 0
        self.received = 0
        self.missed = 0
        self.last_n = 0


def watch(
    connect: str,
    keyexpr: str = "factory/**",
    out: TextIO | None = None,
    *,
    count: int | None = None,
    timeout_s: float | None = None,
    ring: int = 4096,
    stall_s: float = 0.0,
) -> WatchStats:
    """Print telemetry lines of the simulation at ``connect`` until ``count`` lines were
    written, ``timeout_s`` seconds passed without a line, or Ctrl-C.

    ``stall_s`` sleeps after each line (a deliberately slow watcher, for tests).
    """
    import sys

    import zenoh

    stream = out if out is not None else sys.stdout
    stats = WatchStats()
    want = zenoh.KeyExpr(keyexpr)
    session = zenoh.open(client_config(connect))
    try:
        sub = session.declare_subscriber("factory/*/@telemetry", zenoh.handlers.RingChannel(ring))
        idle_since = time.monotonic()
        while count is None or stats.written < count:
            sample = sub.try_recv()
            if sample is None:
                if timeout_s is not None and time.monotonic() - idle_since > timeout_s:
                    break
                time.sleep(0.002)
                continue
            idle_since = time.monotonic()
            line: dict[str, Any] = json.loads(sample.payload.to_bytes())
            stats.received += 1
            n = int(line.get("n", 0))
            if stats.last_n and n > stats.last_n + 1:
                stats.missed += n - stats.last_n - 1
            stats.last_n = max(stats.last_n, n)
            if not want.intersects(zenoh.KeyExpr(str(line.get("key", "")))):
                continue
            stream.write(json.dumps(line, separators=(",", ":")) + "\n")
            stats.written += 1
            if stall_s:
                time.sleep(stall_s)
        sub.undeclare()
    finally:
        session.close()
    return stats


def inject(connect: str, fault: dict[str, Any], run: str | None = None, *, settle_s: float = 0.5) -> None:
    """Publish ``fault`` (a fault table) to the simulation at ``connect``.

    ``settle_s``: time to let the session reach the hub before publishing and to
    flush after (zenoh sends asynchronously).
    """
    import zenoh

    key = f"factory/{run}/@inject" if run else "factory/@inject"
    session = zenoh.open(client_config(connect))
    try:
        time.sleep(settle_s)
        session.put(key, json.dumps(fault), congestion_control=zenoh.CongestionControl.BLOCK)
        time.sleep(settle_s)
    finally:
        session.close()

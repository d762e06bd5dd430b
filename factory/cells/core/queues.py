"""Input queues: where parts wait for a server, with blocking producers.

A queue is the *inlet* of a node. Producers call ``try_put`` (accepted now or
not) and, when refused, ``put`` for an event that fires when the part is taken
in (blocking after service). Consumers call ``try_get`` and, when nothing is
there, ``get`` for an event that fires with the part. Waiting producers and
consumers are served first come, first served. Capacity counts parts waiting
(not parts in service); capacity 0 means direct hand-over only.

Every accepted part is logged (``arrive``); a part that has not entered the
system yet (``entered is None``) enters it on acceptance, so WIP and lead time
start when a part leaves its source.

>>> from factory.sim import Simulation
>>> sim = Simulation()
>>> q = Queue(sim, "cells/q", capacity=1)
>>> a, b = sim.recorder.new_part("w", "cells/src"), sim.recorder.new_part("w", "cells/src")
>>> q.try_put(a, "cells/src"), q.try_put(b, "cells/src")
(True, False)
>>> q.try_get() is a
True
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping

import simpy

from ...sim.part import Part
from ...sim.simulation import Simulation
from ...sim.states import TimeWeighted

__all__ = ["Inlet", "ModelError", "Queue", "TypedQueue"]


class ModelError(RuntimeError):
    """A model that cannot go on (a part type a node cannot take, ...)."""


class _Put(simpy.Event):
    __slots__ = ("part", "ptype", "src")

    def __init__(self, env: simpy.Environment, part: Part, src: str) -> None:
        super().__init__(env)
        self.part = part
        self.src = src
        self.ptype = part.type


class _Get(simpy.Event):
    __slots__ = ("hold", "ptype")

    def __init__(self, env: simpy.Environment, ptype: str | None, hold: bool = False) -> None:
        super().__init__(env)
        self.ptype = ptype
        self.hold = hold


class Inlet:
    """What a producer sees of a node: ``try_put``, ``put``, ``cancel_put``; and what the
    node's statistics read of it (:meth:`parts_in`, :meth:`queue_stats`, :meth:`reset`,
    :meth:`close`; the defaults: nothing counted, nothing waits in it)."""

    def try_put(self, part: Part, src: str) -> bool:  # pragma: no cover - interface
        raise NotImplementedError

    def put(self, part: Part, src: str) -> simpy.Event:  # pragma: no cover - interface
        raise NotImplementedError

    def cancel_put(self, event: simpy.Event) -> bool:  # pragma: no cover - interface
        raise NotImplementedError

    def parts_in(self) -> int:
        """Parts accepted since the last reset."""
        return 0

    def queue_stats(self) -> tuple[float, float, int] | None:
        """(time-weighted number waiting in it, part-seconds; seconds waited by the parts that
        left it; how many left) since the last reset, or ``None`` if parts never wait in it."""
        return None

    def reset(self, now: float) -> None:
        """Warm-up at ``now`` (s): statistics start over."""

    def close(self, now: float) -> None:
        """End of the run at ``now`` (s): close the time-weighted statistics."""


class Queue(Inlet):
    """A FIFO queue of capacity ``capacity`` (``math.inf`` = unbounded).

    ``try_get(ptype)`` takes the first part of that type (any type if ``None``).
    With ``hold=True`` the part stays counted in the queue until
    :meth:`release` (a buffer whose mover holds the head while it is blocked).

    Statistics since the last reset: ``length`` (time-weighted number waiting),
    ``wait_sum``/``wait_n`` (seconds waited by parts that left the queue) and
    ``n_in`` (parts accepted).
    """

    def __init__(self, sim: Simulation, path: str, capacity: float = math.inf) -> None:
        if capacity < 0:
            raise ValueError(f"{path}: capacity must be >= 0, got {capacity}")
        self.sim = sim
        self.env = sim.env
        self.path = path
        self.capacity = capacity
        self.items: deque[Part] = deque()
        self.held = 0
        self.getters: deque[_Get] = deque()
        self.putters: deque[_Put] = deque()
        self.length = TimeWeighted(0.0)
        self.wait_sum = 0.0
        self.wait_n = 0
        self.n_in = 0
        self._rec = sim.recorder

    def __len__(self) -> int:
        return len(self.items)

    # -- producer side -------------------------------------------------------

    def try_put(self, part: Part, src: str) -> bool:
        """Take ``part`` in now if a consumer waits for it or there is room."""
        if self.getters:
            for g in self.getters:
                if g.ptype is None or g.ptype == part.type:
                    self.getters.remove(g)
                    self._accept(part, src)
                    if g.hold:
                        self._hold_new(part)
                    else:
                        self.wait_n += 1
                    g.succeed(part)
                    return True
        if len(self.items) + self.held < self.capacity:
            self._accept(part, src)
            now = self.env.now
            part.queued_at = now
            self.items.append(part)
            self.length.add(1, now)
            return True
        return False

    def put(self, part: Part, src: str) -> simpy.Event:
        """An event that fires when ``part`` has been taken in (FIFO among producers)."""
        ev = _Put(self.env, part, src)
        if self.try_put(part, src):
            ev.succeed()
        else:
            self.putters.append(ev)
        return ev

    def cancel_put(self, event: simpy.Event) -> bool:
        """Withdraw a pending put; ``False`` if it was already served."""
        try:
            self.putters.remove(event)  # type: ignore[arg-type]
        except ValueError:
            return False
        return True

    def _accept(self, part: Part, src: str) -> None:
        if part.entered is None:
            self._rec.enter(part)
        self.n_in += 1
        self._rec.log("arrive", self.path, part.id, src)

    def _admit(self) -> None:
        """Let waiting producers in while there is room."""
        while self.putters and len(self.items) + self.held < self.capacity:
            p = self.putters.popleft()
            if not self.try_put(p.part, p.src):  # pragma: no cover - room was checked
                self.putters.appendleft(p)
                break
            p.succeed()

    # -- consumer side -------------------------------------------------------
    def count(self, ptype: str | None = None) -> int:
        """Parts waiting (of type ``ptype``)."""
        if ptype is None:
            return len(self.items)
        return sum(1 for p in self.items if p.type == ptype)

    def try_get(self, ptype: str | None = None, hold: bool = False) -> Part | None:
        """Take the first waiting part (of type ``ptype``), or ``None``."""
        items = self.items
        part: Part | None = None
        if items:
            if ptype is None or items[0].type == ptype:
                part = items.popleft()
            else:
                for p in items:
                    if p.type == ptype:
                        part = p
                        break
                if part is not None:
                    items.remove(part)
        if part is None:
            # A producer may be waiting with what is asked (capacity 0, or a full
            # queue of other types): hand it over directly.
            for put in self.putters:
                if ptype is None or put.ptype == ptype:
                    self.putters.remove(put)
                    self._accept(put.part, put.src)
                    if hold:
                        self._hold_new(put.part)
                    else:
                        self.wait_n += 1
                    put.succeed()
                    return put.part
            return None
        if hold:
            self.held += 1
        else:
            now = self.env.now
            self.length.add(-1, now)
            self.wait_sum += now - part.queued_at
            self.wait_n += 1
        if self.putters:
            self._admit()
        return part

    def _hold_new(self, part: Part) -> None:
        # A part handed over directly to a holding consumer: it is in the queue now.
        self.held += 1
        part.queued_at = self.env.now
        self.length.add(1, self.env.now)

    def release(self, part: Part) -> None:
        """A held part has left: it stops counting in the queue."""
        self.held -= 1
        now = self.env.now
        self.length.add(-1, now)
        self.wait_sum += now - part.queued_at
        self.wait_n += 1
        self._admit()

    def get(self, ptype: str | None = None, hold: bool = False) -> simpy.Event:
        """An event that fires with the next part (of type ``ptype``); see ``try_get``."""
        ev = _Get(self.env, ptype, hold)
        part = self.try_get(ptype, hold)
        if part is not None:
            ev.succeed(part)
        else:
            self.getters.append(ev)
        return ev

    def cancel_get(self, event: simpy.Event) -> bool:
        """Withdraw a pending get; ``False`` if it was already served."""
        try:
            self.getters.remove(event)  # type: ignore[arg-type]
        except ValueError:
            return False
        return True

    # -- statistics ----------------------------------------------------------
    def parts_in(self) -> int:
        return self.n_in

    def queue_stats(self) -> tuple[float, float, int]:
        return self.length.area, self.wait_sum, self.wait_n

    def reset(self, now: float) -> None:
        self.length.reset(now)
        self.wait_sum = 0.0
        self.wait_n = 0
        self.n_in = 0

    def close(self, now: float) -> None:
        self.length.close(now)


class TypedQueue(Inlet):
    """One FIFO lane per part type, each of capacity ``capacity`` (or ``capacity[type]``).

    Used where a consumer takes parts by type (assembly kits, robot picks), so
    that a lane full of one type never blocks another type. Only the declared
    ``types`` are accepted; anything else is a :class:`ModelError`.
    """

    def __init__(
        self,
        sim: Simulation,
        path: str,
        types: Iterable[str],
        capacity: float | Mapping[str, float] = math.inf,
    ) -> None:
        self.sim = sim
        self.env = sim.env
        self.path = path
        caps = capacity if isinstance(capacity, Mapping) else dict.fromkeys(types, capacity)
        self.lanes: dict[str, Queue] = {t: Queue(sim, path, caps[t]) for t in types}
        # Kit consumers waiting: (event, needs); served in order when complete.
        self.kit_waiters: deque[tuple[simpy.Event, tuple[tuple[str, int], ...]]] = deque()

    def _lane(self, part: Part) -> Queue:
        lane = self.lanes.get(part.type)
        if lane is None:
            raise ModelError(
                f"{self.path}: part type {part.type!r} cannot be taken here (expected one of: {', '.join(self.lanes)})"
            )
        return lane

    def try_put(self, part: Part, src: str) -> bool:
        ok = self._lane(part).try_put(part, src)
        if ok and self.kit_waiters:
            self._serve_kits()
        return ok

    def put(self, part: Part, src: str) -> simpy.Event:
        lane = self._lane(part)
        ev = lane.put(part, src)
        if ev.triggered and self.kit_waiters:
            self._serve_kits()
        return ev

    def cancel_put(self, event: simpy.Event) -> bool:
        return any(lane.cancel_put(event) for lane in self.lanes.values())

    def lane(self, ptype: str) -> Queue:
        """The lane of ``ptype``."""
        return self.lanes[ptype]

    # -- kits ----------------------------------------------------------------
    def kit_ready(self, needs: tuple[tuple[str, int], ...]) -> bool:
        return all(self.lanes[t].count() + len(self.lanes[t].putters) >= q for t, q in needs)

    def try_get_kit(self, needs: tuple[tuple[str, int], ...]) -> list[Part] | None:
        """Take a whole kit (``needs`` = ((type, qty), ...)) or nothing."""
        if not self.kit_ready(needs):
            return None
        kit: list[Part] = []
        for t, q in needs:
            lane = self.lanes[t]
            for _ in range(q):
                part = lane.try_get()
                assert part is not None
                kit.append(part)
        return kit

    def get_kit(self, needs: tuple[tuple[str, int], ...]) -> simpy.Event:
        """An event that fires with a complete kit (consumers served FIFO)."""
        ev = self.env.event()
        kit = None if self.kit_waiters else self.try_get_kit(needs)
        if kit is not None:
            ev.succeed(kit)
        else:
            self.kit_waiters.append((ev, needs))
        return ev

    def cancel_kit(self, event: simpy.Event) -> bool:
        for i, (ev, _) in enumerate(self.kit_waiters):
            if ev is event:
                del self.kit_waiters[i]
                return True
        return False

    def _serve_kits(self) -> None:
        while self.kit_waiters:
            ev, needs = self.kit_waiters[0]
            kit = self.try_get_kit(needs)
            if kit is None:
                return
            self.kit_waiters.popleft()
            ev.succeed(kit)

    # -- statistics ----------------------------------------------------------
    @property
    def wait_sum(self) -> float:
        return sum(q.wait_sum for q in self.lanes.values())

    @property
    def wait_n(self) -> int:
        return sum(q.wait_n for q in self.lanes.values())

    @property
    def n_in(self) -> int:
        return sum(q.n_in for q in self.lanes.values())

    def parts_in(self) -> int:
        return self.n_in

    def queue_area(self) -> float:
        return sum(q.length.area for q in self.lanes.values())

    def queue_stats(self) -> tuple[float, float, int]:
        return self.queue_area(), self.wait_sum, self.wait_n

    def reset(self, now: float) -> None:
        for q in self.lanes.values():
            q.reset(now)

    def close(self, now: float) -> None:
        for q in self.lanes.values():
            q.close(now)

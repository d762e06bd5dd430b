"""A server: one unit of capacity of a station, with exact equipment states.

A server does one thing at a time (its *activity*: productive, setup, starved,
blocked) unless it is *stopped*: failed (down-waiting-repair or down-in-repair),
in scheduled maintenance (scheduled-down) or off shift (off-shift). The state it
books is the first that applies in that order, so it is always in exactly one.

Stopping a working server interrupts its process with a SimPy ``Interrupt``
whose cause is a :class:`Stop`. The station's generator helpers
(:meth:`Server.acquire`, :meth:`Server.work`, :meth:`Server.deliver`) handle the
interruption: a part in process is resumed, restarted or scrapped as the stop's
``policy`` says; a consumer or producer wait is withdrawn and renewed once the
server is back. Failures sampled by the server's own busy-time clock and
failures injected from outside go through the same code.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import simpy
from simpy import Interrupt

from ...sim.part import Part
from ...sim.states import STATE_NAMES, State, StateTracker

if TYPE_CHECKING:
    from .node import Node
    from .queues import Inlet, Queue

__all__ = ["Phase", "Server", "Stop"]

POLICIES = ("resume", "restart", "scrap")


@dataclass(frozen=True)
class Stop:
    """Why a server stopped: ``kind`` is ``failure``, ``maintenance`` or ``shift``.

    ``policy`` says what happens to a part in process: ``resume`` (the remaining
    work continues afterwards), ``restart`` (the work starts over) or ``scrap``.
    """

    kind: str
    mode: str = ""
    policy: str = "resume"


class Phase(enum.IntEnum):
    """What the server's process is waiting for."""

    IDLE = 0
    GET = 1
    WORK = 2
    PUT = 3
    STOPPED = 4
    OTHER = 5


_INTERRUPTIBLE = (Phase.GET, Phase.WORK, Phase.PUT, Phase.OTHER)


class BusyClock:
    """Time to failure of one failure mode counted in working time only."""

    __slots__ = ("left", "mode", "on_expiry")

    def __init__(self, mode: str, left: float, on_expiry: Callable[[Server], Stop]) -> None:
        self.mode = mode
        self.left = left
        self.on_expiry = on_expiry


class Server:
    """Server ``index`` of ``node``; its path is ``<node path>/<index>``."""

    def __init__(self, node: Node, index: int) -> None:
        self.node = node
        self.index = index
        self.sim = node.sim
        self.env = node.sim.env
        self.path = f"{node.path}/{index}"
        self.tracker = StateTracker(0.0, State.STARVED)
        self.activity = State.STARVED
        self.n_failed = 0
        self.n_in_repair = 0
        self.n_maintenance = 0
        self.n_shift = 0
        #: n_failed + n_maintenance + n_shift (one attribute read on the hot paths).
        self.n_stops = 0
        self.phase = Phase.IDLE
        self.proc: simpy.Process | None = None
        self.part: Part | None = None
        self.busy_clocks: list[BusyClock] = []
        self._resume: simpy.Event | None = None
        self._interrupt_pending = False
        self._maintenance_waiters: list[simpy.Event] = []
        self._log = node.sim.recorder.log

    # -- state ---------------------------------------------------------------
    @property
    def stopped(self) -> bool:
        """Failed, in maintenance or off shift."""
        return self.n_stops > 0

    @property
    def ready(self) -> bool:
        """Not stopped and no maintenance waiting: a station may take its fast path."""
        return not self.n_stops and not self._maintenance_waiters

    @property
    def state(self) -> State:
        """The state booked now."""
        return self.tracker.state

    def _effective(self) -> State:
        if self.n_in_repair:
            return State.DOWN_IN_REPAIR
        if self.n_failed:
            return State.DOWN_WAITING_REPAIR
        if self.n_maintenance:
            return State.SCHEDULED_DOWN
        if self.n_shift:
            return State.OFF_SHIFT
        return self.activity

    def _update(self) -> None:
        st = self._effective()
        tr = self.tracker
        if st is not tr.state:
            tr.set(st, self.env.now)
            part = self.part
            self._log("state", self.path, part.id if part is not None else -1, STATE_NAMES[st])

    def log_event(self, kind: str, info: str = "") -> None:
        """Record an event of this server (``fail``, ``repair``, ``maintenance``, ...)."""
        self._log(kind, self.path, -1, info)

    def set_activity(self, activity: State) -> None:
        """What the server does when it is not stopped."""
        if activity is not self.activity:
            self.activity = activity
            if not self.n_stops:  # not stopped: the state booked is the activity itself
                tr = self.tracker
                if activity is not tr.state:
                    tr.set(activity, self.env.now)
                    part = self.part
                    self._log("state", self.path, part.id if part is not None else -1, STATE_NAMES[activity])

    # -- stops ---------------------------------------------------------------
    def add_stop(self, stop: Stop, interrupt: bool = True, in_repair: bool = False) -> None:
        """Stop the server now (interrupting its process if it is working or waiting).

        ``in_repair`` books a failure as down-in-repair at once (no crew to wait for).
        """
        was_running = not self.stopped
        if stop.kind == "failure":
            self.n_failed += 1
            if in_repair:
                self.n_in_repair += 1
        elif stop.kind == "maintenance":
            self.n_maintenance += 1
        elif stop.kind == "shift":
            self.n_shift += 1
        else:
            raise ValueError(f"unknown stop kind {stop.kind!r}")
        self.n_stops += 1
        if was_running:
            self._resume = self.env.event()
            if (
                interrupt
                and self.phase in _INTERRUPTIBLE
                and not self._interrupt_pending
                and self.proc is not None
                and self.proc.is_alive
                and self.env.active_process is not self.proc
            ):
                self._interrupt_pending = True
                self.proc.interrupt(stop)
        self._update()

    def remove_stop(self, stop: Stop) -> None:
        """End one stop of ``stop.kind``; the server runs again when none is left."""
        if stop.kind == "failure":
            self.n_failed -= 1
        elif stop.kind == "maintenance":
            self.n_maintenance -= 1
        elif stop.kind == "shift":
            self.n_shift -= 1
        else:
            raise ValueError(f"unknown stop kind {stop.kind!r}")
        self.n_stops -= 1
        if not self.n_stops and self._resume is not None:
            ev, self._resume = self._resume, None
            ev.succeed()
        self._update()

    def begin_repair(self) -> None:
        """A crew starts working on one of the server's failures."""
        self.n_in_repair += 1
        self._update()

    def end_repair(self) -> None:
        """A repair is finished (the failure's stop is removed separately)."""
        self.n_in_repair -= 1

    def request_maintenance(self) -> simpy.Event:
        """An event that fires when scheduled maintenance has begun.

        A server in the middle of an operation finishes it and hands the part on
        first (maintenance begins before it takes the next part, or as soon as it
        is blocked); otherwise the maintenance begins now. The caller ends it with
        ``remove_stop``.
        """
        ev = self.env.event()
        if self.phase is Phase.WORK:
            self._maintenance_waiters.append(ev)
        else:
            self.add_stop(Stop("maintenance"))
            ev.succeed()
        return ev

    def _begin_deferred(self) -> None:
        # Maintenance that waited for the operation in hand starts now.
        if self._maintenance_waiters:
            waiters, self._maintenance_waiters = self._maintenance_waiters, []
            for ev in waiters:
                self.add_stop(Stop("maintenance"), interrupt=False)
                ev.succeed()

    def clear_interrupt(self) -> None:
        """Call after catching a stop's ``Interrupt`` in a custom station process."""
        self._interrupt_pending = False
        self.phase = Phase.IDLE

    # -- generator helpers for station processes -----------------------------
    def wait_ready(self) -> Generator[simpy.Event, Any, None]:
        """Wait while the server is stopped."""
        while self.stopped:
            self.phase = Phase.STOPPED
            assert self._resume is not None
            yield self._resume
        self.phase = Phase.IDLE

    def acquire(self, queue: Queue, ptype: str | None = None) -> Generator[simpy.Event, Any, Part]:
        """Take the next part (of ``ptype``) from ``queue``, starved while waiting."""
        self._begin_deferred()
        while True:
            if self.n_stops:
                yield from self.wait_ready()
            part = queue.try_get(ptype)
            if part is not None:
                return part
            self.set_activity(State.STARVED)
            ev = queue.get(ptype)
            self.phase = Phase.GET
            try:
                got = yield ev
                self.phase = Phase.IDLE
                return cast(Part, got)
            except Interrupt:
                self.clear_interrupt()
                if ev.triggered:
                    return cast(Part, ev.value)
                queue.cancel_get(ev)

    def wait_for(
        self, make: Callable[[], simpy.Event], cancel: Callable[[simpy.Event], Any], activity: State
    ) -> Generator[simpy.Event, Any, simpy.Event]:
        """Wait for the event ``make()`` returns, in ``activity``; renewed after stops.

        Returns the event that fired (its ``value`` is what it carried).
        """
        self._begin_deferred()
        while True:
            if self.n_stops:
                yield from self.wait_ready()
            self.set_activity(activity)
            ev = make()
            if ev.triggered:
                return ev
            self.phase = Phase.OTHER
            try:
                yield ev
                self.phase = Phase.IDLE
                return ev
            except Interrupt:
                self.clear_interrupt()
                if ev.triggered:
                    return ev
                cancel(ev)

    def work(
        self,
        part: Part | None,
        duration: float,
        activity: State = State.PRODUCTIVE,
        remaining: float | None = None,
    ) -> Generator[simpy.Event, Any, bool]:
        """Work ``duration`` seconds on ``part``; ``False`` if a stop scrapped it.

        Interruptions follow the stop's policy (resume, restart, scrap); a restart
        starts the whole ``duration`` again. ``remaining`` (default: all of it) is
        the work still to do when an operation is continued. Time spent here
        counts on the busy-time failure clocks.
        """
        remaining = duration if remaining is None else remaining
        env = self.env
        while True:
            if self.n_stops:
                yield from self.wait_ready()
            self.set_activity(activity)
            step = remaining
            hit: BusyClock | None = None
            for clock in self.busy_clocks:
                if clock.left < step:
                    step = clock.left
                    hit = clock
            self.phase = Phase.WORK
            t0 = env.now
            stop: Stop | None = None
            try:
                yield env.timeout(step)
            except Interrupt as exc:
                self.clear_interrupt()
                stop = exc.cause
            self.phase = Phase.IDLE
            elapsed = env.now - t0 if stop is not None else step
            for clock in self.busy_clocks:
                clock.left -= elapsed
            if stop is None:
                if hit is None:
                    return True
                stop = hit.on_expiry(self)
            left = self._after_stop(part, duration, remaining - elapsed, stop, activity)
            if left is None:
                return False
            remaining = left

    def _after_stop(
        self, part: Part | None, duration: float, remaining: float, stop: Stop, activity: State
    ) -> float | None:
        """Apply a stop's policy to an interrupted operation: the work left, or None if scrapped."""
        if stop.policy == "scrap" and part is not None and activity is State.PRODUCTIVE:
            self.node.scrap(part, f"{stop.kind}:{stop.mode}" if stop.mode else stop.kind)
            return None
        if stop.policy == "restart" or (stop.policy == "scrap" and activity is not State.PRODUCTIVE):
            return duration
        return remaining

    def work_interrupted(
        self, part: Part | None, duration: float, elapsed: float, stop: Stop, activity: State = State.PRODUCTIVE
    ) -> Generator[simpy.Event, Any, bool]:
        """The rest of ``work(part, duration)`` after ``stop`` interrupted it ``elapsed`` s in.

        For stations that run an operation with a bare timeout on their fast path
        (see :attr:`ready`) and must then continue exactly as :meth:`work` would.
        """
        left = self._after_stop(part, duration, duration - elapsed, stop, activity)
        if left is None:
            return False
        return (yield from self.work(part, duration, activity, remaining=left))

    def deliver(self, part: Part, dest: Node) -> Generator[simpy.Event, Any, None]:
        """Hand ``part`` to node ``dest``, blocked while it cannot take it."""
        assert dest.inlet is not None, f"{dest.path} takes no parts"
        return self.deliver_to(part, dest.inlet)

    def deliver_to(self, part: Part, inlet: Inlet) -> Generator[simpy.Event, Any, None]:
        """Hand ``part`` to ``inlet``, blocked while it cannot take it."""
        src = self.node.path
        while True:
            if self.n_stops:
                yield from self.wait_ready()
            if inlet.try_put(part, src):
                return
            self._begin_deferred()
            if self.stopped:
                continue
            self.set_activity(State.BLOCKED)
            ev = inlet.put(part, src)
            if ev.triggered:
                return
            self.phase = Phase.PUT
            try:
                yield ev
                self.phase = Phase.IDLE
                return
            except Interrupt:
                self.clear_interrupt()
                if ev.triggered:
                    return
                inlet.cancel_put(ev)

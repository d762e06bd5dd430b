"""The :class:`Simulation`: SimPy environment, named streams, recorder, entities.

Nothing in ``factory`` is global: every component receives the ``Simulation`` it
belongs to, so two simulations can run side by side in one process.

>>> sim = Simulation(seed=1)
>>> def ping(sim):
...     yield sim.timeout(5.0)
...     sim.recorder.log("ping", "demo/ping")
>>> _ = sim.process(ping(sim))
>>> sim.run(until=10.0)
>>> sim.now
10.0
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from typing import Any

import numpy as np
import simpy

from .recorder import Recorder
from .streams import Streams

__all__ = ["Simulation"]

ProgressCallback = Callable[[float, float], None]


class Simulation:
    """One simulation run: time, randomness, records and the entity registry.

    Args:
        seed: root seed of all named streams (non-negative integer).
        events: events kept in memory: ``"none"``, ``"summary"`` or ``"full"``.
        env: the SimPy environment to run on (default: a new one at time 0.0; an agent
            process passes its own, see :mod:`factory.cim.agent`).

    Attributes:
        env: the ``simpy.Environment`` (time in seconds, starting at 0.0).
        streams: the named random streams.
        recorder: the event log, part book and statistics registry.
        entities: every named entity by its path (``cells/m1``).
    """

    def __init__(self, seed: int = 0, *, events: str = "summary", env: simpy.Environment | None = None) -> None:
        self.env = simpy.Environment(initial_time=0.0) if env is None else env
        self.streams = Streams(seed)
        self.seed = seed
        self.recorder = Recorder(self._now, events)
        self.entities: dict[str, Any] = {}
        self._warmed_up = False
        self.warmup_s = 0.0

    def _now(self) -> float:
        return self.env.now

    @property
    def now(self) -> float:
        """Current simulated time in seconds (a float: the clock starts at 0.0)."""
        return self.env.now

    def stream(self, name: str) -> np.random.Generator:
        """The random generator of stream ``name`` (see :mod:`factory.sim.streams`)."""
        return self.streams.get(name)

    # -- SimPy shorthands ----------------------------------------------------
    def process(self, generator: Generator[Any, Any, Any]) -> simpy.Process:
        """Start a SimPy process."""
        return self.env.process(generator)

    def timeout(self, delay: float, value: Any = None) -> simpy.Timeout:
        """An event that fires ``delay`` seconds from now."""
        return self.env.timeout(delay, value)

    def event(self) -> simpy.Event:
        """A fresh, untriggered event."""
        return self.env.event()

    # -- entities ------------------------------------------------------------
    def register(self, path: str, entity: Any) -> None:
        """Register ``entity`` under its unique ``path`` (``<room>/<name>``)."""
        if path in self.entities:
            raise ValueError(f"duplicate entity path {path!r}")
        self.entities[path] = entity

    # -- running -------------------------------------------------------------
    def run(
        self,
        until: float,
        *,
        warmup: float = 0.0,
        interval: float | None = None,
        progress: ProgressCallback | None = None,
        progress_steps: int = 200,
    ) -> None:
        """Advance the simulation to ``until`` seconds.

        Statistics are reset at ``warmup`` (if it lies ahead). With ``interval``
        the recorder closes an interval of the time series every ``interval``
        seconds (measured from 0). ``progress(now, until)`` is called about
        ``progress_steps`` times. The order of model events does not depend on
        any of these options: the run only pauses between events.
        """
        if not until > self.now:
            raise ValueError(f"until must be after now ({self.now} s), got {until}")
        if warmup < 0 or warmup >= until:
            raise ValueError(f"warmup must be in [0, until), got {warmup}")
        marks: set[float] = {float(until)}
        if warmup > self.now and not self._warmed_up:
            marks.add(float(warmup))
        samples: set[float] = set()
        if interval is not None:
            if not interval > 0:
                raise ValueError(f"interval must be > 0, got {interval}")
            k = math.floor(self.now / interval) + 1
            while k * interval < until:
                samples.add(k * interval)
                k += 1
        marks |= samples
        if progress is not None:
            step = (until - self.now) / progress_steps
            marks.update(self.now + step * i for i in range(1, progress_steps))
        for mark in sorted(m for m in marks if m > self.now):
            self.env.run(until=mark)
            if not self._warmed_up and warmup > 0 and mark == warmup:
                self.recorder.reset(mark)
                self.warmup_s = mark
                self._warmed_up = True
            elif mark in samples:
                self.recorder.sample(mark)
            if progress is not None:
                progress(mark, until)

    def events_processed(self) -> int:
        """Kernel (SimPy) events processed so far: those scheduled minus those pending.

        Read from SimPy's event-id counter, so counting costs nothing per event.
        """
        counter = getattr(self.env, "_eid", None)
        queue = getattr(self.env, "_queue", None)
        if counter is None or queue is None:  # pragma: no cover - other SimPy versions
            return -1
        return int(next(counter)) - len(queue)

    def finish(self) -> None:
        """Close the records at the current time (call once, after the last run)."""
        self.recorder.close(self.now)

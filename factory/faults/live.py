"""Faults injected into a running simulation from outside, journaled, and replayed.

A :class:`LiveFaults` takes fault tables as they arrive (from any thread: the
zenoh bus hands it what is published on the injection key), validates them, and
applies them at the next **poll instant** of the simulation — the multiples
``k x poll_s`` of its poll period, in simulated time. Each applied fault is
journaled with that instant. A run given the journal instead (``replay``) applies
the same faults at the same instants, in the same order and at the same place
among the events of the instant, so it has the same digest.

A live fault starts when it is applied: its table has ``kind``, ``target``,
``duration`` and optionally ``name``, ``params`` (no ``at``, ``every`` or
``trigger``). Anything else — bytes that are not a JSON object, a table the fault
schema rejects, a target that matches nothing — is logged and counted
(:attr:`LiveFaults.n_malformed`), never raised into the run.

With ``pace`` (simulated seconds per wall second) the poll also holds the
simulation back to that pace, so a person (or a test) can watch and inject.

``factory.run(..., live=LiveFaultOptions(...))`` takes the replay, the pace and the
poll period as one :class:`LiveFaultOptions`, whatever the transport; faults
arrive from outside only over a transport that accepts them
(:meth:`~factory.network.transport.Transport.accepts_injections`).
"""

from __future__ import annotations

import json
import logging
import math
import os
import threading
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import simpy

from ..sim.simulation import Simulation
from .injector import FaultError, FaultInjector
from .spec import FaultSpec

__all__ = ["JOURNAL_FORMAT", "JournalError", "LiveFaultOptions", "LiveFaults", "load_journal"]

log = logging.getLogger(__name__)

#: Version of the journal file (``injections.jsonl``).
JOURNAL_FORMAT = 1

Validate = Callable[[dict[str, Any]], FaultSpec]


class JournalError(ValueError):
    """A journal file that cannot be replayed (the message names the file and line)."""


@dataclass(frozen=True)
class LiveFaultOptions:
    """Faults during a run, on any transport: a replayed journal, a pace, the poll period.

    Attributes:
        replay: a journal (the ``injections.jsonl`` of an earlier run): apply its faults
            at the same instants; the run has the digest of the journaled one (the
            journal's poll period replaces ``poll_s``).
        pace: hold the run to this many simulated seconds per wall second (to watch, to
            inject); None: as fast as it goes.
        poll_s: poll period of live or replayed injections, simulated seconds.

    >>> LiveFaultOptions(pace=60.0).pace
    60.0
    >>> LiveFaultOptions(poll_s=0)
    Traceback (most recent call last):
    ...
    ValueError: poll_s: got 0 (expected simulated seconds > 0)
    """

    replay: str | os.PathLike[str] | None = None
    pace: float | None = None
    poll_s: float = 1.0

    def __post_init__(self) -> None:
        for name, unit in (("pace", "simulated seconds per wall second"), ("poll_s", "simulated seconds")):
            value = getattr(self, name)
            if value is None and name == "pace":
                continue
            ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and value > 0
            if not ok:
                raise ValueError(f"{name}: got {value!r} (expected {unit} > 0)")

    @property
    def active(self) -> bool:
        """Whether the run needs the poll process (a journal to replay or a pace to keep)."""
        return self.replay is not None or self.pace is not None


def load_journal(path: str | os.PathLike[str]) -> tuple[float, list[dict[str, Any]]]:
    """``(poll_s, entries)`` of a journal file; each entry ``{"t_s", "k", "fault"}``.

    Raises:
        JournalError: the file is not a journal (the message names the line).
    """
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise JournalError(f"{path}: cannot read it ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise JournalError(f"{path}: not UTF-8 text (expected a journal of injected faults)") from None
    if not lines:
        raise JournalError(f"{path}:1: empty file (expected a journal of injected faults)")
    entries: list[dict[str, Any]] = []
    poll_s = None
    for i, line in enumerate(lines, 1):
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise JournalError(f"{path}:{i}: not JSON ({exc.msg})") from None
        if not isinstance(row, dict):
            raise JournalError(f"{path}:{i}: expected a JSON object")
        if i == 1:
            if row.get("journal") != JOURNAL_FORMAT or not isinstance(row.get("poll_s"), int | float):
                raise JournalError(f"{path}:1: not a fault journal (expected a header with journal and poll_s)")
            poll_s = float(row["poll_s"])
            continue
        if not isinstance(row.get("k"), int) or not isinstance(row.get("fault"), dict):
            raise JournalError(f"{path}:{i}: expected an entry with k and fault")
        entries.append(row)
    assert poll_s is not None
    return poll_s, entries


class LiveFaults:
    """Faults from outside (or from a journal) applied at poll instants; see the module docstring.

    Args:
        sim: the simulation.
        injector: the model's fault injector (its kinds, services and fault log).
        validate: turns a fault table into a checked :class:`FaultSpec` (raises ``ValueError``
            naming the field; ``scenario`` knows the targets).
        poll_s: poll period, simulated seconds.
        replay: journal entries to apply instead of live ones.
        pace: simulated seconds per wall second to hold the run to (None: as fast as it goes).
    """

    def __init__(
        self,
        sim: Simulation,
        injector: FaultInjector,
        validate: Validate,
        *,
        poll_s: float = 1.0,
        replay: Sequence[dict[str, Any]] | None = None,
        pace: float | None = None,
    ) -> None:
        if not poll_s > 0:
            raise ValueError(f"poll_s must be > 0, got {poll_s!r}")
        self.sim = sim
        self.injector = injector
        self.validate = validate
        self.poll_s = float(poll_s)
        self.pace = pace
        self.journal: list[dict[str, Any]] = []
        self.n_malformed = 0
        self.n_applied = 0
        #: Well-formed injections the target refused when they arrived (logged, not journaled).
        self.n_refused = 0
        self._lock = threading.Lock()
        self._queue: list[tuple[dict[str, Any], FaultSpec]] = []
        self._replay: dict[int, list[tuple[dict[str, Any], FaultSpec]]] = {}
        for i, entry in enumerate(replay or ()):
            table = dict(entry["fault"])
            try:
                spec = validate({**table, "at": 0.0})
            except ValueError as exc:
                raise JournalError(f"entry {i + 1} (line {i + 2}): {exc}") from None
            self._replay.setdefault(int(entry["k"]), []).append((table, spec))
        self._wall0: float | None = None
        sim.process(self._poll())

    # -- from outside (any thread) -------------------------------------------
    def offer(self, data: bytes | str | dict[str, Any]) -> bool:
        """Take one fault table (JSON bytes or text, or a dict); False if it was refused."""
        try:
            table = json.loads(data) if isinstance(data, bytes | str) else data
            if not isinstance(table, dict):
                raise ValueError("expected a JSON object with kind, target and duration")
            for key in ("at", "every", "trigger"):
                if key in table:
                    raise ValueError(f"{key}: a live fault starts when it arrives (leave out at, every, trigger)")
            spec = self.validate({**table, "at": 0.0})
        except (ValueError, TypeError) as exc:  # malformed: counted and logged, never raised
            with self._lock:
                self.n_malformed += 1
            log.warning("injection refused: %s", " ".join(str(exc).split())[:300])
            return False
        with self._lock:
            self._queue.append((dict(table), spec))
        return True

    # -- in the simulation -----------------------------------------------------
    def _poll(self) -> Generator[simpy.Event, Any, None]:
        k = 0
        while True:
            k += 1
            yield self.sim.timeout(k * self.poll_s - self.sim.now)
            self._hold()
            if self._replay:
                due = self._replay.pop(k, [])
            else:
                with self._lock:
                    due, self._queue = self._queue, []
            for table, spec in due:
                self._apply(table, spec, k)

    def _hold(self) -> None:
        if self.pace is None:
            return
        if self._wall0 is None:
            self._wall0 = time.monotonic() - self.sim.now / self.pace
        ahead = self.sim.now / self.pace - (time.monotonic() - self._wall0)
        if ahead > 0:
            time.sleep(ahead)

    def _apply(self, table: dict[str, Any], spec: FaultSpec, k: int) -> None:
        name = spec.name or f"inject-{self.n_applied}"
        try:
            self.injector.inject_now(spec, name)
        except FaultError as exc:  # e.g. a controller an agent runs in windows
            self.n_refused += 1
            log.warning("injection refused at %.3f s: %s", self.sim.now, exc)
            return
        self.n_applied += 1
        self.journal.append({"t_s": self.sim.now, "k": k, "fault": {**table, "name": name}})

    def journal_lines(self) -> list[str]:
        """The journal as JSON lines: a header ``{"journal", "poll_s"}``, then one line per fault."""
        head = json.dumps({"journal": JOURNAL_FORMAT, "poll_s": self.poll_s})
        return [head, *(json.dumps(e, sort_keys=True) for e in self.journal)]

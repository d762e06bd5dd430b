"""The recorder: canonical event log, digest, part fates, WIP and interval series.

Model code emits typed records; it never prints. The recorder

* writes every event to the **canonical log** and hashes it (sha256) as it goes,
  so the digest covers the whole run from t = 0 whatever is kept in memory;
* keeps the events asked for (``none``, ``summary`` or ``full``) for tables;
* with sinks attached (:meth:`Recorder.stream`), hands the rows of its tables — parts,
  components, kept events, the state rows and the interval rows of the time series —
  to them every :data:`FLUSH_ROWS` rows instead of holding them, so what it holds does
  not grow with the horizon (the results' writers are the sinks: ``factory.api``);
* books every part that enters the system and how it leaves it (out, scrap,
  consume), so counts balance exactly and lead times come from timestamps;
* keeps the time-weighted WIP (independent of the part timestamps);
* holds the registry of statistics that are reset at the end of the warm-up.

The canonical log is, in the order the events happen, the event times as
IEEE-754 binary64 little-endian numbers (8 bytes each, exact) and, separately, one
UTF-8 line per event::

    kind TAB entity TAB part_id TAB info LF

``part_id`` is ``-1`` for events without a part. The digest is
``sha256(sha256(times) || sha256(lines))`` (the two 32-byte digests
concatenated), so equal digests prove bit-identical timing; it does not depend on
how the log is buffered.
"""

from __future__ import annotations

import array
import hashlib
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol

from .part import Part
from .states import STATE_NAMES, TimeWeighted

__all__ = [
    "EVENT_LEVELS",
    "FLUSH_ROWS",
    "FULL_ONLY_KINDS",
    "ComponentRows",
    "PartRows",
    "RecordSinks",
    "Recorder",
    "Resettable",
    "RowSink",
]

#: Accepted values of the ``events`` option, least to most kept.
EVENT_LEVELS = ("none", "summary", "full")

#: Event kinds kept only at level ``full`` (everything else is kept at ``summary``).
FULL_ONLY_KINDS = frozenset({"arrive", "start"})

_FLUSH = 1 << 15

#: Rows a table holds before they are handed to its sink (when it has one).
FLUSH_ROWS = 1 << 15


class RowSink(Protocol):
    """Where the rows of one table go as the run goes (a Parquet writer: ``factory.api``)."""

    def write(self, columns: dict[str, list[Any]]) -> None:
        """Take these rows, column by column (every column the same length, >= 1 row)."""
        ...


@dataclass
class RecordSinks:
    """The sinks of the recorder's tables (see :meth:`Recorder.stream`); None: kept in memory.

    ``events`` takes the kept events (columns ``time_s``, ``kind``, ``entity``, ``part``,
    ``info``), ``states`` the ``state`` events among them (the same columns), ``series``
    the interval rows of the time series (its columns: :attr:`Recorder.series`).
    """

    parts: RowSink | None = None
    components: RowSink | None = None
    events: RowSink | None = None
    states: RowSink | None = None
    series: RowSink | None = None


class Resettable(Protocol):
    """Statistics that start over at the end of the warm-up."""

    def reset(self, now: float) -> None: ...

    def close(self, now: float) -> None: ...


@dataclass
class ComponentRows:
    """Columns of the components table: counted components (not part entities) by lot.

    ``fate`` is ``placed`` (into part ``into``) or ``scrapped`` (a loose component,
    ``into`` = -1). ``defects`` counts defective units among ``qty``.
    """

    time_s: list[float] = field(default_factory=list)
    part_number: list[str] = field(default_factory=list)
    lot: list[str] = field(default_factory=list)
    qty: list[int] = field(default_factory=list)
    defects: list[int] = field(default_factory=list)
    fate: list[str] = field(default_factory=list)
    into: list[int] = field(default_factory=list)
    where: list[str] = field(default_factory=list)
    #: Where the rows go every :attr:`flush_rows` rows (None: all kept here).
    sink: RowSink | None = field(default=None, repr=False, compare=False)
    flush_rows: int = field(default=FLUSH_ROWS, repr=False, compare=False)

    def add(self, t: float, pn: str, lot: str, qty: int, defects: int, fate: str, into: int, where: str) -> None:
        if self.sink is not None and len(self.time_s) >= self.flush_rows:
            self.flush()
        self.time_s.append(t)
        self.part_number.append(pn)
        self.lot.append(lot)
        self.qty.append(qty)
        self.defects.append(defects)
        self.fate.append(fate)
        self.into.append(into)
        self.where.append(where)

    def as_dict(self) -> dict[str, list[Any]]:
        return {
            "time_s": self.time_s,
            "part_number": self.part_number,
            "lot": self.lot,
            "qty": self.qty,
            "defects": self.defects,
            "fate": self.fate,
            "into": self.into,
            "where": self.where,
        }

    def flush(self) -> None:
        """Hand the rows held to the sink (if any) and hold none."""
        if self.sink is not None and self.time_s:
            self.sink.write(self.as_dict())
            for name in self.as_dict():
                setattr(self, name, [])


@dataclass
class PartRows:
    """Columns of the parts table (one row per part that entered or was lost)."""

    id: list[int] = field(default_factory=list)
    type: list[str] = field(default_factory=list)
    origin: list[str] = field(default_factory=list)
    entered_s: list[float] = field(default_factory=list)
    left_s: list[float] = field(default_factory=list)
    fate: list[str] = field(default_factory=list)
    where: list[str] = field(default_factory=list)
    order: list[str] = field(default_factory=list)
    defects: list[int] = field(default_factory=list)
    defects_made: list[int] = field(default_factory=list)
    opportunities: list[int] = field(default_factory=list)
    #: Where the rows go every :attr:`flush_rows` rows (None: all kept here).
    sink: RowSink | None = field(default=None, repr=False, compare=False)
    flush_rows: int = field(default=FLUSH_ROWS, repr=False, compare=False)

    def add(
        self,
        pid: int,
        ptype: str,
        origin: str,
        entered: float,
        left: float,
        fate: str,
        where: str,
        order: str = "",
        defects: int = 0,
        opportunities: int = 0,
        defects_made: int = 0,
    ) -> None:
        if self.sink is not None and len(self.id) >= self.flush_rows:
            self.flush()
        self.order.append(order)
        self.defects.append(defects)
        self.defects_made.append(defects_made)
        self.opportunities.append(opportunities)
        self.id.append(pid)
        self.type.append(ptype)
        self.origin.append(origin)
        self.entered_s.append(entered)
        self.left_s.append(left)
        self.fate.append(fate)
        self.where.append(where)

    def as_dict(self) -> dict[str, list[Any]]:
        return {
            "id": self.id,
            "type": self.type,
            "origin": self.origin,
            "entered_s": self.entered_s,
            "left_s": self.left_s,
            "fate": self.fate,
            "where": self.where,
            "order": self.order,
            "defects": self.defects,
            "defects_made": self.defects_made,
            "opportunities": self.opportunities,
        }

    def flush(self) -> None:
        """Hand the rows held to the sink (if any) and hold none."""
        if self.sink is not None and self.id:
            self.sink.write(self.as_dict())
            for name in self.as_dict():
                setattr(self, name, [])


def _event_columns(rows: list[tuple[float, str, str, int, str]]) -> dict[str, list[Any]]:
    return {
        "time_s": [r[0] for r in rows],
        "kind": [r[1] for r in rows],
        "entity": [r[2] for r in rows],
        "part": [r[3] for r in rows],
        "info": [r[4] for r in rows],
    }


def _order(part: Part) -> str:
    return str(part.attrs.get("order", "")) if part.attrs else ""


class Recorder:
    """Records a simulation; see the module docstring.

    Args:
        clock: returns the current simulated time in seconds.
        events: which events to keep in memory: ``"none"``, ``"summary"`` or
            ``"full"``. The digest always covers the full canonical log.
    """

    def __init__(self, clock: Callable[[], float], events: str = "summary") -> None:
        if events not in EVENT_LEVELS:
            raise ValueError(f"events must be one of {', '.join(EVENT_LEVELS)}, got {events!r}")
        self._clock = clock
        self.level = events
        self._hash = hashlib.sha256()  # the event lines
        self._hash_t = hashlib.sha256()  # the event times, binary64 little-endian
        self._buf: list[tuple[float, str, str, int, str]] = []
        self.kept: list[tuple[float, str, str, int, str]] = []
        self.n_events = 0
        self._next_id = 0
        self.live: dict[int, Part] = {}
        self.parts = PartRows()
        self.components = ComponentRows()
        #: Watchers of event kinds: ``kind -> [callback(kind, entity, part, info)]``.
        self._watch: dict[str, list[Callable[[str, str, int, str], None]]] = {}
        #: Called as ``hook(part, fate)`` whenever a part leaves the system.
        self.leave_hooks: list[Callable[[Part, str], None]] = []
        self.wip = TimeWeighted(0.0)
        self.stats: list[Resettable] = []
        self.warmup_s = 0.0
        self.wip_at_warmup = 0
        self.closed_at: float | None = None
        self.n_in = 0
        self.n_out = 0
        self.equipment: list[tuple[str, list[Any]]] = []
        self.series: dict[str, list[Any]] = {
            "time_s": [],
            "interval_s": [],
            "entity": [],
            "metric": [],
            "value": [],
            "state": [],
        }
        self._last_sample: tuple[float, float, int, int] = (0.0, 0.0, 0, 0)
        self._last_acc: dict[str, list[float]] = {}
        self.sinks = RecordSinks()
        self.flush_rows = FLUSH_ROWS

    def stream(self, sinks: RecordSinks, flush_rows: int = FLUSH_ROWS) -> None:
        """From now on hand the rows of the tables to ``sinks`` (every ``flush_rows`` rows of
        a table, and the rest at :meth:`close`) instead of holding them; call before the run."""
        if flush_rows < 1:
            raise ValueError(f"flush_rows must be >= 1, got {flush_rows}")
        self.sinks = sinks
        self.flush_rows = flush_rows
        self.parts.sink, self.parts.flush_rows = sinks.parts, flush_rows
        self.components.sink, self.components.flush_rows = sinks.components, flush_rows

    # -- the event log -------------------------------------------------------
    def log(self, kind: str, entity: str, part: int = -1, info: str = "") -> None:
        """Record one event at the current time (see the module docstring)."""
        buf = self._buf
        buf.append((self._clock(), kind, entity, part, info))
        if len(buf) >= _FLUSH:
            self._flush()
        if self._watch:
            watchers = self._watch.get(kind)
            if watchers:
                for cb in tuple(watchers):
                    cb(kind, entity, part, info)

    def watch(self, kind: str, callback: Callable[[str, str, int, str], None]) -> None:
        """Call ``callback(kind, entity, part, info)`` right after each event of ``kind`` is logged
        (fault triggers and alarm detection use this; the callback must not log ``kind`` itself)."""
        self._watch.setdefault(kind, []).append(callback)

    def _flush(self) -> None:
        buf = self._buf
        if not buf:
            return
        times = array.array("d", [r[0] for r in buf])
        if sys.byteorder != "little":  # pragma: no cover - same digest on every platform
            times.byteswap()
        self._hash_t.update(times.tobytes())
        self._hash.update("".join([f"{k}\t{e}\t{p}\t{i}\n" for _, k, e, p, i in buf]).encode())
        self.n_events += len(buf)
        if self.level == "full":
            self._keep(buf)
        elif self.level == "summary":
            self._keep([r for r in buf if r[1] not in FULL_ONLY_KINDS])
        self._buf = []

    def _keep(self, rows: list[tuple[float, str, str, int, str]]) -> None:
        sinks = self.sinks
        if sinks.events is None:
            self.kept.extend(rows)
        elif rows:
            sinks.events.write(_event_columns(rows))
        if sinks.states is not None:
            states = [r for r in rows if r[1] == "state"]
            if states:
                sinks.states.write(_event_columns(states))

    def digest(self) -> str:
        """Hex sha256 of the canonical log written so far."""
        self._flush()
        return hashlib.sha256(self._hash_t.digest() + self._hash.digest()).hexdigest()

    def events(self) -> list[tuple[float, str, str, int, str]]:
        """The kept events as ``(time_s, kind, entity, part, info)`` tuples."""
        self._flush()
        return self.kept

    # -- parts ---------------------------------------------------------------
    def new_part(self, ptype: str, origin: str) -> Part:
        """A new part, not yet in the system (it enters when a node accepts it)."""
        pid = self._next_id
        self._next_id += 1
        return Part(pid, ptype, origin, self._clock())

    def enter(self, part: Part) -> None:
        """``part`` enters the system now (it left its source)."""
        now = self._clock()
        part.entered = now
        self.live[part.id] = part
        self.wip.add(1, now)
        self.n_in += 1
        self.log("create", part.origin, part.id, part.type)

    def leave(self, part: Part, fate: str, where: str, info: str = "") -> None:
        """``part`` leaves the system now: ``fate`` is ``out``, ``scrap`` or ``consume``."""
        now = self._clock()
        del self.live[part.id]
        self.wip.add(-1, now)
        if fate == "out":
            self.n_out += 1
        entered = part.entered if part.entered is not None else now
        self.parts.add(
            part.id,
            part.type,
            part.origin,
            entered,
            now,
            fate,
            where,
            _order(part),
            part.defects,
            part.opportunities,
            part.defects_made,
        )
        self.log("exit" if fate == "out" else fate, where, part.id, info)
        for hook in self.leave_hooks:
            hook(part, fate)

    def component(self, pn: str, lot: str, qty: int, defects: int, fate: str, into: int, where: str) -> None:
        """``qty`` units of component ``pn`` from ``lot`` were ``placed`` into part ``into``,
        or ``scrapped`` loose, at ``where``."""
        self.components.add(self._clock(), pn, lot, qty, defects, fate, into, where)
        self.log(fate, where, into, f"{pn}:{lot}:{qty}")

    def lost(self, part: Part, where: str) -> None:
        """``part`` was never let in (a source with ``on_full = "drop"``)."""
        now = self._clock()
        self.parts.add(part.id, part.type, part.origin, float("nan"), now, "lost", where, _order(part))
        self.log("lost", where, part.id, part.type)

    # -- statistics ----------------------------------------------------------
    def register(self, stat: Resettable) -> None:
        """Reset ``stat`` at the end of the warm-up and close it at the end of the run."""
        self.stats.append(stat)

    def register_all(self, stats: Iterable[Resettable]) -> None:
        for s in stats:
            self.register(s)

    def register_equipment(self, path: str, trackers: list[Any]) -> None:
        """Sample the state shares of ``trackers`` (one per server) in the interval series."""
        self.equipment.append((path, trackers))

    def sample(self, now: float) -> None:
        """Close an interval of the time series at ``now`` (see docs/results.md)."""
        t0, area0, in0, out0 = self._last_sample
        dt = now - t0
        if dt <= 0:
            return
        self.wip.close(now)
        area = self.wip.area
        d_area = area - area0  # the warm-up is always an interval boundary
        s = self.series
        rows: list[tuple[str, str, float, str | None]] = [
            ("line", "wip", float(self.wip.level), None),
            ("line", "wip_mean", d_area / dt, None),
            ("line", "parts_in", float(self.n_in - in0), None),
            ("line", "parts_out", float(self.n_out - out0), None),
            ("line", "throughput_per_hour", (self.n_out - out0) * 3600.0 / dt, None),
        ]
        for path, trackers in self.equipment:
            acc = [0.0] * 8
            for tr in trackers:
                tr.close(now)
                for i, a in enumerate(tr.acc):
                    acc[i] += a
            last = self._last_acc.get(path, [0.0] * 8)
            n = len(trackers)
            for i, name in enumerate(STATE_NAMES):
                d = acc[i] - last[i]
                rows.append((path, "share", d / (dt * n), name))
            self._last_acc[path] = acc
        for entity, metric, value, state in rows:
            s["time_s"].append(now)
            s["interval_s"].append(dt)
            s["entity"].append(entity)
            s["metric"].append(metric)
            s["value"].append(value)
            s["state"].append(state)
        self._last_sample = (now, area, self.n_in, self.n_out)
        if self.sinks.series is not None and len(s["time_s"]) >= self.flush_rows:
            self._flush_series()

    def _flush_series(self) -> None:
        sink = self.sinks.series
        if sink is not None and self.series["time_s"]:
            sink.write(self.series)
            self.series = {name: [] for name in self.series}

    def reset(self, now: float) -> None:
        """End of the warm-up: statistics start over at ``now``."""
        self.sample(now)
        self.warmup_s = now
        self.wip_at_warmup = len(self.live)
        self.wip.reset(now)
        for s in self.stats:
            s.reset(now)
        self._last_sample = (now, 0.0, self.n_in, self.n_out)
        self._last_acc = {}
        self.log("warmup", "sim")

    def close(self, now: float) -> None:
        """End of the run: book open intervals; parts still inside are WIP."""
        if self.closed_at is not None:
            raise RuntimeError("the recorder is already closed")
        self.sample(now)
        self.closed_at = now
        self.wip.close(now)
        for s in self.stats:
            s.close(now)
        for part in self.live.values():
            entered = part.entered if part.entered is not None else now
            self.parts.add(
                part.id,
                part.type,
                part.origin,
                entered,
                float("nan"),
                "wip",
                "",
                _order(part),
                part.defects,
                part.opportunities,
                part.defects_made,
            )
        self._flush()
        self.parts.flush()
        self.components.flush()
        self._flush_series()

"""Component feeders: counted parts by lot — tape reels, magazines, bowls, trays.

A placement robot places many small identical parts; they are not simulated one
by one as part entities but counted, by supplier **lot**, in the feeders that
present them (the genealogy records which lot went into which unit). A feeder
holds up to ``capacity`` units. When it falls to ``reorder_at`` it asks for a
refill (a reel change, a full magazine); the refill takes ``refill`` seconds,
after which the feeder is full again with units of the next lot; what was left
of the old lot goes back to stores (``returned``, a components row with fate
``returned``). A device whose
controller implements ``request_material`` has its refills arranged by the
control system instead (see :mod:`factory.cim`).

Units are defective with probability ``supplier_ppm`` per million (drawn as they
are taken). A **pretested** feeder (``pretested = true``) is filled unit by unit
by a pretest station, each unit carrying whether it passed a defect unseen.

Feeder paths are ``<device path>/feeders/<part number>``; so are their streams.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Generator
from typing import TYPE_CHECKING, Any, Literal

import simpy
from pydantic import Field, model_validator

from ...config import Config, Count, Dist, Name, PartsPerMillion, PositiveCount, config_error
from ...faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ...sim.distributions import Fixed
from ...sim.simulation import Simulation

if TYPE_CHECKING:
    from ..core.node import EquipmentNode

__all__ = ["FEEDER_COLUMNS", "Feeder", "FeederConfig", "FeederJam", "Take"]


class FeederConfig(Config):
    """A component feeder of a placement robot (``feeders = [{ part = "R-10K", capacity = 5000 }]``)."""

    doc_title = "feeder"

    part: Name = Field(description="Part number it presents.")
    presentation: Literal["tape", "magazine", "bowl", "tray"] = Field(
        "tape", description="How the parts are presented (for the record and the BOM check)."
    )
    capacity: PositiveCount = Field(description="Units when full (a reel, a magazine, a bowl fill).")
    level: Count | None = Field(None, description="Units at the start (default: full).")
    reorder_at: Count = Field(0, description="Level at which a refill is asked for, units.")
    refill: Dist = Field(
        default_factory=lambda: Fixed(120.0), description="Time from asking to full, seconds (a reel change)."
    )
    supplier_ppm: PartsPerMillion | None = Field(
        None, description="Defective units per million from the supplier (default: the BOM's, else 0)."
    )
    pretested: bool = Field(False, description="Filled unit by unit by a pretest station instead of refills.")

    @model_validator(mode="after")
    def _levels(self) -> FeederConfig:
        if self.level is not None and self.level > self.capacity:
            raise config_error(f"level {self.level} exceeds capacity {self.capacity}", sub="level")
        if self.reorder_at >= self.capacity:
            raise config_error(
                f"reorder_at {self.reorder_at} is not below capacity {self.capacity} (expected < capacity)",
                sub="reorder_at",
            )
        return self


#: Columns of the feeders table (:meth:`Feeder.stats`).
FEEDER_COLUMNS = (
    "feeder",
    "device",
    "part_number",
    "presentation",
    "pretested",
    "capacity",
    "lots",
    "refills",
    "received",
    "taken",
    "returned",
    "level",
    "jams",
)

#: What a take returns: (lot, units, defective units) per lot.
Take = list[tuple[str, int, int]]


class Feeder:
    """The runtime feeder of one part number on one device."""

    def __init__(self, sim: Simulation, device: EquipmentNode, config: FeederConfig) -> None:
        self.sim = sim
        self.device = device
        self.config = config
        self.part = config.part
        self.path = f"{device.path}/feeders/{config.part}"
        self.capacity = config.capacity
        self._rng = sim.stream(f"{self.path}/supplier")
        self._p = (config.supplier_ppm or 0.0) / 1e6
        self.lot_no = 0
        self.lot = self._next_lot()
        self.units: deque[tuple[str, bool]] = deque()  # pretested units: (lot, defective)
        start = config.capacity if config.level is None else config.level
        self.count = 0 if config.pretested else start
        self.refilling = False
        self.n_refills = 0
        #: Units taken (placed, or handed to a pretest), since the start of the run.
        self.n_taken = 0
        #: Units put in: the initial fill, the refills (or, pretested, the units a pretest added).
        self.n_received = self.count
        #: Units of old lots sent back to stores at a refill.
        self.n_returned = 0
        self._available: simpy.Event | None = None
        self._space: simpy.Event | None = None
        #: Jams in effect (a jammed feeder presents nothing).
        self.jams = 0
        self.n_jams = 0
        sim.register(self.path, self)

    def _next_lot(self) -> str:
        self.lot_no += 1
        return f"{self.part}-L{self.lot_no:04d}"

    @property
    def level(self) -> int:
        """Units the feeder can present now (none while it is jammed)."""
        if self.jams:
            return 0
        return len(self.units) if self.config.pretested else self.count

    @property
    def stock(self) -> int:
        """Units in the feeder now (jammed or not)."""
        return len(self.units) if self.config.pretested else self.count

    def jam(self) -> None:
        """The feeder jams: it presents nothing until :meth:`clear` (refills still arrive)."""
        self.jams += 1
        self.n_jams += 1
        self.sim.recorder.log("jam", self.path)

    def clear(self) -> None:
        """A jam is cleared; a device waiting for a unit gets it."""
        self.jams -= 1
        if not self.jams:
            self.sim.recorder.log("unjam", self.path)
            self._notify()

    # -- taking --------------------------------------------------------------
    def take(self, n: int) -> Take:
        """Take up to ``n`` units now (fewer if it runs short or is jammed): [(lot, units, defective)]."""
        if self.jams:
            return []
        if self.config.pretested:
            got: dict[str, list[int]] = {}
            while n and self.units:
                lot, bad = self.units.popleft()
                entry = got.setdefault(lot, [0, 0])
                entry[0] += 1
                entry[1] += int(bad)
                n -= 1
            out = [(lot, k, d) for lot, (k, d) in got.items()]
            if self._space is not None and out:
                ev, self._space = self._space, None
                ev.succeed()
        else:
            k = min(n, self.count)
            if k == 0:
                out = []
            else:
                self.count -= k
                defects = int(self._rng.binomial(k, self._p)) if self._p > 0 else 0
                out = [(self.lot, k, defects)]
            if self.count <= self.config.reorder_at and not self.refilling:
                self._ask_refill()
        self.n_taken += sum(k for _, k, _ in out)
        return out

    def available(self) -> simpy.Event:
        """An event that fires when at least one unit is there."""
        if self.level > 0:
            ev = self.sim.event()
            ev.succeed()
            return ev
        if self._available is None:
            self._available = self.sim.event()
        return self._available

    def _notify(self) -> None:
        if self._available is not None and self.level > 0:
            ev, self._available = self._available, None
            ev.succeed()

    # -- refills -------------------------------------------------------------
    def _ask_refill(self) -> None:
        self.refilling = True
        ctl = self.device.controller
        done = ctl.request_material(self.device, self) if ctl is not None else None
        if done is not None:
            done.callbacks.append(lambda _: self.refilled())
        else:
            self.sim.process(self._refill_locally())

    def _refill_locally(self) -> Generator[simpy.Event, Any, None]:
        yield self.sim.timeout(self.config.refill.sample(self.sim.stream(f"{self.path}/refill")))
        self.refilled()

    def refilled(self) -> None:
        """A full reel or magazine of the next lot is in (called by whoever brought it); what
        is left of the old lot goes back to stores."""
        if self.count:
            self.n_returned += self.count
            self.sim.recorder.component(self.part, self.lot, self.count, 0, "returned", -1, self.path)
        self.count = self.capacity
        self.n_received += self.capacity
        self.lot = self._next_lot()
        self.refilling = False
        self.n_refills += 1
        self.sim.recorder.log("refill", self.path, -1, self.lot)
        self._notify()

    # -- pretested feeders ---------------------------------------------------
    def stats(self) -> dict[str, Any]:
        """A row of the feeders table: the feeder's material balance (units)."""
        return {
            "feeder": self.path,
            "device": self.device.name,
            "part_number": self.part,
            "presentation": self.config.presentation,
            "pretested": self.config.pretested,
            "capacity": self.capacity,
            "lots": self.lot_no,
            "refills": self.n_refills,
            "received": self.n_received,
            "taken": self.n_taken,
            "returned": self.n_returned,
            "level": self.stock,
            "jams": self.n_jams,
        }

    def has_space(self) -> bool:
        return len(self.units) < self.capacity

    def space(self) -> simpy.Event:
        """An event that fires when a pretested feeder has room for a unit."""
        if self.has_space():
            ev = self.sim.event()
            ev.succeed()
            return ev
        if self._space is None:
            self._space = self.sim.event()
        return self._space

    def put(self, lot: str, defective: bool) -> None:
        """A pretest station adds one unit (call only when :meth:`has_space`)."""
        self.units.append((lot, defective))
        self.n_received += 1
        self._notify()


@register_fault_kind
class FeederJam(FaultKind):
    """A feeder jams (a tape that does not advance, parts wedged in a bowl's track) for
    ``duration``: the device waits (starved) for its parts until the jam is cleared."""

    name = "feeder-jam"
    description = "The feeder presents nothing for `duration`; its device waits for it."
    target = "feeder"

    def accepts(self, entity: Any) -> bool:
        return isinstance(entity, Feeder)

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        entity.jam()
        done = ctx.sim.timeout(duration_s)
        done.callbacks.append(lambda _: entity.clear())
        return Injected(done, (entity.path, entity.device.path))

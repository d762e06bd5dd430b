"""Nodes of the material flow, their common configuration, and the kind registry.

Every source, station and sink is a :class:`Node` with a path ``cells/<name>``.
A node kind registers itself with :func:`register_node_kind`, naming the
scenario section it is declared in (``sources``, ``stations`` or ``sinks``),
the ``kind`` a scenario writes, and its configuration model. The scenario loader
builds its schema from this registry, so a new kind needs no change elsewhere.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

from pydantic import Field, field_validator

from ...config import Config, Count, Dist, Name, Probability, Units, config_error, show_value
from ...sim.part import Part
from ...sim.simulation import Simulation
from ...sim.states import STATE_NAMES
from .control import Consumption, DeviceController
from .downtime import (
    CalendarConfig,
    FailureModeConfig,
    MaintenanceConfig,
    RepairCrews,
    start_calendar,
    start_failure_modes,
    start_maintenance,
)
from .queues import Inlet, Queue, TypedQueue
from .routing import Route, Router, RouteSpec, make_router
from .server import Server

if TYPE_CHECKING:
    from ..feeding.components import Feeder
    from .motion import MotionController

__all__ = [
    "NODE_KINDS",
    "BuildContext",
    "DowntimeConfig",
    "EquipmentConfig",
    "EquipmentNode",
    "Node",
    "NodeConfig",
    "kinds_in",
    "register_node_kind",
]


Ref = tuple[tuple[str | int, ...], str, str]


class NodeConfig(Config):
    """Fields every node has, and the static facts the scenario checks use.

    Subclasses override the query methods below where their kind differs.
    """

    name: Name = Field(description="Unique name; the node's path is `cells/<name>`.")
    kind: str = Field("", description="The node kind (each kind's table fixes it).")

    def route_specs(self) -> dict[str, RouteSpec]:
        """Outgoing routes by their key (``to``, ``reject_to``)."""
        to = getattr(self, "to", None)
        return {"to": to} if isinstance(to, RouteSpec) else {}

    def references(self) -> list[Ref]:
        """Names this table refers to: (key path, ``crew``/``calendar``/``operators``/``pick``, name)."""
        return []

    def creates(self) -> set[str]:
        """Part types that enter the system here."""
        return set()

    def takes_parts(self) -> bool:
        """Whether other nodes may send parts here."""
        return True

    def needs_route(self) -> bool:
        """Whether the node must say where its parts go."""
        return False

    def accepted_types(self) -> set[str] | None:
        """Part types the node can take (``None``: any)."""
        return None

    def output_types(self, arriving: set[str]) -> set[str]:
        """Part types that leave the node, given those that arrive."""
        return set(arriving)

    def is_pick_store(self) -> bool:
        """Whether robots pick from it (it has no ``to``)."""
        return False

    def input_capacity(self) -> float:
        """Parts it takes before it refuses more (``math.inf``: it never refuses), parts."""
        return math.inf

    def needs_controller(self) -> bool:
        """Whether it does nothing unless a computer commands it."""
        return False


class DowntimeConfig(NodeConfig):
    """Fields of every node that can fail, be maintained or work shifts."""

    failures: list[FailureModeConfig] = Field(
        default_factory=list,
        description="Failure mode table, or a list of them (see *failure mode*).",
    )
    maintenance: MaintenanceConfig | None = Field(None, description="Scheduled maintenance (see *maintenance*).")
    calendar: Name | None = Field(None, description="Shift calendar (`[calendars.<name>]`); none = always on.")

    @field_validator("failures", mode="before")
    @classmethod
    def _one_or_many(cls, v: Any) -> Any:
        if isinstance(v, dict):
            return [v]
        if not isinstance(v, list):
            raise config_error(f"got {show_value(v)} (expected a failure table or a list of them)")
        return v

    def references(self) -> list[Ref]:
        refs: list[Ref] = [(("failures", i, "crew"), "crew", f.crew) for i, f in enumerate(self.failures) if f.crew]
        if self.maintenance is not None and self.maintenance.crew:
            refs.append((("maintenance", "crew"), "crew", self.maintenance.crew))
        if self.calendar is not None:
            refs.append((("calendar",), "calendar", self.calendar))
        return refs


class EquipmentConfig(DowntimeConfig):
    """Fields of every station with servers and an input queue (machines, robots, vision, ...)."""

    servers: Units = Field(1, description="Parallel servers (identical units of capacity).")
    buffer: Count | None = Field(
        None,
        description="Input queue capacity, parts, excluding parts in service; omitted = unbounded.",
    )
    to: Route | None = Field(
        None,
        description='Where finished parts go: a node name, `{ a = 0.3, b = 0.7 }` or `{ by_part = { t = "a" } }`.',
    )
    setup: Dist | None = Field(None, description="Setup time when the part type changes, seconds.")
    defect_rate: Probability = Field(0.0, description="Probability that an operation makes the part defective.")
    opportunities: Count = Field(
        0, description="Defect opportunities an operation adds to the part (joints), for DPMO."
    )

    def needs_route(self) -> bool:
        return True

    @property
    def queue_capacity(self) -> float:
        """``buffer`` as a queue capacity (``math.inf`` when omitted)."""
        return math.inf if self.buffer is None else self.buffer

    def input_capacity(self) -> float:
        return self.queue_capacity + self.servers


@dataclass
class BuildContext:
    """Shared resources handed to nodes while a model is built."""

    crews: RepairCrews
    calendars: Mapping[str, CalendarConfig] = field(default_factory=dict)
    extras: dict[str, Any] = field(default_factory=dict)


class Node:
    """Base of all nodes. Subclasses set ``kind``, ``section`` and ``config_type``.

    Life cycle: ``__init__`` (create queues and servers), ``connect(nodes)``
    (resolve routes), ``start()`` (start processes).
    """

    kind: ClassVar[str] = ""
    section: ClassVar[str] = "stations"
    config_type: ClassVar[type[NodeConfig]] = NodeConfig
    #: Whether the node is equipment with servers and states.
    equipment: ClassVar[bool] = False

    def __init__(self, sim: Simulation, config: NodeConfig, ctx: BuildContext) -> None:
        self.sim = sim
        self.config = config
        self.ctx = ctx
        self.name = config.name
        self.path = f"cells/{config.name}"
        self.inlet: Inlet | None = None
        #: The queue robots pick from (buffers, magazines and feeders without ``to``), else None.
        self.pick_queue: Queue | TypedQueue | None = None
        self.router: Router | None = None
        self.servers: list[Server] = []
        self.n_out = 0
        self.n_scrapped = 0
        sim.register(self.path, self)
        sim.recorder.register(self)

    # -- topology ------------------------------------------------------------
    def connect(self, nodes: Mapping[str, Node]) -> None:
        """Resolve routes to the nodes of the model."""
        spec = self.config.route_specs().get("to")
        if spec is not None:
            self.router = make_router(self.path, spec, nodes, self.sim.stream(f"{self.path}/routing"))

    def start(self) -> None:
        """Start the node's processes."""

    # -- parts ---------------------------------------------------------------
    def scrap(self, part: Part, reason: str) -> None:
        """Remove ``part`` from the system as scrap."""
        self.n_scrapped += 1
        self.sim.recorder.leave(part, "scrap", self.path, reason)

    # -- statistics ----------------------------------------------------------
    def queue_stats(self) -> tuple[float, float, int]:
        """(time-weighted queue area in part-seconds, wait sum s, waits)."""
        stats = self.inlet.queue_stats() if self.inlet is not None else None
        return stats if stats is not None else (math.nan, math.nan, 0)

    def feeder_rows(self) -> list[dict[str, Any]]:
        """The rows of the feeders table (feeders.csv, :data:`~factory.cells.feeding.components.FEEDER_COLUMNS`)
        of the node's component feeders; none for a node without equipment."""
        return []

    def raw_stats(self) -> dict[str, Any]:
        """Raw accumulations since the warm-up, for ``reports.station_table``."""
        area, wait_sum, wait_n = self.queue_stats()
        row: dict[str, Any] = {
            "station": self.name,
            "path": self.path,
            "kind": self.kind,
            "servers": len(self.servers),
            "observed_s": sum(s.tracker.total() for s in self.servers) if self.servers else math.nan,
            "queue_area": area,
            "wait_sum_s": wait_sum,
            "waits": wait_n,
            "parts_in": self.inlet.parts_in() if self.inlet is not None else 0,
            "parts_out": self.n_out,
            "parts_scrapped": self.n_scrapped,
        }
        for i, name in enumerate(STATE_NAMES):
            row[f"{name}_s"] = sum(s.tracker.acc[i] for s in self.servers) if self.servers else math.nan
        return row

    def reset(self, now: float) -> None:
        """Warm-up: counters and accumulators start over."""
        self.n_out = 0
        self.n_scrapped = 0
        for s in self.servers:
            s.tracker.reset(now)
        if self.inlet is not None:
            self.inlet.reset(now)

    def close(self, now: float) -> None:
        for s in self.servers:
            s.tracker.close(now)
        if self.inlet is not None:
            self.inlet.close(now)


class EquipmentNode(Node):
    """A node with servers that fail, are maintained and work shifts.

    ``n_servers`` defaults to the configuration's ``servers`` (1 if it has none).
    """

    equipment = True
    config: Any

    def __init__(
        self,
        sim: Simulation,
        config: DowntimeConfig,
        ctx: BuildContext,
        n_servers: int | None = None,
    ) -> None:
        super().__init__(sim, config, ctx)
        equipment = config if isinstance(config, EquipmentConfig) else None
        n = (equipment.servers if equipment is not None else 1) if n_servers is None else n_servers
        self.servers = [self.make_server(i) for i in range(n)]
        #: The controller that commands this device (see :mod:`factory.cells.core.control`), if any.
        self.controller: DeviceController | None = None
        #: The component feeders this device draws from, by part number (none unless it has some).
        self.feeders: dict[str, Feeder] = {}
        #: Per server index: what its last operation consumed (devices that consume counted material).
        self.last_consumed: dict[int, list[Consumption]] = {}
        #: The control computer of this device's robot motions (None: the robot's own, or no robot).
        self.motion: MotionController | None = None
        sim.recorder.register_equipment(self.path, [s.tracker for s in self.servers])
        rate = equipment.defect_rate if equipment is not None else 0.0
        self._quality = sim.stream(f"{self.path}/quality") if rate > 0 else None
        setup = equipment.setup if equipment is not None else None
        #: Defect opportunities an operation adds to the part (``opportunities``), for DPMO.
        self.opportunities = equipment.opportunities if equipment is not None else 0
        self._setup = setup.sampler(sim.stream(f"{self.path}/setup")) if setup is not None else None

    def feeder_rows(self) -> list[dict[str, Any]]:
        return [f.stats() for f in self.feeders.values()]

    def scrap(self, part: Part, reason: str) -> None:
        """Remove ``part`` from the system as scrap, and tell the controller."""
        super().scrap(part, reason)
        if self.controller is not None:
            self.controller.scrapped(self, part, reason)

    def make_server(self, index: int) -> Server:
        """Create server ``index`` (a hook for nodes with their own server class)."""
        return Server(self, index)

    def failure_modes(self) -> list[FailureModeConfig]:
        """The failure modes of every server (a hook: feeders add jams)."""
        return list(self.config.failures)

    def start(self) -> None:
        cfg = self.config
        modes = self.failure_modes()
        for s in self.servers:
            s.proc = self.sim.process(self.serve(s))
            start_failure_modes(s, modes, self.ctx.crews)
            if cfg.maintenance is not None:
                start_maintenance(s, cfg.maintenance, self.ctx.crews)
        if cfg.calendar is not None:
            start_calendar(self.servers, self.ctx.calendars[cfg.calendar], cfg.calendar)

    def serve(self, server: Server) -> Any:  # pragma: no cover - abstract
        """The process of one server (a generator)."""
        raise NotImplementedError

    def apply_quality(self, part: Part) -> None:
        """Add the operation's defect opportunities; a defect with probability ``defect_rate``."""
        part.opportunities += self.opportunities
        if self._quality is not None and self._quality.random() < self.config.defect_rate:
            part.add_defects(1)


N = TypeVar("N", bound=type[Node])

#: Registered node kinds by (section, kind).
NODE_KINDS: dict[tuple[str, str], type[Node]] = {}


def register_node_kind(cls: N) -> N:
    """Class decorator: make ``cls`` available to scenarios as ``kind = cls.kind``."""
    key = (cls.section, cls.kind)
    if not cls.kind:
        raise ValueError(f"{cls.__name__} has no kind")
    if key in NODE_KINDS and NODE_KINDS[key] is not cls:
        raise ValueError(f"node kind {cls.kind!r} is already registered in {cls.section!r}")
    NODE_KINDS[key] = cls
    return cls


def kinds_in(section: str) -> dict[str, type[Node]]:
    """Registered kinds of one section, by kind."""
    return {k: c for (s, k), c in NODE_KINDS.items() if s == section}

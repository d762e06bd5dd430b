"""Processor nodes of the URPP and the software versions they run, with their faults.

A :class:`ProcessorNode` (entity ``urpp/node/<i>``, ``i`` its network port) runs one task
at a time (a FIFO processor: ``service_s`` seconds per task) and may be **physically
faulty**: while faulty it corrupts what it emits, by the node's ``effect``:

* ``"wrong-value"`` — every result it emits is wrong, and wrong in a way of its own
  (``value + 1e6 x (i + 1)``: two faulty nodes never agree on a wrong value); its
  diagnostic reports are inverted (it accuses the nodes that pass and clears those that
  fail, the worst a single liar can do to a majority rule);
* ``"omission"`` — it emits nothing (no results, no reports).

Faults nest (two faults need two clearings). A **transient** fault clears by itself after
its duration; a **permanent** one lasts until repaired (its duration is the repair time).
Both are sampled (rates in :class:`NodeConfig`, streams ``urpp/node/<i>/faults``,
``urpp/node/<i>/transient``, ``urpp/node/<i>/repair``) or injected with the fault kind
``urpp-node`` (:class:`UrppNodeFault`, param ``persistence``). Every episode is kept in
:attr:`ProcessorNode.episodes` (the ground truth the diagnosis is measured against).

A :class:`SoftwareVersion` (entity ``urpp/version/<task>/<v>``) is version ``v`` of a task:
the fault kind ``urpp-design`` (:class:`UrppDesignFault`) gives it a design fault for a
while: it then fails on each input with probability ``probability`` (its sampled,
per-input failures are drawn by :mod:`factory.urpp.programs`).

>>> from factory.sim.simulation import Simulation
>>> sim = Simulation(seed=1)
>>> node = ProcessorNode(sim, 3)
>>> _ = node.start_fault("transient", 0.5)
>>> node.faulty, node.corrupt(2.0), node.name
(True, 4000002.0, 'urpp/node/3')
>>> sim.run(until=1.0)
>>> node.faulty, [(e.persistence, e.start_s, e.end_s) for e in node.episodes]
(False, [('transient', 0.0, 0.5)])
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import simpy
from pydantic import Field, PlainValidator, WithJsonSchema

from ..config import (
    MAX_SECONDS,
    Config,
    DocType,
    PositiveSeconds,
    Probability,
    Real,
    config_error,
    show_value,
)
from ..faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ..sim.simulation import Simulation

__all__ = [
    "MAX_RATE_PER_S",
    "MIN_RATE_PER_S",
    "NODE_FAULT_OFFSET",
    "FaultEpisode",
    "NodeConfig",
    "ProcessorNode",
    "SoftwareVersion",
    "UrppDesignFault",
    "UrppDesignFaultParams",
    "UrppNodeFault",
    "UrppNodeFaultParams",
    "node_path",
    "version_path",
]

log = logging.getLogger(__name__)

#: A node with a wrong-value fault emits ``value + NODE_FAULT_OFFSET * (index + 1)``.
NODE_FAULT_OFFSET = 1.0e6


#: Smallest rate of faults other than 0, 1/s: one per 100 years (the mean time between them is a duration).
MIN_RATE_PER_S = 1.0 / MAX_SECONDS
#: Largest rate of faults, 1/s: one per millisecond (each fault is an episode kept in the records).
MAX_RATE_PER_S = 1000.0


def _rate(value: Any) -> float:
    rate = Real(0.0, MAX_RATE_PER_S)(value)
    if 0.0 < rate < MIN_RATE_PER_S:
        raise config_error(
            f"got {show_value(value)} (expected 0 or at least one per 100 years, {MIN_RATE_PER_S:.3g}/s)"
        )
    return rate


#: A rate of faults, 1/s: 0, or one per 100 years to one per millisecond.
Rate = Annotated[
    float,
    PlainValidator(_rate),
    WithJsonSchema({"type": "number"}),
    DocType(f"0 or a number in [{MIN_RATE_PER_S:.3g}, {MAX_RATE_PER_S:g}]", "1/s"),
]
Persistence = Literal["permanent", "transient"]
Effect = Literal["wrong-value", "omission"]


def node_path(index: int) -> str:
    """House name of processor node ``index``: ``urpp/node/<index>``."""
    return f"urpp/node/{index}"


def version_path(task: str, version: int) -> str:
    """House name of version ``version`` of ``task``: ``urpp/version/<task>/<version>``."""
    return f"urpp/version/{task}/{version}"


class NodeConfig(Config):
    """Physical faults and repair of every processor node.

    Attributes:
        permanent_rate_per_s: rate of permanent faults of a node, 1/s (0: none sampled).
        transient_rate_per_s: rate of transient faults of a node, 1/s (0: none sampled).
        transient_mean_s: mean duration of a transient fault, s (exponential).
        repair_mean_s: mean time to repair a permanent fault, s (exponential).
        effect: what a faulty node emits: ``"wrong-value"`` or ``"omission"`` (nothing).
    """

    doc_title = "URPP processor nodes"

    permanent_rate_per_s: Rate = Field(0.0, description="Rate of permanent faults of a node, 1/s.")
    transient_rate_per_s: Rate = Field(0.0, description="Rate of transient faults of a node, 1/s.")
    transient_mean_s: PositiveSeconds = Field(0.01, description="Mean length of a transient fault, seconds.")
    repair_mean_s: PositiveSeconds = Field(3600.0, description="Mean repair time of a permanent fault, seconds.")
    effect: Effect = Field(
        "wrong-value",
        description="What a faulty node does: `wrong-value` (emits wrong results) or `omission` (emits nothing).",
    )


@dataclass(slots=True)
class FaultEpisode:
    """One physical fault of a node: from ``start_s`` to ``end_s`` (``nan`` while in effect), seconds."""

    node: int
    persistence: Persistence
    effect: Effect
    source: str
    start_s: float
    end_s: float = math.nan

    def overlaps(self, start_s: float, end_s: float) -> bool:
        """Whether the fault was in effect at some time in ``[start_s, end_s]``."""
        return self.start_s <= end_s and (math.isnan(self.end_s) or self.end_s >= start_s)


class ProcessorNode:
    """A processor node of the URPP (see the module docstring); registered as ``urpp/node/<index>``.

    Args:
        sim: the simulation. index: its network port. config: its fault rates (default: none).
        register: register it as an entity of ``sim``.
        name: its path (default ``urpp/node/<index>``; a host replica's ``urpp/host/<c>/node/<i>``).

    Attributes:
        cpu: a capacity-1 ``simpy.Resource`` (tasks queue first come, first served).
        episodes: every fault episode, in order of start.
        listeners: callables ``f(node, faulty)`` told when the node becomes faulty or fault-free.
        busy_s: seconds spent executing tasks.
    """

    def __init__(
        self,
        sim: Simulation,
        index: int,
        config: NodeConfig | None = None,
        register: bool = True,
        name: str | None = None,
    ) -> None:
        self.sim = sim
        self.index = index
        self.name = name or node_path(index)
        self.config = config if config is not None else NodeConfig()
        self.cpu = simpy.Resource(sim.env, capacity=1)
        self.episodes: list[FaultEpisode] = []
        self._active: list[FaultEpisode] = []
        self.listeners: list[Callable[[ProcessorNode, bool], None]] = []
        self.busy_s = 0.0
        if register:
            sim.register(self.name, self)
        cfg = self.config
        if cfg.permanent_rate_per_s > 0.0 or cfg.transient_rate_per_s > 0.0:
            sim.process(self._sample_faults())

    # -- state ----------------------------------------------------------------------------
    @property
    def faulty(self) -> bool:
        """Whether a physical fault is in effect now."""
        return bool(self._active)

    @property
    def effect(self) -> Effect | None:
        """The effect of the oldest fault in effect (``None`` when fault-free)."""
        return self._active[0].effect if self._active else None

    def faulty_during(self, start_s: float, end_s: float) -> bool:
        """Whether some fault was in effect at a time in ``[start_s, end_s]`` (seconds)."""
        return any(e.overlaps(start_s, end_s) for e in self.episodes)

    def corrupt(self, value: float | None) -> float | None:
        """What the node emits for a computed ``value`` now (``value`` itself when fault-free)."""
        effect = self.effect
        if effect is None or value is None:
            return value
        if effect == "omission":
            return None
        return value + NODE_FAULT_OFFSET * (self.index + 1)

    # -- executing ------------------------------------------------------------------------
    def execute(self, service_s: float) -> Generator[simpy.Event, Any, None]:
        """Process: hold the processor for ``service_s`` seconds (after the tasks queued before)."""
        with self.cpu.request() as req:
            yield req
            yield self.sim.timeout(service_s)
            self.busy_s += service_s

    # -- faults ---------------------------------------------------------------------------
    def start_fault(
        self, persistence: Persistence, duration_s: float, effect: Effect | None = None, source: str = "injected"
    ) -> simpy.Event:
        """Make the node faulty now for ``duration_s`` seconds (a permanent fault: until repaired
        ``duration_s`` from now; ``inf``: never). Returns the event that fires when it clears."""
        if persistence not in ("permanent", "transient"):
            raise ValueError(f"persistence must be 'permanent' or 'transient', got {persistence!r}")
        if not duration_s >= 0.0:
            raise ValueError(f"duration_s must be >= 0, got {duration_s!r}")
        ep = FaultEpisode(self.index, persistence, effect or self.config.effect, source, self.sim.now)
        was = self.faulty
        self.episodes.append(ep)
        self._active.append(ep)
        self.sim.recorder.log("urpp-node-fault", self.name, -1, f"{persistence}:{ep.effect}:{source}")
        log.debug("%s %s fault at %s s", self.name, persistence, self.sim.now)
        if not was:
            self._tell(True)
        done = self.sim.event()
        if math.isfinite(duration_s):
            self.sim.timeout(duration_s).callbacks.append(lambda _: self._clear(ep, done))
        return done

    def _clear(self, ep: FaultEpisode, done: simpy.Event) -> None:
        ep.end_s = self.sim.now
        self._active.remove(ep)
        kind = "urpp-node-repair" if ep.persistence == "permanent" else "urpp-node-clear"
        self.sim.recorder.log(kind, self.name, -1, ep.persistence)
        if not self._active:
            self._tell(False)
        done.succeed(ep)

    def _tell(self, faulty: bool) -> None:
        for f in list(self.listeners):
            f(self, faulty)

    def _sample_faults(self) -> Generator[simpy.Event, Any, None]:
        cfg = self.config
        arrivals = self.sim.stream(f"{self.name}/faults")
        transient = self.sim.stream(f"{self.name}/transient")
        repair = self.sim.stream(f"{self.name}/repair")
        total = cfg.permanent_rate_per_s + cfg.transient_rate_per_s
        while True:
            yield self.sim.timeout(float(arrivals.exponential(1.0 / total)))
            if arrivals.random() * total < cfg.permanent_rate_per_s:
                self.start_fault("permanent", float(repair.exponential(cfg.repair_mean_s)), source="sampled")
            else:
                self.start_fault("transient", float(transient.exponential(cfg.transient_mean_s)), source="sampled")


class SoftwareVersion:
    """Version ``version`` of task ``task`` (an entity ``urpp/version/<task>/<version>``).

    Attributes:
        injected: the failure probabilities of the design faults injected now (per input).
    """

    def __init__(self, sim: Simulation, task: str, version: int, register: bool = True) -> None:
        self.sim = sim
        self.task = task
        self.version = version
        self.name = version_path(task, version)
        self.injected: list[float] = []
        if register:
            sim.register(self.name, self)

    @property
    def injected_probability(self) -> float:
        """Probability that an injected design fault makes this version fail on an input (0 without one)."""
        ok = 1.0
        for p in self.injected:
            ok *= 1.0 - p
        return 1.0 - ok

    def inject(self, probability: float, duration_s: float) -> simpy.Event:
        """Give the version a design fault failing on each input with ``probability`` for ``duration_s`` s."""
        self.injected.append(probability)
        self.sim.recorder.log("urpp-design-fault", self.name, -1, repr(probability))
        done = self.sim.event()

        def end(_: simpy.Event) -> None:
            self.injected.remove(probability)
            self.sim.recorder.log("urpp-design-fix", self.name)
            done.succeed()

        if math.isfinite(duration_s):
            self.sim.timeout(duration_s).callbacks.append(end)
        return done


# -- fault kinds -------------------------------------------------------------------------------


class UrppNodeFaultParams(Config):
    """Parameters of ``urpp-node``: ``persistence`` (``"transient"``: clears after the duration;
    ``"permanent"``: repaired after it) and ``effect`` (default: the node's configured effect)."""

    doc_title = "urpp-node parameters"

    persistence: Persistence = "transient"
    effect: Effect | None = None


class UrppDesignFaultParams(Config):
    """Parameters of ``urpp-design``: ``probability`` that the version fails on an input."""

    doc_title = "urpp-design parameters"

    probability: Probability = 1.0


def _same_sim(ctx: FaultContext, entity: Any) -> None:
    if entity.sim is not ctx.sim:
        raise ValueError(f"{entity.name} belongs to another simulation")


@register_fault_kind
class UrppNodeFault(FaultKind):
    """A URPP processor node is physically faulty for ``duration`` (transient or permanent)."""

    name = "urpp-node"
    description = "A URPP node emits wrong values (or nothing) for `duration`; transient or permanent (repair)."
    target = "urpp"
    params_model = UrppNodeFaultParams

    def accepts(self, entity: Any) -> bool:
        return isinstance(entity, ProcessorNode)

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        _same_sim(ctx, entity)
        p = params if isinstance(params, UrppNodeFaultParams) else UrppNodeFaultParams()
        return Injected(entity.start_fault(p.persistence, duration_s, p.effect), (entity.name,))


@register_fault_kind
class UrppDesignFault(FaultKind):
    """A software version has a design fault for ``duration``: it fails on inputs with ``probability``."""

    name = "urpp-design"
    description = "A URPP software version fails on each input with `probability` for `duration`."
    target = "urpp"
    params_model = UrppDesignFaultParams

    def accepts(self, entity: Any) -> bool:
        return isinstance(entity, SoftwareVersion)

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        _same_sim(ctx, entity)
        p = params if isinstance(params, UrppDesignFaultParams) else UrppDesignFaultParams()
        return Injected(entity.inject(p.probability, duration_s), (entity.name,))

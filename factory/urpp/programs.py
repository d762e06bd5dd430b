"""n-version programs on the URPP: a control application as a task graph, each task run
in ``n`` dissimilar versions on ``n`` different nodes, its results voted by the successors.

The application is a chain of tasks (by default the seed's robot controller pipeline,
:data:`ROBOT_PIPELINE`: inverse kinematics -> trajectory planning -> dynamics -> arm
control). One control cycle (:meth:`UrppComputer.compute`):

1. the station (the robot's sensor and actuator side, network port ``station_port``)
   sends the request (``request_bits``) to the ``n`` nodes of the first task;
2. each node of a task runs its version (``service_s`` on its processor, FIFO) and sends
   its result (``result_bits``) over the :class:`~factory.urpp.switching.SwitchNetwork`
   to every node of the successor task, which **votes** on the ``n`` results (the
   configured voter of :mod:`factory.urpp.voting`) and computes from the voted value;
3. the last task's results are voted at the station: the cycle's outcome is
   ``"agreed-correct"``, ``"agreed-wrong"``, ``"no-majority"`` or, when the station voted
   later than the deadline, ``"deadline-miss"``. The last task's results also go to the
   first task's nodes, which vote them as the next cycle's feedback: every task's nodes
   are tested, the testing graph is a cycle (see :mod:`factory.urpp.diagnosis`).

A voter votes once it has a result from every version, or ``vote_timeout_s`` after the
first arrived (missing results dissent). A node without a voted input computes nothing and
sends "no result" (``None``) at once, so that a failed vote propagates without waiting.

**Values.** The request ``r`` is the number ``r``; task ``k`` (from 0) adds ``k + 1``, so
the correct answer is known independently. A version with a design fault on an input adds
``VERSION_WRONG_OFFSET x (v + 1)`` (wrong in its own way) or, when the coincident failures
on that input share their wrong value, :data:`COMMON_WRONG_OFFSET`; a faulty node corrupts
what it emits (:mod:`factory.urpp.nodes`). Wrong inputs propagate.

**Design faults (Eckhardt–Lee).** Each input of task ``t`` has a *difficulty* ``theta``:
the probability that a version fails on it, shared by the versions, which then fail
independently given ``theta``. ``difficulty="independent"``: ``theta = q`` for every input;
``"beta"``: ``theta ~ Beta(q c, (1 - q) c)`` (mean ``q``, concentration ``c``; the smaller
``c``, the stronger the correlation). The failing versions of an input share one wrong
value with probability ``shared_wrong_value``. The failure probability of a vote is
:func:`coincident_failure_probability` (``sum_k C(n,k) E[theta^k (1-theta)^(n-k)]``).
Streams: ``urpp/version/<task>/difficulty`` and ``urpp/version/<task>/<v>/design``.

>>> from factory.sim.simulation import Simulation
>>> sim = Simulation(seed=3)
>>> urpp = UrppComputer(sim, UrppConfig())
>>> done = urpp.compute(7, deadline_s=0.01)
>>> sim.run(until=1.0)
>>> done.value.outcome, done.value.value, round(done.value.latency_s * 1e6, 3)
('agreed-correct', 17.0, 1075.78)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

import simpy

from ..sim.simulation import Simulation
from .config import ROBOT_PIPELINE, TaskSpec, UrppConfig, coincident_failure_probability
from .nodes import ProcessorNode, SoftwareVersion, version_path
from .switching import SwitchNetwork
from .topology import build_esdn
from .voting import VoteResult, vote

__all__ = [
    "COMMON_WRONG_OFFSET",
    "OUTCOMES",
    "ROBOT_PIPELINE",
    "VERSION_WRONG_OFFSET",
    "CycleOutcome",
    "Participant",
    "Plan",
    "TaskSpec",
    "UrppComputer",
    "UrppConfig",
    "VersionTest",
    "VoteRecord",
    "coincident_failure_probability",
]

#: The outcomes of a control cycle.
OUTCOMES = ("agreed-correct", "agreed-wrong", "no-majority", "deadline-miss")
#: A version failing on an input in a way of its own adds ``VERSION_WRONG_OFFSET * (v + 1)``.
VERSION_WRONG_OFFSET = 1000.0
#: Coincident failures sharing their wrong value add ``COMMON_WRONG_OFFSET``.
COMMON_WRONG_OFFSET = 0.5


@dataclass(frozen=True, slots=True)
class Participant:
    """A copy of version ``version`` of a task on ``node``; a ``shadow`` copy is tested, not voted."""

    version: int
    node: int
    shadow: bool = False


@dataclass(frozen=True)
class Plan:
    """Where the versions run: ``slots[t][v]`` the node of version ``v`` of task ``t``; ``excluded[t]``
    the versions left out of the vote (a degraded group; their nodes run shadow copies);
    ``shadows[t]`` extra shadow copies ``(version, node)`` on nodes declared faulty; ``spares``."""

    slots: tuple[tuple[int, ...], ...]
    excluded: tuple[frozenset[int], ...]
    shadows: tuple[tuple[tuple[int, int], ...], ...]
    spares: tuple[int, ...]
    epoch: int = 0

    def participants(self, t: int) -> tuple[Participant, ...]:
        """The copies of task ``t``: its voted versions, then its shadows."""
        ex = self.excluded[t]
        act = [Participant(v, node, v in ex) for v, node in enumerate(self.slots[t])]
        return tuple(act + [Participant(v, node, True) for v, node in self.shadows[t]])

    def voted(self, t: int) -> tuple[Participant, ...]:
        """The copies of task ``t`` whose results are voted."""
        return tuple(p for p in self.participants(t) if not p.shadow)

    def slots_of(self, node: int) -> int:
        """How many copies ``node`` runs (each votes once per cycle)."""
        return sum(1 for t in range(len(self.slots)) for p in self.participants(t) if p.node == node)


@dataclass(frozen=True, slots=True)
class VersionTest:
    """A vote's verdict on one copy: ``passed`` (``None``: the vote did not agree, no one is blamed)."""

    node: int
    version: int
    shadow: bool
    passed: bool | None


@dataclass(frozen=True)
class VoteRecord:
    """One vote on the results of ``tested_task`` in cycle ``cycle`` (started at ``cycle_start_s``, due
    ``cycle_deadline_s`` later) at node
    ``tester`` (``None``: the station); ``tests`` its verdict on each copy, ``plan`` the cycle's plan."""

    cycle: int
    time_s: float
    tester: int | None
    tester_task: str | None
    tested_task: str
    result: VoteResult
    tests: tuple[VersionTest, ...]
    plan: Plan
    cycle_start_s: float = 0.0
    cycle_deadline_s: float = math.inf


@dataclass
class CycleOutcome:
    """The outcome of one control cycle (times in s)."""

    request_id: int
    cycle: int
    outcome: str
    latency_s: float
    value: Any
    expected: float
    started_s: float
    deadline_s: float
    vote: VoteResult | None = None
    voted_outcome: str = ""


@dataclass
class _Inbox:
    expected: tuple[Participant, ...]
    then: Callable[[VoteResult], None]
    tested: int
    tester: int | None
    tester_task: str | None
    values: dict[Participant, Any] = field(default_factory=dict)
    done: bool = False


@dataclass
class _Cycle:
    id: int
    request: int
    t0: float
    deadline_s: float
    plan: Plan
    design: tuple[tuple[float, ...], ...]
    event: simpy.Event
    inboxes: dict[tuple[Any, ...], _Inbox] = field(default_factory=dict)


# -- the computer ------------------------------------------------------------------------------


class UrppComputer:
    """The URPP running a :class:`UrppConfig`'s application (see the module docstring).

    Args:
        sim: the simulation. config: the computer. network: an existing network (default:
            a new :class:`SwitchNetwork` on ``build_esdn(n_ports)`` with ``config.network``).

    Attributes:
        nodes: the :class:`~factory.urpp.nodes.ProcessorNode` of each node port.
        versions: ``versions[t][v]``, the :class:`~factory.urpp.nodes.SoftwareVersion` entities.
        plan: the current :class:`Plan` (a cycle keeps the plan it started with).
        outcomes: every finished cycle's :class:`CycleOutcome`.
        vote_listeners: callables told every :class:`VoteRecord` (the diagnosis hooks in here).
        cycle_listeners: callables told every :class:`CycleOutcome`.
    """

    def __init__(self, sim: Simulation, config: UrppConfig, network: SwitchNetwork | None = None) -> None:
        self.sim = sim
        self.config = config
        self.network = (
            network if network is not None else SwitchNetwork(sim, build_esdn(config.n_ports), config.network)
        )
        self.station = config.station
        self.tasks = tuple(config.tasks)
        self.nodes = {p: ProcessorNode(sim, p, config.node) for p in range(config.n_ports) if p != self.station}
        self.versions = tuple(
            tuple(SoftwareVersion(sim, t.name, v) for v in range(config.versions)) for t in self.tasks
        )
        k = len(self.tasks)
        self.plan = Plan(config.node_map(), (frozenset(),) * k, ((),) * k, config.spare_nodes())
        self.outcomes: list[CycleOutcome] = []
        self.vote_listeners: list[Callable[[VoteRecord], None]] = []
        self.cycle_listeners: list[Callable[[CycleOutcome], None]] = []
        self._cycles = 0
        self._offset = tuple(float(i + 1) for i in range(k))

    def expected_value(self, request_id: int) -> float:
        """The correct answer to request ``request_id``."""
        return float(request_id) + math.fsum(self._offset)

    def set_plan(self, plan: Plan) -> None:
        """Use ``plan`` for the cycles started from now on."""
        self.plan = replace(plan, epoch=self.plan.epoch + 1)

    # -- one cycle --------------------------------------------------------------------------
    def compute(self, request_id: int, deadline_s: float) -> simpy.Event:
        """Start a control cycle for request ``request_id`` now; the returned event fires with its
        :class:`CycleOutcome` once the station has voted (``deadline_s``: its deadline from now, s)."""
        if not deadline_s > 0:
            raise ValueError(f"deadline_s must be > 0, got {deadline_s!r}")
        cyc = _Cycle(self._cycles, request_id, self.sim.now, deadline_s, self.plan, self._design(), self.sim.event())
        self._cycles += 1
        last = len(self.tasks) - 1
        station_box = self._inbox(
            cyc, ("station",), cyc.plan.voted(last), last, None, None, lambda r: self._finish(cyc, r)
        )
        for p in cyc.plan.participants(0):
            self._send(cyc, self.station, p.node, self.config.request_bits, partial(self._start, cyc, 0, p, None))
        guard = self.sim.timeout(deadline_s + self.config.vote_timeout_s)
        guard.callbacks.append(lambda _: self._decide(cyc, station_box))
        return cyc.event

    def run_periodic(self, period_s: float, cycles: int, deadline_s: float, first_request: int = 0) -> simpy.Process:
        """Process: start ``cycles`` cycles, one every ``period_s`` s (requests numbered from ``first_request``)."""

        def loop() -> Generator[simpy.Event, Any, None]:
            for i in range(cycles):
                self.compute(first_request + i, deadline_s)
                yield self.sim.timeout(period_s)

        return self.sim.process(loop())

    def _design(self) -> tuple[tuple[float, ...], ...]:
        """Per task and version, what a design fault adds to the result on this cycle's input (0: none)."""
        cfg = self.config
        q, c = cfg.design_fault_probability, cfg.difficulty_concentration
        out = []
        for t, task in enumerate(self.tasks):
            rng = self.sim.stream(f"urpp/version/{task.name}/difficulty")
            theta = float(rng.beta(q * c, (1.0 - q) * c)) if cfg.difficulty == "beta" and 0.0 < q < 1.0 else q
            shared = bool(rng.random() < cfg.shared_wrong_value)
            offs = []
            for v in range(cfg.versions):
                u = self.sim.stream(version_path(task.name, v) + "/design").random(2)
                fail = u[0] < theta or u[1] < self.versions[t][v].injected_probability
                offs.append(0.0 if not fail else COMMON_WRONG_OFFSET if shared else VERSION_WRONG_OFFSET * (v + 1))
            out.append(tuple(offs))
        return tuple(out)

    def _start(self, cyc: _Cycle, t: int, part: Participant, vote_in: VoteResult | None) -> None:
        """A copy of task ``t`` has its input: the request (``t == 0``) or the voted results."""
        if t == 0:
            x: float | None = float(cyc.request)
            last = len(self.tasks) - 1
            self._inbox(cyc, ("closure", part), cyc.plan.participants(last), last, part.node, self.tasks[0].name, None)
        else:
            x = float(vote_in.value) if vote_in is not None and vote_in.agreed else None
        if t + 1 < len(self.tasks):
            after = cyc.plan.participants(t + 1)
            for q in after:
                self._inbox(
                    cyc,
                    ("in", t + 1, q),
                    cyc.plan.participants(t),
                    t,
                    q.node,
                    self.tasks[t + 1].name,
                    partial(self._start, cyc, t + 1, q),
                )
        self.sim.process(self._run(cyc, t, part, x))

    def _run(self, cyc: _Cycle, t: int, part: Participant, x: float | None) -> Generator[simpy.Event, Any, None]:
        """Run a copy on its input ``x`` and send the result; without input, send "no result" (``None``) at once."""
        node = self.nodes[part.node]
        task = self.tasks[t]
        y: float | None = None
        if x is not None:
            yield from node.execute(task.service_s)
            y = x + self._offset[t] + cyc.design[t][part.version]
        if node.effect == "omission":
            return
        y = node.corrupt(y)
        last = len(self.tasks) - 1
        dests: list[tuple[int, tuple[Any, ...]]] = []
        if t < last:
            dests = [(q.node, ("in", t + 1, q)) for q in cyc.plan.participants(t + 1)]
        else:
            if not part.shadow:
                dests.append((self.station, ("station",)))
            dests += [(q.node, ("closure", q)) for q in cyc.plan.participants(0)]
        k = part.version % len(dests)  # rotate the order: spread the results over the receivers
        for dst, key in dests[k:] + dests[:k]:
            self._send(cyc, part.node, dst, task.result_bits, partial(self._arrive, cyc, key, part, y))

    # -- messages and votes -------------------------------------------------------------------
    def _send(self, cyc: _Cycle, src: int, dst: int, bits: int, then: Callable[[], None]) -> None:
        if src == dst:  # a copy on the same node: handed over in memory
            then()
            return
        self.network.send(src, dst, bits).callbacks.append(lambda _: then())

    def _inbox(
        self,
        cyc: _Cycle,
        key: tuple[Any, ...],
        expected: tuple[Participant, ...],
        tested: int,
        tester: int | None,
        tester_task: str | None,
        then: Callable[[VoteResult], None] | None,
    ) -> _Inbox:
        box = cyc.inboxes.get(key)
        if box is None:
            box = _Inbox(expected, then or (lambda r: None), tested, tester, tester_task)
            cyc.inboxes[key] = box
        return box

    def _arrive(self, cyc: _Cycle, key: tuple[Any, ...], sender: Participant, value: Any) -> None:
        box = cyc.inboxes.get(key)
        if box is None or box.done:
            return
        first = not box.values
        box.values[sender] = value
        if len(box.values) == len(box.expected):
            self._decide(cyc, box)
        elif first:
            self.sim.timeout(self.config.vote_timeout_s).callbacks.append(lambda _: self._decide(cyc, box))

    def _close(self, a: Any, b: Any) -> bool:
        if a is None or b is None:
            return False
        tol = self.config.tolerance
        return bool(a == b) if tol is None else abs(float(a) - float(b)) <= tol

    def _decide(self, cyc: _Cycle, box: _Inbox) -> None:
        if box.done:
            return
        box.done = True
        cfg = self.config
        voted = [p for p in box.expected if not p.shadow]
        result = vote([box.values.get(p) for p in voted], cfg.voter, cfg.tolerance)
        tests = []
        for i, p in enumerate(voted):
            passed = (i not in result.dissenters) if result.agreed else None
            tests.append(VersionTest(p.node, p.version, False, passed))
        for p in box.expected:
            if p.shadow:
                passed = self._close(box.values.get(p), result.value) if result.agreed else None
                tests.append(VersionTest(p.node, p.version, True, passed))
        rec = VoteRecord(
            cyc.id,
            self.sim.now,
            box.tester,
            box.tester_task,
            self.tasks[box.tested].name,
            result,
            tuple(tests),
            cyc.plan,
            cyc.t0,
            cyc.deadline_s,
        )
        for f in list(self.vote_listeners):
            f(rec)
        box.then(result)

    def _finish(self, cyc: _Cycle, result: VoteResult) -> None:
        latency = self.sim.now - cyc.t0
        expected = self.expected_value(cyc.request)
        if not result.agreed:
            voted = "no-majority"
        else:
            voted = "agreed-correct" if self._close(result.value, expected) else "agreed-wrong"
        outcome = "deadline-miss" if latency > cyc.deadline_s else voted
        out = CycleOutcome(
            cyc.request, cyc.id, outcome, latency, result.value, expected, cyc.t0, cyc.deadline_s, result, voted
        )
        self.outcomes.append(out)
        self.sim.recorder.log("urpp-cycle", "urpp/station", -1, f"{cyc.request}:{outcome}")
        for f in list(self.cycle_listeners):
            f(out)
        cyc.event.succeed(out)

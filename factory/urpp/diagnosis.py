"""Distributed diagnosis and reconfiguration of the URPP's nodes (no central supervisor).

The seed's URPP uses the votes as tests: "the n redundant processors executing a software
task will arrive at a result which is sent to n processors executing a successor task. The
results are voted and the results used as a test of the health of the antecedent
processors", diagnosed by an algorithm that "tolerates several faults and allows repaired
nodes to be returned" (Hosseini, Kuhl and Reddy) and reconfigured "with no central
supervisor". :class:`Diagnosis` hooks into a :class:`~factory.urpp.programs.UrppComputer`:

* **Tests.** Each vote of a node on its predecessors' results is a test of each of them:
  a copy whose result dissents from the majority (or is missing) fails and is *suspected*
  by that tester (event ``urpp-suspect``). The testing graph is a cycle: the first task's
  nodes vote the last task's results (the next cycle's feedback).
* **Dissemination.** A node, once it has voted everything of a cycle (a *round*), sends its
  tests (``report_bits``) over the network to every other node. A node with a wrong-value
  fault sends its tests inverted; one with an omission fault sends nothing.
* **Decision, at every node.** Once a node has the reports of every tester of the round
  (or ``report_timeout_s`` after the cycle's deadline), it tallies, for each tested copy, the reports
  of the testers it does not hold faulty: a copy fails when more of them say *fail* than
  *pass*. A node with a failing copy is **declared faulty** (``urpp-declare``). With at most
  ``floor((n - 1) / 2)`` faulty nodes per group, the fault-free testers of a group outvote
  the faulty ones, so every fault-free node reaches the true diagnosis after one round
  plus dissemination. A node declared faulty keeps running **shadow** copies (tested, not
  voted); after ``readmit_rounds`` rounds in a row with every copy passing it is
  **readmitted** (``urpp-readmit``): a node whose fault was transient, or repaired, returns.
* **Reconfiguration.** Every fault-free node reaches the same verdict and applies the same
  deterministic rule; the first verdict takes effect ``reconfigure_s`` later (time to load a
  version on a spare), for the cycles started after that. Declared faulty: each of the
  node's voted versions moves to the lowest free spare (``urpp-remap``), the node keeping a
  shadow copy; **without a spare** the version leaves the vote (``urpp-degrade``): the
  group degrades from ``n`` to ``n - 1`` versions voting by the same voter (a strict majority
  of the rest: TMR becomes a duplex that reports ``no-majority`` when its two disagree)
  while at least ``min_versions`` remain; below that the group is left as it is
  (``urpp-no-degrade``). Readmitted: its shadow copies stop, excluded versions return to the
  vote (``urpp-restore``) and a node that runs nothing becomes a spare (``urpp-release``).

Measured (against the nodes' fault episodes): :attr:`Diagnosis.detections` (detection
latency from the fault's onset until every fault-free node has declared it; *false
accusations*: a node declared faulty without a physical fault, e.g. for a version's design
fault) and :attr:`Diagnosis.reconfigurations` (time from the first verdict until the new
mapping is in effect, and until the first cycle that uses it).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from functools import partial

from pydantic import Field

from ..config import Config, PositiveCount, PositiveSeconds, Seconds
from .programs import Plan, UrppComputer, VoteRecord

__all__ = ["Detection", "Diagnosis", "DiagnosisConfig", "NodeView", "Reconfiguration"]

log = logging.getLogger(__name__)

Report = tuple[tuple[str, int, bool], ...]  # (tested task, tested node, passed)


class DiagnosisConfig(Config):
    """The distributed diagnosis and reconfiguration of a URPP computer.

    Attributes:
        report_bits: size of one node's report of a round, bits.
        report_timeout_s: a node decides a round at most this long after the cycle's deadline, s.
        readmit_rounds: rounds in a row a declared node must pass to be readmitted.
        reconfigure_s: time from the verdict until a new mapping is in effect, s.
        min_versions: a group degrades no further than this many voted versions.
    """

    doc_title = "URPP diagnosis"

    report_bits: PositiveCount = Field(128, description="Size of a node's diagnosis report, bits.")
    report_timeout_s: PositiveSeconds = Field(
        2.0e-3, description="How long after a cycle's deadline a node waits for the others' reports, seconds."
    )
    readmit_rounds: PositiveCount = Field(
        2, description="Clean rounds in a row after which a declared node is readmitted."
    )
    reconfigure_s: Seconds = Field(
        5.0e-4, description="Time from a verdict until the new mapping takes effect, seconds."
    )
    min_versions: PositiveCount = Field(2, description="A group is not degraded below this many versions.")


@dataclass
class NodeView:
    """What one node believes: the nodes it holds faulty and its history of verdicts."""

    node: int
    faulty: set[int] = field(default_factory=set)
    streak: dict[int, int] = field(default_factory=dict)
    reports: dict[int, dict[int, Report]] = field(default_factory=dict)
    plans: dict[int, Plan] = field(default_factory=dict)
    decided: set[int] = field(default_factory=set)
    history: list[tuple[float, int, frozenset[int]]] = field(default_factory=list)


@dataclass
class Detection:
    """A node declared faulty in round ``round``: ``first_s`` the first verdict, ``decided_by`` each
    node's verdict time; ``onset_s`` the start of its fault (``nan`` for a false accusation)."""

    node: int
    round: int
    round_start_s: float
    first_s: float
    onset_s: float
    decided_by: dict[int, float] = field(default_factory=dict)
    readmitted_s: float = math.nan

    @property
    def false_accusation(self) -> bool:
        """Whether the node was declared without a physical fault."""
        return math.isnan(self.onset_s)


@dataclass
class Reconfiguration:
    """One change of the mapping: ``action`` (``remap``, ``degrade``, ``no-degrade``, ``restore``,
    ``release``) of version ``version`` of ``task`` because of ``node`` (``spare``: its new node; a
    ``release`` names no task: ``node`` became a spare)."""

    action: str
    node: int
    task: str
    version: int
    spare: int | None
    decided_s: float
    effective_s: float

    @property
    def time_s(self) -> float:
        """Reconfiguration time: from the verdict until the new mapping is in effect, s."""
        return self.effective_s - self.decided_s


class Diagnosis:
    """Distributed diagnosis and reconfiguration of ``computer`` (see the module docstring).

    Attributes:
        views: each node's :class:`NodeView`. detections, reconfigurations: the measurements.
        declared: the nodes declared faulty by the verdicts in effect.
        suspicions: ``(time_s, round, tester, suspected node)`` for every failed test.
    """

    def __init__(self, computer: UrppComputer, config: DiagnosisConfig | None = None) -> None:
        self.computer = computer
        self.sim = computer.sim
        self.config = config if config is not None else DiagnosisConfig()
        self.views = {j: NodeView(j) for j in computer.nodes}
        self.detections: list[Detection] = []
        self.reconfigurations: list[Reconfiguration] = []
        self.declared: set[int] = set()
        self.suspicions: list[tuple[float, int, int, int]] = []
        self._tests: dict[tuple[int, int], list[tuple[str, int, bool]]] = {}
        self._votes: dict[tuple[int, int], int] = {}
        self._round_start: dict[int, float] = {}
        self._round_end: dict[int, float] = {}
        self._open: dict[int, Detection] = {}
        computer.vote_listeners.append(self._on_vote)

    # -- queries -------------------------------------------------------------------------------
    def view(self, node: int) -> frozenset[int]:
        """The nodes ``node`` holds faulty now."""
        return frozenset(self.views[node].faulty)

    @property
    def false_accusations(self) -> int:
        """Detections of nodes without a physical fault."""
        return sum(1 for d in self.detections if d.false_accusation)

    def agreed_s(self, d: Detection) -> float:
        """When every node fault-free since the round's start had declared ``d.node`` (``nan``: not all did)."""
        now = self.sim.now
        judges = [
            j for j, n in self.computer.nodes.items() if j != d.node and not n.faulty_during(d.round_start_s, now)
        ]
        if any(j not in d.decided_by for j in judges):
            return math.nan
        return max((d.decided_by[j] for j in judges), default=math.nan)

    def detection_latency_s(self, d: Detection) -> float:
        """From the fault's onset until every fault-free node had declared it, s (``nan``: false or not agreed)."""
        return self.agreed_s(d) - d.onset_s

    def first_use_s(self, r: Reconfiguration) -> float:
        """Start of the first cycle that used the mapping of ``r`` (``nan``: none yet)."""
        return min((o.started_s for o in self.computer.outcomes if o.started_s >= r.effective_s), default=math.nan)

    # -- tests and reports -----------------------------------------------------------------------
    def _on_vote(self, rec: VoteRecord) -> None:
        if rec.tester is None:  # the station is no node: it tests nobody
            return
        c, tester = rec.cycle, rec.tester
        self._round_start.setdefault(c, rec.cycle_start_s)
        self._round_end.setdefault(c, rec.cycle_start_s + rec.cycle_deadline_s)
        tests = self._tests.setdefault((c, tester), [])
        for t in rec.tests:
            if t.passed is None:
                continue
            tests.append((rec.tested_task, t.node, t.passed))
            if not t.passed:
                self.suspicions.append((rec.time_s, c, tester, t.node))
                self.sim.recorder.log("urpp-suspect", f"urpp/node/{tester}", -1, f"{c}:{t.node}")
        key = (c, tester)
        self._votes[key] = self._votes.get(key, 0) + 1
        if self._votes[key] == rec.plan.slots_of(tester):
            del self._votes[key]
            self._report(c, tester, tuple(self._tests.pop(key)), rec.plan)

    def _report(self, c: int, tester: int, report: Report, plan: Plan) -> None:
        node = self.computer.nodes[tester]
        self._receive(tester, c, tester, report, plan)
        effect = node.effect
        if effect == "omission":
            return
        sent = tuple((t, x, not ok) for t, x, ok in report) if effect == "wrong-value" else report
        net = self.computer.network
        for j in sorted(self.views):
            if j != tester:
                ev = net.send(tester, j, self.config.report_bits)
                ev.callbacks.append(partial(self._delivered, j, c, tester, sent, plan))

    def _delivered(self, j: int, c: int, tester: int, report: Report, plan: Plan, _: object) -> None:
        self._receive(j, c, tester, report, plan)

    def _receive(self, j: int, c: int, tester: int, report: Report, plan: Plan) -> None:
        view = self.views[j]
        if c in view.decided:
            return
        box = view.reports.setdefault(c, {})
        first = not box
        box[tester] = report
        view.plans[c] = plan
        testers = {p.node for t in range(len(plan.slots)) for p in plan.participants(t)}
        if testers <= box.keys():
            self._decide(j, c)
        elif first:
            due = self._round_end.get(c, self.sim.now) + self.config.report_timeout_s
            self.sim.timeout(max(0.0, due - self.sim.now)).callbacks.append(lambda _: self._decide(j, c))

    # -- verdicts -------------------------------------------------------------------------------
    def _decide(self, j: int, c: int) -> None:
        view = self.views[j]
        if c in view.decided:
            return
        view.decided.add(c)
        reports = view.reports.pop(c, {})
        view.plans.pop(c, None)
        tally: dict[tuple[str, int], list[int]] = {}
        for tester, report in reports.items():
            if tester in view.faulty:
                continue
            for task, x, ok in report:
                tally.setdefault((task, x), [0, 0])[0 if ok else 1] += 1
        verdict: dict[int, bool | None] = {}  # node -> every copy passed (None: a tie, no verdict)
        for (_, x), (passes, fails) in sorted(tally.items()):
            res: bool | None = True if passes > fails else False if fails > passes else None
            old = verdict.get(x, True)
            verdict[x] = False if False in (old, res) else None if None in (old, res) else True
        now = self.sim.now
        for x, passed in sorted(verdict.items()):
            if x == j or passed is None:
                continue
            if not passed and x not in view.faulty:
                view.faulty.add(x)
                view.streak[x] = 0
                self._declared(j, x, c, now)
            elif not passed:
                view.streak[x] = 0
            elif x in view.faulty:
                view.streak[x] = view.streak.get(x, 0) + 1
                if view.streak[x] >= self.config.readmit_rounds:
                    view.faulty.discard(x)
                    view.streak.pop(x, None)
                    self._readmitted(j, x, now)
        view.history.append((now, c, frozenset(view.faulty)))

    def _declared(self, j: int, x: int, c: int, now: float) -> None:
        self.sim.recorder.log("urpp-declare", f"urpp/node/{j}", -1, f"{c}:{x}")
        d = self._open.get(x)
        if d is None:
            start = self._round_start.get(c, now)
            onset = math.nan
            for ep in reversed(self.computer.nodes[x].episodes):
                if ep.overlaps(start, now):
                    onset = ep.start_s
                    break
            d = Detection(x, c, start, now, onset)
            self._open[x] = d
            self.detections.append(d)
            self.declared.add(x)
            self._schedule("declare", x, now)
        d.decided_by.setdefault(j, now)

    def _readmitted(self, j: int, x: int, now: float) -> None:
        self.sim.recorder.log("urpp-readmit", f"urpp/node/{j}", -1, str(x))
        d = self._open.pop(x, None)
        if d is not None:
            d.readmitted_s = now
            self.declared.discard(x)
            self._schedule("readmit", x, now)

    # -- reconfiguration --------------------------------------------------------------------------
    def _schedule(self, kind: str, x: int, decided: float) -> None:
        def apply(_: object) -> None:
            if kind == "declare":
                self._remap(x, decided)
            else:
                self._restore(x, decided)

        self.sim.timeout(self.config.reconfigure_s).callbacks.append(apply)

    def _record(self, action: str, x: int, t: int | None, v: int, spare: int | None, decided: float) -> None:
        task = self.computer.tasks[t].name if t is not None else ""
        self.reconfigurations.append(Reconfiguration(action, x, task, v, spare, decided, self.sim.now))
        info = f"{task}/{v}" + (f">{spare}" if spare is not None else "")
        self.sim.recorder.log(f"urpp-{action}", f"urpp/node/{x}", -1, info)

    def _remap(self, x: int, decided: float) -> None:
        plan = self.computer.plan
        slots = [list(s) for s in plan.slots]
        excluded = [set(e) for e in plan.excluded]
        shadows = [list(s) for s in plan.shadows]
        spares = [s for s in plan.spares if s != x]
        n = self.computer.config.versions
        for t, nodes in enumerate(slots):
            for v, node in enumerate(nodes):
                if node != x or v in excluded[t]:
                    continue
                free = [s for s in spares if s not in self.declared]
                if free:
                    spare = free[0]
                    spares.remove(spare)
                    slots[t][v] = spare
                    shadows[t].append((v, x))
                    self._record("remap", x, t, v, spare, decided)
                elif n - len(excluded[t]) - 1 >= self.config.min_versions:
                    excluded[t].add(v)
                    self._record("degrade", x, t, v, None, decided)
                else:
                    self._record("no-degrade", x, t, v, None, decided)
        self._set(slots, excluded, shadows, spares)

    def _restore(self, x: int, decided: float) -> None:
        plan = self.computer.plan
        slots = [list(s) for s in plan.slots]
        excluded = [set(e) for e in plan.excluded]
        shadows = [[(v, node) for v, node in s if node != x] for s in plan.shadows]
        spares = list(plan.spares)
        for t, nodes in enumerate(slots):
            for v, node in enumerate(nodes):
                if node == x and v in excluded[t]:
                    excluded[t].discard(v)
                    self._record("restore", x, t, v, None, decided)
        if not any(x in nodes for nodes in slots) and x not in spares:
            spares.append(x)
            self._record("release", x, None, -1, None, decided)
        self._set(slots, excluded, shadows, sorted(spares))

    def _set(
        self, slots: list[list[int]], excluded: list[set[int]], shadows: list[list[tuple[int, int]]], spares: list[int]
    ) -> None:
        plan = self.computer.plan
        self.computer.set_plan(
            Plan(
                tuple(tuple(s) for s in slots),
                tuple(frozenset(e) for e in excluded),
                tuple(tuple(s) for s in shadows),
                tuple(spares),
                plan.epoch,
            )
        )

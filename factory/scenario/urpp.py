"""The `[urpp]` table: a URPP as the robots' control computer, and its motion-controller adapter.

A scenario with ``[urpp]`` gets one :class:`factory.urpp.UrppComputer` (its
network, nodes, n-version task pipeline, and with ``diagnosis`` its distributed
diagnosis and reconfiguration); every robot or placer station with
``controller = "urpp"`` asks it for one control computation per motion
(:mod:`factory.cells.core.motion`), with the deadline ``deadline``:

* agreed and in time: the robot moves; agreed on a wrong value (the voters could
  not tell): the motion causes a placement defect;
* a missed deadline or no majority: the robot stops safely for its
  ``safe_stop_recovery`` and asks again.

The URPP's traffic stays inside its own network (it never enters the plant bus);
only its status reaches the cell controllers, through their local I/O: a cell
controller's status poll raises a ``urpp-node-declared`` alarm for every node the
URPP's diagnosis holds faulty (:meth:`UrppMotion.alarms`). With ``hosts`` the URPP
also replaces the hardware of fault-tolerant computers of the control system (the
MES, the supervisor): each runs on a replica group of URPP nodes
(:class:`factory.urpp.replicas.ReplicaGroup`) and crashes while the group has lost
its majority. It hands over its results as a table (:meth:`UrppMotion.table`, saved as
``urpp.parquet``): its control cycles, the messages in its network and the diagnosis's
detections and reconfigurations; :func:`factory.reports.urpp.urpp_kpis` computes the KPIs
(``urpp_*``) of summary.json from it.
"""

from __future__ import annotations

from typing import Any

import simpy
from pydantic import Field, model_validator

from ..cells.core.motion import MotionResult
from ..config import Name, PositiveSeconds, config_error
from ..faults.spec import FaultSpec
from ..sim.simulation import Simulation
from ..urpp.config import UrppConfig
from ..urpp.diagnosis import Diagnosis, DiagnosisConfig
from ..urpp.programs import CycleOutcome, UrppComputer
from ..urpp.replicas import node_fault_specs

__all__ = ["URPP_COLUMNS", "UrppMotion", "UrppScenarioConfig"]


class UrppScenarioConfig(UrppConfig):
    """The `[urpp]` table: a URPP computer (see *URPP computer*) as the robots' controller."""

    doc_title = "urpp"

    deadline: PositiveSeconds = Field(5e-3, description="Deadline of one motion's control computation, seconds.")
    diagnosis: DiagnosisConfig | None = Field(
        None, description="Distributed diagnosis and reconfiguration (none: faulty nodes are not found)."
    )
    hosts: list[Name] = Field(
        default_factory=list,
        description="Computers of the control system that run on the URPP instead of their own hardware: "
        "each on a group of `versions` URPP nodes (the `node` fault model, one repairer), down while "
        "fewer than a majority of them are up.",
    )

    @model_validator(mode="after")
    def _reports_fit(self) -> UrppScenarioConfig:
        header = self.network.header_bits
        if self.diagnosis is not None and self.diagnosis.report_bits < header:
            raise config_error(
                f"got {header} bits, longer than a message (diagnosis report_bits = {self.diagnosis.report_bits}) "
                "(expected a header no longer than every message)",
                sub="network.header_bits",
            )
        return self


#: Columns of the URPP's table (``urpp.parquet``): one row per record; docs/results.md and
#: :mod:`factory.reports.urpp`, which computes the ``urpp_*`` KPIs from it.
URPP_COLUMNS = ("record", "id", "node", "time_s", "latency_s", "outcome")


class UrppMotion:
    """The motion controller ``"urpp"``: one URPP control cycle per motion."""

    def __init__(self, sim: Simulation, config: UrppScenarioConfig) -> None:
        self.sim = sim
        self.config = config
        # the nodes' fault rates are scheduled by the fault framework (fault_specs), not by the nodes
        quiet = config.node.model_copy(update={"permanent_rate_per_s": 0.0, "transient_rate_per_s": 0.0})
        self.computer = UrppComputer(sim, config.model_copy(update={"node": quiet}))
        self.diagnosis = Diagnosis(self.computer, config.diagnosis) if config.diagnosis is not None else None
        self.outcomes: list[CycleOutcome] = []
        self._requests = 0

    def motion(self, station: str, server: int) -> simpy.Event:
        """One control computation for a motion of ``station``'s server ``server``."""
        done = self.sim.event()
        request = self._requests
        self._requests += 1
        cycle = self.computer.compute(request, self.config.deadline)

        def answer(ev: simpy.Event) -> None:
            out = ev.value
            assert isinstance(out, CycleOutcome)
            self.outcomes.append(out)
            ok = out.outcome in ("agreed-correct", "agreed-wrong")
            done.succeed(MotionResult(ok, out.outcome, out.latency_s, out.outcome == "agreed-wrong"))

        cycle.callbacks.append(answer)
        return done

    def fault_specs(self) -> list[FaultSpec]:
        """The recurring ``urpp-node`` faults of the computer's nodes (from ``node``'s rates)."""
        return node_fault_specs("urpp-nodes", "urpp/node/*", self.config.node)

    def alarms(self) -> list[tuple[str, str]]:
        """What the URPP reports to the cell controllers through their local I/O:
        ``("urpp-node-declared", node path)`` for every node its diagnosis holds faulty now."""
        if self.diagnosis is None:
            return []
        return [("urpp-node-declared", f"urpp/node/{j}") for j in sorted(self.diagnosis.declared)]

    def table(self) -> dict[str, list[Any]]:
        """The URPP's table (:data:`URPP_COLUMNS`, by column) at the end of the run: its control
        cycles, the messages of its network, and the diagnosis's detections (their latency as
        agreed by the end) and reconfigurations."""
        rows: list[tuple[str, int, int, float, float, str]] = [
            ("cycle", o.request_id, -1, o.started_s, o.latency_s, o.outcome) for o in self.outcomes
        ]
        for r in self.computer.network.records:
            status = "delivered" if r.delivered else "lost" if r.lost else "in-flight"
            rows.append(("message", r.id, r.src, r.sent_s, r.latency_s, status))
        diag = self.diagnosis
        if diag is not None:
            for d in diag.detections:
                verdict = "false-accusation" if d.false_accusation else "fault"
                rows.append(("detection", d.round, d.node, d.first_s, diag.detection_latency_s(d), verdict))
            for c in diag.reconfigurations:
                rows.append(("reconfiguration", c.version, c.node, c.decided_s, c.time_s, c.action))
        return {name: [row[i] for row in rows] for i, name in enumerate(URPP_COLUMNS)}

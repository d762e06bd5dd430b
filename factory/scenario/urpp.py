"""The `[urpp]` table: a URPP as the robots' control computer, and its motion-controller adapter.

A scenario with ``[urpp]`` gets one :class:`factory.urpp.UrppComputer` (its
network, nodes, n-version task pipeline, and with ``diagnosis`` its distributed
diagnosis and reconfiguration); every robot or placer station with
``controller = "urpp"`` asks it for one control computation per motion
(:mod:`factory.cells.motion`), with the deadline ``deadline``:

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
its majority. Its KPIs (``urpp_*``) go into summary.json: cycles by outcome,
diagnosis events, and the latency of the control cycles and of the messages in its
network.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import simpy
from pydantic import Field, model_validator

from ..cells.motion import MotionResult
from ..config import Name, PositiveSeconds, config_error
from ..faults.spec import FaultSpec
from ..sim.simulation import Simulation
from ..urpp.config import UrppConfig
from ..urpp.diagnosis import Diagnosis, DiagnosisConfig
from ..urpp.programs import CycleOutcome, UrppComputer
from ..urpp.replicas import node_fault_specs

__all__ = ["URPP_KPIS", "UrppMotion", "UrppScenarioConfig"]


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


#: The KPIs a run with a URPP reports.
URPP_KPIS = (
    "urpp_cycles",
    "urpp_agreed_correct",
    "urpp_agreed_wrong",
    "urpp_no_majority",
    "urpp_deadline_miss",
    "urpp_latency_p50_s",
    "urpp_latency_p99_s",
    "urpp_network_latency_p50_s",
    "urpp_network_latency_p99_s",
    "urpp_detections",
    "urpp_false_accusations",
    "urpp_reconfigurations",
    "urpp_detection_latency_mean_s",
    "urpp_reconfiguration_mean_s",
)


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

    def kpis(self, warmup_s: float) -> dict[str, Any]:
        """The ``urpp_*`` KPIs over the cycles started in the window."""
        outs = [o for o in self.outcomes if o.started_s >= warmup_s]
        lat = np.array([o.latency_s for o in outs if math.isfinite(o.latency_s)], dtype=float)
        count = {k: sum(o.outcome == k for o in outs) for k in ("agreed-correct", "agreed-wrong")}
        count |= {k: sum(o.outcome == k for o in outs) for k in ("no-majority", "deadline-miss")}
        diag = self.diagnosis
        net = np.array(
            [r.latency_s for r in self.computer.network.records if r.sent_s >= warmup_s and r.delivered],
            dtype=float,
        )
        return {
            "urpp_cycles": len(outs),
            "urpp_agreed_correct": count["agreed-correct"],
            "urpp_agreed_wrong": count["agreed-wrong"],
            "urpp_no_majority": count["no-majority"],
            "urpp_deadline_miss": count["deadline-miss"],
            "urpp_latency_p50_s": float(np.percentile(lat, 50)) if len(lat) else math.nan,
            "urpp_latency_p99_s": float(np.percentile(lat, 99)) if len(lat) else math.nan,
            "urpp_network_latency_p50_s": float(np.percentile(net, 50)) if len(net) else math.nan,
            "urpp_network_latency_p99_s": float(np.percentile(net, 99)) if len(net) else math.nan,
            "urpp_detections": len(diag.detections) if diag is not None else 0,
            "urpp_false_accusations": diag.false_accusations if diag is not None else 0,
            "urpp_reconfigurations": len(diag.reconfigurations) if diag is not None else 0,
            "urpp_detection_latency_mean_s": _mean(
                [diag.detection_latency_s(d) for d in diag.detections] if diag is not None else []
            ),
            "urpp_reconfiguration_mean_s": _mean([r.time_s for r in diag.reconfigurations] if diag is not None else []),
        }


def _mean(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan

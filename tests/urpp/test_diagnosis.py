"""Distributed diagnosis and reconfiguration (design faults off unless said): the true diagnosis
at every fault-free node after one round, readmission, remapping to spares, degradation."""

from __future__ import annotations

import math

import pytest

from factory.sim.simulation import Simulation
from factory.urpp.diagnosis import Diagnosis, DiagnosisConfig
from factory.urpp.programs import UrppComputer, UrppConfig

PERIOD, DEADLINE = 5e-3, 4e-3


def build(cfg: UrppConfig, dcfg: DiagnosisConfig | None = None, seed: int = 1):
    sim = Simulation(seed=seed)
    urpp = UrppComputer(sim, cfg)
    return sim, urpp, Diagnosis(urpp, dcfg)


def fault_at(sim: Simulation, urpp: UrppComputer, t: float, node: int, kind: str, duration: float, **kw) -> None:
    sim.timeout(t).callbacks.append(lambda _: urpp.nodes[node].start_fault(kind, duration, **kw))


def fault_free(urpp: UrppComputer, start: float, end: float) -> list[int]:
    return [j for j, n in urpp.nodes.items() if not n.faulty_during(start, end)]


@pytest.mark.parametrize(
    ("n", "ports", "faulty", "effect"),
    [
        (3, 16, (0, 4, 8, 9), "wrong-value"),  # one per group: floor((3 - 1) / 2) = 1
        (3, 16, (1, 5), "omission"),
        (5, 32, (0, 3, 5, 9, 12, 14), "wrong-value"),  # two per group in three groups, liars among testers
    ],
)
def test_true_diagnosis_after_one_round(n: int, ports: int, faulty: tuple[int, ...], effect: str) -> None:
    cfg = UrppConfig(n_ports=ports, versions=n, spares=2, vote_timeout_s=1e-3)
    dcfg = DiagnosisConfig(report_timeout_s=1e-3)
    sim, urpp, diag = build(cfg, dcfg)
    for x in faulty:  # before the first round starts
        urpp.nodes[x].start_fault("permanent", math.inf, effect=effect)
    urpp.compute(0, DEADLINE)
    sim.run(until=DEADLINE + dcfg.report_timeout_s + 1e-6)  # one testing round plus dissemination, no more
    judges = fault_free(urpp, 0.0, sim.now)
    assert len(judges) == ports - 1 - len(faulty)
    for j in judges:
        assert diag.view(j) == frozenset(faulty), j
        assert diag.views[j].history[-1][1] == 0  # decided in round 0
    assert diag.false_accusations == 0 and sorted(d.node for d in diag.detections) == sorted(faulty)
    # the round ends with the first task's vote on the last task; its reports need a few microseconds;
    # a silent tester's report is waited for until the deadline plus the report timeout
    bound = urpp.outcomes[0].latency_s + 1e-4 if effect == "wrong-value" else DEADLINE + dcfg.report_timeout_s
    for d in diag.detections:
        assert 0.0 < diag.detection_latency_s(d) <= bound


def test_transient_fault_is_readmitted_and_spares_take_over() -> None:
    cfg = UrppConfig(spares=2)
    dcfg = DiagnosisConfig(readmit_rounds=2, reconfigure_s=5e-4)
    sim, urpp, diag = build(cfg, dcfg)
    fault_at(sim, urpp, 0.5 * PERIOD, 4, "transient", 2.4 * PERIOD)  # trajectory-planning v1, rounds 1 and 2
    fault_at(sim, urpp, 0.5 * PERIOD, 0, "permanent", math.inf)  # inverse-kinematics v0
    urpp.run_periodic(PERIOD, 12, DEADLINE)
    sim.run(until=13 * PERIOD)
    assert all(o.outcome == "agreed-correct" for o in urpp.outcomes)
    det = {d.node: d for d in diag.detections}
    assert sorted(det) == [0, 4] and diag.false_accusations == 0
    for d in det.values():  # declared at the end of round 1 by every fault-free node
        assert d.round == 1 and d.onset_s == 0.5 * PERIOD
        lat = diag.detection_latency_s(d)
        assert PERIOD - d.onset_s < lat < PERIOD - d.onset_s + urpp.outcomes[1].latency_s + 1e-4
    # node 4: faulty in rounds 1 and 2, passes its shadow tests in rounds 3 and 4: readmitted, a spare again
    assert 4 * PERIOD < det[4].readmitted_s < 4 * PERIOD + urpp.outcomes[4].latency_s + 1e-4
    assert math.isnan(det[0].readmitted_s)
    remaps = [r for r in diag.reconfigurations if r.action == "remap"]
    assert sorted((r.node, r.task, r.version) for r in remaps) == [
        (0, "inverse-kinematics", 0),
        (4, "trajectory-planning", 1),
    ]
    assert sorted(r.spare for r in remaps) == [12, 13]  # the spares (lowest free nodes) took over
    for r in remaps:
        assert r.time_s == pytest.approx(dcfg.reconfigure_s)
        assert diag.first_use_s(r) == pytest.approx(2 * PERIOD)
    plan = urpp.plan
    assert 0 not in plan.slots[0] and 4 in plan.spares and plan.shadows[0] == ((0, 0),)
    for j in fault_free(urpp, 0.0, sim.now):
        assert diag.view(j) == {0}


def test_without_spares_the_group_degrades() -> None:
    cfg = UrppConfig(spares=0)
    sim, urpp, diag = build(cfg, DiagnosisConfig(min_versions=2))
    fault_at(sim, urpp, 0.5 * PERIOD, 7, "permanent", math.inf)  # dynamics v1
    fault_at(sim, urpp, 4.5 * PERIOD, 6, "permanent", math.inf)  # dynamics v0, after degradation
    urpp.run_periodic(PERIOD, 8, DEADLINE)
    sim.run(until=9 * PERIOD)
    outcomes = [o.outcome for o in urpp.outcomes]
    # TMR masks the first fault, the duplex of the survivors agrees, the second fault leaves a disagreeing duplex
    assert outcomes[:5] == ["agreed-correct"] * 5 and outcomes[5:] == ["no-majority"] * 3
    actions = [(r.action, r.node, r.task, r.version) for r in diag.reconfigurations]
    assert actions == [("degrade", 7, "dynamics", 1)]  # a disagreeing duplex blames no one: 6 stays
    assert urpp.plan.excluded[2] == {1} and [p.node for p in urpp.plan.voted(2)] == [6, 8]
    assert diag.false_accusations == 0 and [d.node for d in diag.detections] == [7]
    # a floor of three versions: TMR does not degrade, the faulty version stays in the (masking) vote
    sim, urpp, diag = build(cfg, DiagnosisConfig(min_versions=3))
    fault_at(sim, urpp, 0.5 * PERIOD, 7, "permanent", math.inf)
    urpp.run_periodic(PERIOD, 4, DEADLINE)
    sim.run(until=5 * PERIOD)
    assert [(r.action, r.node) for r in diag.reconfigurations] == [("no-degrade", 7)]
    assert all(o.outcome == "agreed-correct" for o in urpp.outcomes) and not urpp.plan.excluded[2]


def test_false_accusations_only_with_design_faults() -> None:
    base = dict(node={"transient_rate_per_s": 5.0, "transient_mean_s": 4e-3}, spares=3)
    sim, urpp, diag = build(UrppConfig(**base), seed=4)
    urpp.run_periodic(PERIOD, 40, DEADLINE)
    sim.run(until=41 * PERIOD)
    assert diag.detections and diag.false_accusations == 0
    assert all(o.outcome == "agreed-correct" for o in urpp.outcomes)
    sim, urpp, diag = build(UrppConfig(**base, design_fault_probability=0.05), seed=4)
    urpp.run_periodic(PERIOD, 40, DEADLINE)
    sim.run(until=41 * PERIOD)
    assert diag.false_accusations > 0  # a version's design fault is blamed on its node
    falsely = [d for d in diag.detections if d.false_accusation]
    assert any(not math.isnan(d.readmitted_s) for d in falsely)  # and the node comes back


def test_diagnosis_is_deterministic() -> None:
    def once() -> list:
        cfg = UrppConfig(node={"transient_rate_per_s": 5.0, "transient_mean_s": 4e-3}, design_fault_probability=0.02)
        sim, urpp, diag = build(cfg, seed=8)
        urpp.run_periodic(PERIOD, 20, DEADLINE)
        sim.run(until=21 * PERIOD)
        return [(d.node, d.round, d.first_s) for d in diag.detections] + [sim.recorder.digest()]

    assert once() == once()

"""n-version programs on the URPP: config validation, the zero-fault critical path, deadlines,
Monte Carlo reliability against NMR and Eckhardt–Lee, injected faults and determinism."""

from __future__ import annotations

import math
from collections import Counter

import pytest
from pydantic import ValidationError
from scipy import stats

from factory.faults.registry import FAULT_KINDS, FaultContext
from factory.reports.campaign import clopper_pearson
from factory.sim.simulation import Simulation
from factory.urpp.nodes import UrppDesignFaultParams, UrppNodeFaultParams
from factory.urpp.programs import (
    ROBOT_PIPELINE,
    TaskSpec,
    UrppComputer,
    UrppConfig,
    coincident_failure_probability,
)
from factory.urpp.reliability import nmr_reliability
from factory.urpp.switching import SwitchingConfig, zero_load_latency_s

ONE_TASK = [TaskSpec(name="arm-control", service_s=1e-4, result_bits=64)]


def run(cfg: UrppConfig, cycles: int, seed: int = 1, period_s: float = 5e-3, deadline_s: float = 4e-3):
    sim = Simulation(seed=seed)
    urpp = UrppComputer(sim, cfg)
    urpp.run_periodic(period_s, cycles, deadline_s)
    sim.run(until=cycles * period_s + 0.1)
    assert len(urpp.outcomes) == cycles
    return sim, urpp


# -- config -----------------------------------------------------------------------------------


def test_two_versions_of_a_task_on_one_node_is_refused_naming_the_field() -> None:
    mapping = {t.name: [3 * i, 3 * i + 1, 3 * i + 2] for i, t in enumerate(ROBOT_PIPELINE)}
    mapping["dynamics"] = [6, 7, 6]
    with pytest.raises(ValidationError) as err:
        UrppConfig(mapping=mapping)
    text = str(err.value)
    assert "mapping.dynamics" in text or "dynamics" in str(err.value.errors()[0]["ctx"])
    assert "node 6 runs two versions (0 and 2) of task 'dynamics'" in text


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"n_ports": 12}, "power of 2"),
        ({"versions": 4}, "odd"),
        ({"spares": 9}, "spares"),
        ({"voter": "median"}, "tolerance"),
        ({"voter": "coin"}, "unknown voter"),
        ({"mapping": {"dynamics": [0, 1, 2]}}, "has no nodes"),
    ],
)
def test_bad_configs(kwargs: dict, needle: str) -> None:
    with pytest.raises(ValidationError, match=needle):
        UrppConfig(**kwargs)


def test_default_mapping_and_spares() -> None:
    cfg = UrppConfig()
    assert cfg.node_map() == ((0, 1, 2), (3, 4, 5), (6, 7, 8), (9, 10, 11))
    assert cfg.spare_nodes() == (12, 13) and cfg.station == 15


# -- timing -------------------------------------------------------------------------------------


def test_zero_fault_latency_is_the_critical_path() -> None:
    # fast links and deep buffers: the queueing of the n x n result messages is below a nanosecond each
    net = SwitchingConfig(header_bits=32, bandwidth_bps=1e12, route_delay_s=1e-6, buffer_messages=64)
    cfg = UrppConfig(network=net, request_bits=96, vote_timeout_s=1e-2)
    _, urpp = run(cfg, 3, deadline_s=0.01)
    switches = int(math.log2(cfg.n_ports)) + 1
    expected = zero_load_latency_s(net, cfg.request_bits, switches)
    for task in cfg.tasks:  # each task's service, then its results' hop (the last to the station)
        expected += task.service_s + zero_load_latency_s(net, task.result_bits, switches)
    for o in urpp.outcomes:
        assert o.outcome == "agreed-correct" and o.value == urpp.expected_value(o.request_id)
        assert o.latency_s == pytest.approx(expected, abs=2e-8)  # network part: 25 us; queueing: a few ns
    # without the network part it would be 1 ms flat: the hops are really there
    assert expected - sum(t.service_s for t in cfg.tasks) > 2e-5


def test_deadline_miss() -> None:
    cfg = UrppConfig()
    sim = Simulation(seed=2)
    urpp = UrppComputer(sim, cfg)
    late = urpp.compute(1, deadline_s=5e-4)  # the services alone take 1 ms
    sim.run(until=0.1)
    assert late.value.outcome == "deadline-miss" and late.value.voted_outcome == "agreed-correct"
    assert late.value.latency_s > 5e-4
    ok = urpp.compute(2, deadline_s=2e-3)
    sim.run(until=0.2)
    assert ok.value.outcome == "agreed-correct" and ok.value.latency_s < 2e-3


def test_omission_node_costs_a_vote_timeout() -> None:
    cfg = UrppConfig(vote_timeout_s=3e-3)
    sim = Simulation(seed=2)
    urpp = UrppComputer(sim, cfg)
    urpp.nodes[4].start_fault("permanent", math.inf, effect="omission")
    done = urpp.compute(1, deadline_s=3e-3)
    sim.run(until=0.1)
    assert done.value.voted_outcome == "agreed-correct" and done.value.outcome == "deadline-miss"
    assert done.value.latency_s > 3e-3


# -- reliability ---------------------------------------------------------------------------------


def failures(urpp: UrppComputer) -> int:
    return sum(1 for o in urpp.outcomes if o.outcome != "agreed-correct")


@pytest.mark.parametrize(("n", "cycles"), [(3, 1500), (5, 1500)])
def test_independent_version_faults_match_nmr(n: int, cycles: int) -> None:
    q = 0.2
    cfg = UrppConfig(n_ports=8, versions=n, spares=0, tasks=ONE_TASK, design_fault_probability=q)
    _, urpp = run(cfg, cycles, seed=11, period_s=1e-3, deadline_s=1e-3)
    k = failures(urpp)
    lo, hi = clopper_pearson(k, cycles, 0.99)
    p = 1.0 - nmr_reliability(n, r=1.0 - q)
    assert lo <= p <= hi, (k, cycles, p)
    assert coincident_failure_probability(n, q) == pytest.approx(p, rel=1e-12)
    # a simplex (or a wrong majority rule) would be far off
    assert not lo <= q <= hi and not lo <= 1.0 - nmr_reliability(n, n // 2, 1.0 - q) <= hi
    # without design faults nothing fails
    assert all(o.outcome != "agreed-wrong" for o in urpp.outcomes)  # distinct wrong values never agree


def test_pipeline_fails_if_any_task_vote_fails() -> None:
    q, cycles = 0.1, 300
    cfg = UrppConfig(design_fault_probability=q, spares=0)
    _, urpp = run(cfg, cycles, seed=5, period_s=2e-3, deadline_s=2e-3)
    lo, hi = clopper_pearson(failures(urpp), cycles, 0.99)
    assert lo <= 1.0 - nmr_reliability(3, r=1.0 - q) ** len(cfg.tasks) <= hi


def test_correlated_faults_eckhardt_lee() -> None:
    q, c, cycles = 0.1, 1.0, 1500
    cfg = UrppConfig(
        n_ports=8,
        spares=0,
        tasks=ONE_TASK,
        design_fault_probability=q,
        difficulty="beta",
        difficulty_concentration=c,
        shared_wrong_value=0.5,
    )
    _, urpp = run(cfg, cycles, seed=12, period_s=1e-3, deadline_s=1e-3)
    counts = Counter(o.outcome for o in urpp.outcomes)
    k = cycles - counts["agreed-correct"]
    lo, hi = clopper_pearson(k, cycles, 0.99)
    independent = 1.0 - nmr_reliability(3, r=1.0 - q)
    el = float(stats.betabinom(3, q * c, (1 - q) * c).sf(1))  # P(K >= 2), theta ~ Beta(q c, (1 - q) c)
    assert el == pytest.approx(coincident_failure_probability(3, q, "beta", c), rel=1e-9)
    assert el > 3 * independent  # E[theta^2] = 0.055 against q^2 = 0.01
    assert lo > independent and lo <= el <= hi, (k, el, independent)
    # the failing versions share their wrong value on half the inputs: a wrong majority
    lo_w, hi_w = clopper_pearson(counts["agreed-wrong"], cycles, 0.99)
    assert lo_w <= 0.5 * el <= hi_w and counts["agreed-wrong"] > 0


# -- faults, determinism ----------------------------------------------------------------------------


def test_injected_design_and_node_faults_are_masked() -> None:
    sim = Simulation(seed=3)
    urpp = UrppComputer(sim, UrppConfig())
    ctx = FaultContext(sim)
    design = FAULT_KINDS["urpp-design"]
    node = FAULT_KINDS["urpp-node"]
    version = sim.entities["urpp/version/dynamics/1"]
    assert design.accepts(version) and not design.accepts(urpp.nodes[0]) and node.accepts(urpp.nodes[0])
    design.inject(ctx, version, 1.0, UrppDesignFaultParams(probability=1.0))
    node.inject(ctx, sim.entities["urpp/node/0"], 0.05, UrppNodeFaultParams(persistence="permanent"))
    urpp.run_periodic(5e-3, 5, 4e-3)
    dissent = []
    urpp.vote_listeners.append(lambda r: dissent.append((r.tested_task, r.result.dissenters)))
    sim.run(until=0.1)
    assert [o.outcome for o in urpp.outcomes] == ["agreed-correct"] * 5
    assert ("dynamics", (1,)) in dissent and ("inverse-kinematics", (0,)) in dissent
    assert not urpp.nodes[0].faulty and urpp.nodes[0].episodes[0].end_s == pytest.approx(0.05)
    # two faulty versions of one task out of three: no majority (their wrong values differ)
    design.inject(ctx, sim.entities["urpp/version/dynamics/2"], 1.0, UrppDesignFaultParams())
    design.inject(ctx, version, 1.0, UrppDesignFaultParams())
    done = urpp.compute(99, 4e-3)
    sim.run(until=0.2)
    assert done.value.outcome == "no-majority"


def test_deterministic_with_named_streams() -> None:
    cfg = UrppConfig(
        design_fault_probability=0.1,
        difficulty="beta",
        node={"transient_rate_per_s": 20.0, "transient_mean_s": 2e-3},
    )
    a_sim, a = run(cfg, 40, seed=9)
    b_sim, b = run(cfg, 40, seed=9)
    _, c = run(cfg, 40, seed=10)
    key = [(o.outcome, o.latency_s, o.value) for o in a.outcomes]
    assert key == [(o.outcome, o.latency_s, o.value) for o in b.outcomes]
    assert a_sim.recorder.digest() == b_sim.recorder.digest()
    assert key != [(o.outcome, o.latency_s, o.value) for o in c.outcomes]
    names = a_sim.streams.names()
    assert "urpp/node/0/faults" in names and "urpp/version/dynamics/2/design" in names

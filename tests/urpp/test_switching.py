"""The URPP switch network: zero-load latency formulas, cut-through share against load,
dual-path saturation, survival of internal faults, backpressure, wormhole, fault kinds."""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Generator

import networkx as nx
import pytest
import simpy

from factory.config import Config
from factory.faults import registry
from factory.faults.registry import FaultContext, NoParams
from factory.sim.simulation import Simulation
from factory.urpp import (
    URPP_TARGET_CLASS,
    LinkElement,
    MessageRecord,
    SwitchElement,
    SwitchingConfig,
    SwitchNetwork,
    UrppLinkFault,
    UrppSwitchFault,
    offered_load_sweep,
    register_urpp_fault_kinds,
    run_uniform_traffic,
    zero_load_latency_s,
)
from factory.urpp.topology import build_esdn, internal_links, internal_switches, link_name, node_name

CFG = dict(header_bits=40, bandwidth_bps=2.0e8, route_delay_s=1.5e-7, buffer_messages=2)


class CountingNetwork(SwitchNetwork):
    """Counts what the receiving processors are handed, by message id."""

    def __init__(self, sim: Simulation, G: nx.DiGraph, config: SwitchingConfig) -> None:
        super().__init__(sim, G, config)
        self.handed: Counter[int] = Counter()

    def on_delivery(self, record: MessageRecord) -> None:
        self.handed[record.id] += 1


# -- zero-load latency -------------------------------------------------------------------


@pytest.mark.parametrize("n", [8, 16])
@pytest.mark.parametrize("length_bits", [40, 41, 333, 1024, 12000])
@pytest.mark.parametrize("switching", ["vct", "saf"])
def test_one_message_matches_the_zero_load_formula(n: int, length_bits: int, switching: str) -> None:
    cfg = SwitchingConfig(switching=switching, **CFG)  # type: ignore[arg-type]
    H, B, tr = cfg.header_bits, cfg.bandwidth_bps, cfg.route_delay_s
    for src, dst in [(0, n - 1), (n - 1, 0), (3, 3), (5, 2)]:
        sim = Simulation(seed=1)
        net = SwitchNetwork(sim, build_esdn(n), cfg)
        sim.run(until=1e-3)  # start at a time that is not 0
        t0 = sim.now
        done = net.send(src, dst, length_bits)
        sim.run(until=1.0)
        rec = done.value
        switches = int(math.log2(n)) + 1  # one per stage, extra stage included
        links = switches + 1  # the processor links count
        if switching == "vct":
            expected = switches * tr + links * H / B + (length_bits - H) / B
        else:
            expected = switches * tr + links * length_bits / B
        assert rec.delivered_s - t0 == pytest.approx(expected, rel=1e-9, abs=0)
        assert rec.latency_s == pytest.approx(zero_load_latency_s(cfg, length_bits, switches), rel=1e-9, abs=0)
        assert rec.duplicates == 1 and rec.copies == 2 and rec.dropped == 0
        assert rec.injected_s == t0
        # uncontended: every hop cut through under VCT, none under SAF
        assert rec.hops_cut_through == (switches if switching == "vct" else 0)
        assert rec.hops_cut_through + rec.hops_buffered == switches


def test_wormhole_zero_load_and_single_path_only() -> None:
    cfg = SwitchingConfig(switching="wormhole", **CFG)  # type: ignore[arg-type]
    sim = Simulation(seed=1)
    net = SwitchNetwork(sim, build_esdn(16), cfg)
    with pytest.raises(ValueError, match="single-path"):
        net.send(1, 2, 1000)
    done = net.send(1, 2, 1000, multicast=False)
    sim.run(until=1.0)
    H, B, tr = cfg.header_bits, cfg.bandwidth_bps, cfg.route_delay_s
    assert done.value.latency_s == pytest.approx(5 * tr + 6 * H / B + (1000 - H) / B, rel=1e-9, abs=0)
    assert done.value.duplicates == 0 and done.value.copies == 1


def test_wormhole_hot_spot_delivers_everything() -> None:
    cfg = SwitchingConfig(switching="wormhole", **CFG)  # type: ignore[arg-type]
    sim = Simulation(seed=2)
    net = CountingNetwork(sim, build_esdn(8), cfg)
    for src in range(8):
        for _ in range(5):
            net.send(src, 0 if src else 1, 800, multicast=False)
    sim.run(until=1.0)
    assert net.stats.delivered == 40 and net.stats.lost == 0
    assert set(net.handed.values()) == {1}
    assert net.stats.cut_through_fraction < 1.0  # the hot spot made worms wait


def test_single_path_alternates_and_send_checks_its_arguments() -> None:
    sim = Simulation(seed=1)
    net = SwitchNetwork(sim, build_esdn(8), SwitchingConfig())
    a, b = net.send(2, 6, 64, multicast=False), net.send(2, 6, 64, multicast=False)
    sim.run(until=1.0)
    assert {a.value.tag, b.value.tag} == {r.tag for r in net.routes(2, 6)}
    for bad in [
        dict(src=8, dst=0, length_bits=64),
        dict(src=0, dst=1, length_bits=31),
        dict(src=0, dst=1, length_bits=64.0),
    ]:
        with pytest.raises(ValueError):
            net.send(**bad)  # type: ignore[arg-type]


def test_config_is_typed_and_refuses_unknown_values() -> None:
    assert SwitchingConfig().switching == "vct"
    assert SwitchingConfig(route_delay_s="1ms").route_delay_s == pytest.approx(1e-3)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        SwitchingConfig(switching="circuit")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        SwitchingConfig(buffer_messages=0)
    with pytest.raises(ValueError):
        SwitchingConfig.model_validate({"bandwidth": 1e6})


# -- load ----------------------------------------------------------------------------------


def test_cut_through_share_falls_as_load_rises() -> None:
    loads = [0.05, 0.15, 0.3, 0.45]
    rows = offered_load_sweep(16, loads, multicast=False, duration_slots=300, warmup_slots=60, seed=11)
    fractions = [r.cut_through_fraction for r in rows]
    assert all(a > b for a, b in itertools.pairwise(fractions)), fractions
    assert fractions[0] > 0.9 and fractions[-1] < 0.8
    latencies = [r.network_latency_mean_s for r in rows]
    assert latencies == sorted(latencies)  # and cut-through degrades towards store-and-forward
    mc = offered_load_sweep(16, [0.05, 0.15, 0.25], duration_slots=300, warmup_slots=60, seed=11)
    assert mc[0].cut_through_fraction > mc[1].cut_through_fraction > mc[2].cut_through_fraction
    for r in rows + mc:  # below saturation: accepted = offered (within noise)
        assert r.accepted_throughput == pytest.approx(r.offered_load, rel=0.15)
        assert r.lost == 0


def test_dual_path_multicast_saturates_at_half_the_single_path_throughput() -> None:
    # offered load 1.0 is past both saturation points: the accepted throughput is the saturation
    single, dual = [], []
    for seed in (1, 2):
        kw = dict(duration_slots=800.0, warmup_slots=200.0, seed=seed)
        single += offered_load_sweep(16, [1.0], multicast=False, **kw)  # type: ignore[arg-type]
        dual += offered_load_sweep(16, [1.0], multicast=True, **kw)  # type: ignore[arg-type]
    assert all(r.backlog > 100 for r in single + dual)  # both saturated: the send queues grow
    sat_single = sum(r.accepted_throughput for r in single) / 2
    sat_dual = sum(r.accepted_throughput for r in dual) / 2
    assert 0.5 < sat_single < 1.0
    assert sat_dual == pytest.approx(0.5 * sat_single, rel=0.10)
    assert all(r.duplicates > 0 for r in dual) and all(r.duplicates == 0 for r in single)


# -- faults ----------------------------------------------------------------------------------


def _faulty_run(fail: str, name_of: str) -> CountingNetwork:
    cfg = SwitchingConfig(**CFG)  # type: ignore[arg-type]
    t_msg = 1024 / cfg.bandwidth_bps
    sim = Simulation(seed=9)
    G = build_esdn(16)
    net = CountingNetwork(sim, G, cfg)
    rng = sim.stream("test/urpp/traffic")
    dropped_at_fault: list[int] = []

    def traffic() -> Generator[simpy.Event, None, None]:
        for _ in range(1500):
            yield sim.timeout(float(rng.exponential(t_msg / (16 * 0.35))))
            src, dst = (int(x) for x in rng.integers(16, size=2))
            net.send(src, dst, 1024)

    def fault() -> Generator[simpy.Event, None, None]:
        yield sim.timeout(40 * t_msg)
        for _ in range(6):  # fail one element at a time, while messages are in flight
            dropped_at_fault.append(getattr(net, f"fail_{fail}")(name_of))
            yield sim.timeout(15 * t_msg)
            getattr(net, f"repair_{fail}")(name_of)
            yield sim.timeout(5 * t_msg)

    sim.process(traffic())
    sim.process(fault())
    sim.run(until=1.0)
    assert sum(dropped_at_fault) > 0, "the faults must hit messages in flight"
    assert net.stats.copies_dropped >= sum(dropped_at_fault)
    return net


@pytest.mark.parametrize("kind", ["switch", "link"])
def test_internal_fault_with_messages_in_flight_loses_nothing(kind: str) -> None:
    G = build_esdn(16)
    name = node_name(internal_switches(G)[5]) if kind == "switch" else link_name(*internal_links(G)[7])
    net = _faulty_run(kind, name)
    st = net.stats
    assert st.sent == 1500 and st.delivered == 1500 and st.lost == 0
    assert net.handed == Counter({i: 1 for i in range(1500)})  # exactly once
    for rec in net.records:
        assert rec.delivered and rec.duplicates + rec.dropped == rec.copies - 1 == 1
    assert st.duplicates + st.copies_dropped == st.sent  # every second copy: duplicate or dropped
    survivors = [r for r in net.records if r.dropped]
    assert survivors and len({r.tag[0] for r in survivors}) == 1  # the other path stood in
    assert [e[1] for e in net.sim.recorder.events() if e[2] == name] == ["urpp-fail", "urpp-repair"] * 6
    # nothing the dropped copies held is left behind: every link idle, every buffer empty
    assert all(not link.busy and link.free_slots == link.capacity for link in net.links.values())
    assert all(link.waiting == 0 for link in net.links.values())


def test_a_first_stage_switch_fault_is_a_processor_fault() -> None:
    sim = Simulation(seed=1)
    G = build_esdn(8)
    net = SwitchNetwork(sim, G, SwitchingConfig())
    first = node_name(("sw", 0, 1))
    net.fail_switch(first)
    cut_off = [p for p in range(8) if next(iter(G.successors(("src", p)))) == ("sw", 0, 1)]
    lost = net.send(cut_off[0], 3, 256)
    ok = net.send(next(p for p in range(8) if p not in cut_off), 3, 256)
    sim.run(until=1.0)
    assert not lost.triggered and net.records[0].lost and ok.triggered
    assert net.stats.lost == 1
    assert any(e[1] == "urpp-lost" for e in sim.recorder.events())
    with pytest.raises(ValueError, match="no URPP switch"):
        net.fail_switch("urpp/sw/9-9")
    net.repair_switch(first)
    with pytest.raises(ValueError, match="not failed"):
        net.repair_switch(first)


def test_fault_kinds_fail_and_repair_their_target(monkeypatch: pytest.MonkeyPatch) -> None:
    sim = Simulation(seed=1)
    net = SwitchNetwork(sim, build_esdn(8), SwitchingConfig())
    sw, link = sim.entities["urpp/sw/1-2"], sim.entities["urpp/link/sw1.2-sw2.0"]
    assert isinstance(sw, SwitchElement) and isinstance(link, LinkElement)
    sk, lk = UrppSwitchFault(), UrppLinkFault()
    assert sk.accepts(sw) and not sk.accepts(link) and lk.accepts(link) and not lk.accepts(sw)
    params: Config = NoParams()
    inj = sk.inject(FaultContext(sim), sw, 2.0, params)
    inj2 = lk.inject(FaultContext(sim), link, 3.0, params)
    assert inj.affected == ("urpp/sw/1-2",) and sw.failed and link.failed
    sim.run(until=2.5)
    assert inj.done.triggered and not sw.failed and link.failed
    sim.run(until=4.0)
    assert inj2.done.triggered and not link.failed
    assert net.stats.copies_dropped == 0
    # registered with the fault framework under the urpp target class, and scheduled by it
    assert registry.TARGET_CLASSES[URPP_TARGET_CLASS[0]] == URPP_TARGET_CLASS[1]
    assert register_urpp_fault_kinds() == ("urpp-switch", "urpp-link")
    assert isinstance(registry.FAULT_KINDS["urpp-switch"], UrppSwitchFault)


def test_the_fault_framework_schedules_urpp_faults_by_glob() -> None:
    from factory.faults import FaultInjector, FaultSpec

    sim = Simulation(seed=1)
    net = SwitchNetwork(sim, build_esdn(8), SwitchingConfig())
    spec = FaultSpec.model_validate({"kind": "urpp-switch", "target": "urpp/sw/2-*", "at": 1.0, "duration": 2.0})
    FaultInjector(sim, [spec]).start()
    sim.run(until=1.5)
    stage2 = [sim.entities[f"urpp/sw/2-{i}"] for i in range(4)]
    assert all(sw.failed for sw in stage2) and not sim.entities["urpp/sw/1-0"].failed
    sim.run(until=3.5)
    assert not any(sw.failed for sw in stage2)
    assert net.stats.copies_dropped == 0


# -- backpressure ------------------------------------------------------------------------------


@pytest.mark.parametrize("switching", ["vct", "saf"])
def test_backpressure_with_one_message_buffers_and_a_hot_spot(switching: str) -> None:
    cfg = SwitchingConfig(switching=switching, header_bits=32, bandwidth_bps=1e8, buffer_messages=1)  # type: ignore[arg-type]
    t_msg = 512 / cfg.bandwidth_bps
    sim = Simulation(seed=4)
    net = CountingNetwork(sim, build_esdn(16), cfg)
    rng = sim.stream("test/urpp/hotspot")

    def sender(p: int) -> Generator[simpy.Event, None, None]:
        for _ in range(40):
            yield sim.timeout(float(rng.exponential(t_msg / 0.6)))
            dst = 7 if rng.random() < 0.5 else int(rng.integers(16))
            net.send(p, dst, 512)

    for p in range(16):
        sim.process(sender(p))
    sim.run(until=1.0)
    st = net.stats
    assert st.sent == 640 and st.delivered == 640 and st.copies_dropped == 0 and st.lost == 0
    assert st.duplicates == 640
    assert set(net.handed.values()) == {1}
    high = net.buffer_high_water()
    assert max(high.values()) == 1  # the bound holds and the buffers were used
    assert sum(1 for v in high.values() if v == 1) > len(high) // 2
    assert max(net.send_queue_high_water().values()) > 3  # the hot spot held the senders back
    assert st.hops_buffered > 0
    assert net.in_flight() == 0
    assert all(not link.busy and link.free_slots == link.capacity for link in net.links.values())


def test_uniform_traffic_is_deterministic() -> None:
    a = run_uniform_traffic(8, 0.3, duration_slots=80, warmup_slots=20, seed=3)[1]
    b = run_uniform_traffic(8, 0.3, duration_slots=80, warmup_slots=20, seed=3)[1]
    assert [(r.delivered_s, r.tag) for r in a.records] == [(r.delivered_s, r.tag) for r in b.records]

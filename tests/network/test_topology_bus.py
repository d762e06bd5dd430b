"""The plant network and the bus: exact latency, contention, cut links, admission order."""

from __future__ import annotations

import math

import pytest

from factory.network import (
    HEADER_BYTES,
    AreaConfig,
    Delivery,
    LinkConfig,
    LocalBus,
    NetworkConfig,
    OutageConfig,
    PlantNetwork,
    StatusReport,
)
from factory.sim import Simulation

LAN = LinkConfig(latency=0.0002, bandwidth_mbps=10.0, buffer=3)
UP = LinkConfig(latency=0.001, bandwidth_mbps=4.0, buffer=3)
BACK = LinkConfig(latency=0.002, bandwidth_mbps=16.0)


def plant(outages: list[OutageConfig] | None = None) -> tuple[Simulation, PlantNetwork, LocalBus, list[Delivery]]:
    """Two areas with two cells each, and a shop-floor host on the backbone."""
    sim = Simulation(events="full")
    cfg = NetworkConfig(
        backbone=BACK,
        areas={"a1": AreaConfig(lan=LAN, uplink=UP), "a2": AreaConfig(lan=LAN, uplink=UP)},
        outages=outages or [],
    )
    net = PlantNetwork(sim, cfg)
    bus = LocalBus(sim, net)
    got: list[Delivery] = []
    for host, area in [("cim/c11", "a1"), ("cim/c12", "a1"), ("cim/c21", "a2"), ("cim/c22", "a2"), ("cim/mes", None)]:
        net.add_host(host, area)
        bus.attach(host, got.append, host)
    net.start()
    return sim, net, bus, got


def msg(tag: str = "x") -> StatusReport:
    return StatusReport(source=tag, state="up", t_s=0.0)


def size_of(m: StatusReport) -> int:
    return len(m.encode()) + HEADER_BYTES


def test_zero_load_latency_is_the_sum_over_hops() -> None:
    sim, net, bus, got = plant()
    m = msg()
    bus.send("cim/c11", "cim/c21", m)
    sim.run(1.0)
    bits = size_of(m) * 8
    expected = (
        (bits / 10e6 + 0.0002)  # c11 -> a1 switch
        + (bits / 4e6 + 0.001)  # a1 -> backbone
        + (bits / 4e6 + 0.001)  # backbone -> a2
        + (bits / 10e6 + 0.0002)  # a2 switch -> c21
    )
    assert [link.name for link in net.route("cim/c11", "cim/c21")] == [
        "network/c11-a1",
        "network/a1-backbone",
        "network/a2-backbone",
        "network/c21-a2",
    ]
    assert len(got) == 1 and got[0].message == m
    assert got[0].delivered_s == pytest.approx(expected, rel=1e-12)
    assert bus.records[0].latency_s == pytest.approx(expected, rel=1e-12)


def test_messages_queue_behind_each_other_on_a_link() -> None:
    sim, _, bus, got = plant()
    m = msg()
    for _ in range(3):
        bus.send("cim/c11", "cim/c12", m)
    sim.run(1.0)
    tx = size_of(m) * 8 / 10e6
    # each waits for the one before on the shared first link; the second hop pipelines
    times = [d.delivered_s for d in got]
    assert times == pytest.approx([2 * tx + 0.0004 + k * tx for k in range(3)], rel=1e-12)


def test_same_instant_deliveries_are_admitted_in_source_sequence_order() -> None:
    sim = Simulation()
    bus = LocalBus(sim, None, latency_s=0.5)
    order: list[tuple[str, int]] = []
    for name in ("cim/z", "cim/a", "cim/m", "cim/sink"):
        bus.attach(name, lambda d: order.append((d.header.source, d.header.seq)))
    # sent in an order that is neither alphabetical nor by sequence
    bus.send("cim/z", "cim/sink", msg())
    bus.send("cim/m", "cim/sink", msg())
    bus.send("cim/a", "cim/sink", msg())
    bus.send("cim/z", "cim/sink", msg())
    bus.send("cim/a", "cim/sink", msg())
    sim.run(1.0)
    assert order == [("cim/a", 0), ("cim/a", 1), ("cim/m", 0), ("cim/z", 0), ("cim/z", 1)]
    kinds = [(k, e, i) for _, k, e, _, i in sim.recorder.events() if k == "deliver"]
    assert kinds[0] == ("deliver", "cim/sink", "status-report cim/a#0")


def test_admission_waits_for_the_rest_of_the_instant() -> None:
    # a delivery and another event at the same instant: the other event runs first
    sim = Simulation()
    bus = LocalBus(sim, None, latency_s=1.0)
    seen: list[str] = []
    bus.attach("cim/a", lambda d: None)
    bus.attach("cim/b", lambda d: seen.append("delivery"))
    bus.send("cim/a", "cim/b", msg())

    def later():
        yield sim.timeout(1.0)
        seen.append("process")

    sim.process(later())
    sim.run(2.0)
    assert seen == ["process", "delivery"]


def run_with(outages: list[OutageConfig], n: int = 5) -> tuple[LocalBus, PlantNetwork, list[Delivery]]:
    sim, net, bus, got = plant(outages)
    for k in range(n):
        # every 10 ms: c11 -> c21 (crosses a1's uplink) and c22 -> mes (does not)
        def send(k=k):
            yield sim.timeout(0.01 * k)
            bus.send("cim/c11", "cim/c21", msg(f"a{k}"))
            bus.send("cim/c22", "cim/mes", msg(f"b{k}"))

        sim.process(send())
    sim.run(2.0)
    return bus, net, got


def test_a_cut_link_delays_exactly_the_messages_routed_over_it() -> None:
    ref_bus, _, _ = run_with([])
    cut_bus, net, _ = run_with([OutageConfig(link="network/a1-backbone", at=0.005, duration=0.5)])
    ref = {r.seq: r for r in ref_bus.records if r.source == "cim/c11"}
    for r in cut_bus.records:
        if r.source == "cim/c22":  # not routed over the cut link: untouched
            twin = next(x for x in ref_bus.records if x.source == r.source and x.seq == r.seq)
            assert r.delivered_s == twin.delivered_s
    crossed = [r for r in cut_bus.records if r.source == "cim/c11"]
    # the first message crossed the uplink before the cut; the next three wait for
    # the restore at 0.505 s (buffer 3), the fifth finds the buffer full
    assert crossed[0].delivered_s == ref[0].delivered_s
    assert [r.status for r in crossed] == ["delivered"] * 4 + ["dropped"]
    assert all(r.delivered_s > 0.505 for r in crossed[1:4])
    assert crossed[4].link == "network/a1-backbone" and math.isnan(crossed[4].delivered_s)
    table = {row["link"]: row for row in net.link_table()}
    assert table["network/a1-backbone"]["queued"] == 3 and table["network/a1-backbone"]["dropped"] == 1


def test_unknown_outage_link_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown link 'network/nowhere'"):
        plant([OutageConfig(link="network/nowhere", at=1.0, duration=1.0)])


def test_sending_to_or_from_unattached_paths_is_an_error() -> None:
    _sim, _, bus, _ = plant()
    with pytest.raises(ValueError, match="no receiver 'cim/ghost'"):
        bus.send("cim/c11", "cim/ghost", msg())
    with pytest.raises(ValueError, match="'cim/ghost' is not attached"):
        bus.send("cim/ghost", "cim/c11", msg())

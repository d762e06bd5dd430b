"""Endpoints: commands are acknowledged and retried; receivers deduplicate."""

from __future__ import annotations

from factory.network import (
    AreaConfig,
    Delivery,
    Endpoint,
    LinkConfig,
    LocalBus,
    MaterialRequest,
    NetworkConfig,
    OutageConfig,
    PlantNetwork,
    StatusReport,
)
from factory.sim import Simulation


def setup(outages: list[OutageConfig], buffer: int = 0, retries: int = 3):
    sim = Simulation(events="full")
    lan = LinkConfig(buffer=buffer)
    net = PlantNetwork(sim, NetworkConfig(areas={"a1": AreaConfig(lan=lan, uplink=lan)}, outages=outages))
    bus = LocalBus(sim, net)
    for host in ("cim/cell", "cim/area"):
        net.add_host(host, "a1")
    received: list[Delivery] = []
    cell = Endpoint(bus, "cim/cell", received.append, host="cim/cell", ack_timeout_s=0.1, retries=retries)
    area = Endpoint(bus, "cim/area", lambda d: None, host="cim/area", ack_timeout_s=0.1, retries=retries)
    net.start()
    return sim, bus, area, cell, received


REQ = MaterialRequest(source="cim/area", part_number="P-1", quantity=5, location="cell")


def test_a_command_is_acknowledged() -> None:
    sim, bus, area, _cell, received = setup([])
    done = area.send("cim/cell", REQ)
    sim.run(1.0)
    assert done.value is True and len(received) == 1
    assert [r.type for r in bus.records] == ["material-request", "ack"]
    assert area.n_retries == 0


def test_lost_commands_are_retried_and_delivered_once() -> None:
    # the cell's link is cut (no buffer) for 0.25 s: attempts at 0, 0.1, 0.2 are
    # dropped, the one at 0.3 gets through
    sim, bus, area, _cell, received = setup([OutageConfig(link="network/cell-a1", at=0.0, duration=0.25)])
    done = area.send("cim/cell", REQ)
    sim.run(2.0)
    assert done.value is True
    sends = [r for r in bus.records if r.type == "material-request"]
    assert [r.attempt for r in sends] == [0, 1, 2, 3]
    assert [r.status for r in sends] == ["dropped", "dropped", "dropped", "delivered"]
    assert len({r.msg_id for r in sends}) == 1
    assert len(received) == 1 and area.n_retries == 3


def test_duplicates_are_acknowledged_but_handled_once() -> None:
    # a buffered cut delays the command past the ack timeout: the original and the
    # retry both arrive after the restore; the cell handles one and acks both
    sim, bus, area, cell, received = setup([OutageConfig(link="network/cell-a1", at=0.0, duration=0.15)], buffer=5)
    done = area.send("cim/cell", REQ)
    sim.run(2.0)
    assert done.value is True
    assert len(received) == 1 and cell.n_duplicates == 1
    assert sum(1 for r in bus.records if r.type == "ack") == 2


def test_giving_up_after_the_retries() -> None:
    sim, _bus, area, _cell, received = setup([OutageConfig(link="network/cell-a1", at=0.0, duration=10.0)], retries=2)
    done = area.send("cim/cell", REQ)
    sim.run(5.0)
    assert done.value is False and area.n_given_up == 1 and received == []
    assert [k for _, k, e, _, _ in sim.recorder.events() if e == "cim/area"] == ["give-up"]


def test_reports_need_no_ack() -> None:
    sim, bus, area, _cell, _received = setup([])
    done = area.send("cim/cell", StatusReport(source="cim/area", state="up", t_s=0.0))
    assert done.triggered and done.value is True
    sim.run(1.0)
    assert [r.type for r in bus.records] == ["status-report"]


def test_replayed_messages_are_recognised_across_thousands_of_ids() -> None:
    # the receiver remembers every (source, msg_id) it handled (a bitmap per source):
    # interleave commands and reports so the ids a receiver sees are sparse and past
    # several bitmap extensions, then replay the sender's journal: every replayed report
    # is a duplicate, none is handled twice
    sim, _bus, area, cell, received = setup([])
    n = 3000
    for i in range(n):
        area.send("cim/cell", StatusReport(source="cim/area", state="up", t_s=float(i)))
        if i % 7 == 0:
            area.send("cim/cell", REQ)
    sim.run(5.0)
    handled, retried = len(received), cell.n_duplicates  # commands retried in the burst
    assert handled == n + len(range(0, n, 7)) and retried == area.n_retries
    assert area.resend("cim/cell", since_s=0.0) == n
    sim.run(10.0)
    assert len(received) == handled and cell.n_duplicates == retried + n

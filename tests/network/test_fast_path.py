"""The one-timer delivery over reserved switched links against hop by hop (the second
implementation: the same links with the fast path off): the same arrival times, the
same drops, the same link tables, with contention, ties at equal instants and cuts of
links that messages are crossing or about to reach."""

from __future__ import annotations

import random
from typing import Any

import pytest

from factory.network import AreaConfig, LinkConfig, NetworkConfig, PlantNetwork
from factory.network.links import SwitchedLink
from factory.sim import Simulation

LAN = LinkConfig(latency=0.0002, bandwidth_mbps=10.0, buffer=3)
UP = LinkConfig(latency=0.001, bandwidth_mbps=4.0, buffer=3)
BACK = LinkConfig(latency=0.002, bandwidth_mbps=16.0, buffer=2)
HOSTS = [("cim/c11", "a1"), ("cim/c12", "a1"), ("cim/c13", "a1"), ("cim/c21", "a2"), ("cim/c22", "a2")]
HOSTS += [("cim/mes", None), ("cim/erp", None)]


def plant() -> tuple[Simulation, PlantNetwork]:
    sim = Simulation(events="full")
    cfg = NetworkConfig(
        backbone=BACK, areas={"a1": AreaConfig(lan=LAN, uplink=UP), "a2": AreaConfig(lan=LAN, uplink=UP)}
    )
    net = PlantNetwork(sim, cfg)
    for host, area in HOSTS:
        net.add_host(host, area)
    return sim, net


def traffic(seed: int, fast: bool, monkeypatch: pytest.MonkeyPatch) -> tuple[list[Any], list[Any], PlantNetwork]:
    """Bursts of messages at shared instants (sizes from a short list, so arrivals tie),
    and cuts of random links for random times: (what happened to each message, the link
    table, the network)."""
    monkeypatch.setattr(SwitchedLink, "reserves", fast)
    sim, net = plant()
    rng = random.Random(seed)
    fate: list[Any] = []
    names = sorted(net.links)

    def send(i: int, src: str, dst: str, size: int) -> None:
        fate.append(None)
        net.transmit(
            src,
            dst,
            size,
            lambda: fate.__setitem__(i, ("arrived", sim.now)),
            lambda link: fate.__setitem__(i, ("dropped", link, sim.now)),
        )

    def sender() -> Any:
        i = 0
        yield sim.timeout(1.0)
        for _ in range(400):
            # instants on a coarse grid, so that many senders share them
            yield sim.timeout(rng.choice([0.0, 0.0005, 0.001, 0.003, 0.02]))
            for _ in range(rng.randint(1, 4)):
                src, dst = rng.sample([h for h, _ in HOSTS], 2)
                send(i, src, dst, rng.choice([120, 120, 240, 250]))
                i += 1

    def cutter() -> Any:
        yield sim.timeout(1.0)
        for _ in range(40):
            yield sim.timeout(rng.choice([0.0003, 0.001, 0.004, 0.01]))
            name = rng.choice(names)
            net.cut(name)
            yield sim.timeout(rng.choice([0.0005, 0.002, 0.01]))
            net.restore(name)

    sim.process(sender())
    sim.process(cutter())
    sim.run(30.0)
    return fate, net.link_table(), net


@pytest.mark.parametrize("seed", range(6))
def test_the_fast_path_gives_the_times_of_hop_by_hop(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    slow, slow_links, hop = traffic(seed, False, monkeypatch)
    fast, fast_links, net = traffic(seed, True, monkeypatch)
    assert hop.n_reserved == 0 and net.n_reserved > 0 and net.n_recalled > 0
    assert all(f is not None for f in slow)
    assert fast == slow  # exact: the same floats
    assert fast_links == slow_links
    assert any(f[0] == "dropped" for f in slow) and sum(row["queued"] for row in slow_links) > 0


def cut_ahead(fast: bool, monkeypatch: pytest.MonkeyPatch) -> tuple[dict[str, float], dict[str, Any], int, int]:
    """Two messages at 1 s; 0.3 ms later (both on their first link) the far one's third
    link and the near one's first link fail for 0.5 s."""
    monkeypatch.setattr(SwitchedLink, "reserves", fast)
    sim, net = plant()
    got: dict[str, float] = {}

    def go() -> Any:
        yield sim.timeout(1.0)
        net.transmit("cim/c11", "cim/c21", 250, lambda: got.__setitem__("far", sim.now), lambda _: None)
        net.transmit("cim/c12", "cim/mes", 250, lambda: got.__setitem__("near", sim.now), lambda _: None)
        yield sim.timeout(0.0003)
        net.cut("network/a2-backbone")
        net.cut("network/c12-a1")
        yield sim.timeout(0.5)
        net.restore("network/a2-backbone")
        net.restore("network/c12-a1")

    sim.process(go())
    sim.run(5.0)
    rows = {row["link"]: row for row in net.link_table()}
    return got, rows, net.n_reserved, net.n_recalled


def test_a_message_reserved_over_a_link_that_fails_waits_for_it(monkeypatch: pytest.MonkeyPatch) -> None:
    """A message in flight, reserved to the far end, whose third link fails before it gets
    there: it is queued at that link and arrives after the restore, exactly as hop by hop;
    one whose link fails while it is on it gets across."""
    slow, slow_rows, _, _ = cut_ahead(False, monkeypatch)
    fast, fast_rows, reserved, recalled = cut_ahead(True, monkeypatch)
    # both reserved; the cut recalls the far one, and the near one with it (reserved behind
    # it on a1-backbone, where they tie); the near one was past its own cut link already
    assert reserved == 2 and recalled == 2
    assert fast == slow and fast_rows == slow_rows
    assert fast["far"] > 1.5 and fast_rows["network/a2-backbone"]["queued"] == 1
    assert fast["near"] < 1.01 and fast_rows["network/c12-a1"]["queued"] == 0

"""Computers hosted on URPP replica groups: up while a majority of their nodes is."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import factory
from factory.faults import FaultInjector
from factory.sim.simulation import Simulation
from factory.urpp.nodes import NodeConfig
from factory.urpp.replicas import ReplicaGroup, group_unavailability


@pytest.mark.parametrize("n", [3, 5])
def test_the_group_is_down_the_share_of_time_the_markov_chain_says(n: int) -> None:
    lam, mu = 1e-3, 1e-2
    sim = Simulation(seed=3)
    downs: list[float] = []
    ups: list[float] = []
    group = ReplicaGroup(
        sim,
        "urpp/host/x",
        n,
        NodeConfig(permanent_rate_per_s=lam, repair_mean_s=1 / mu),
        on_down=lambda: downs.append(sim.now),
        on_up=lambda: ups.append(sim.now),
    )
    # the nodes' faults are URPP faults scheduled by the fault framework, like any other
    specs = group.fault_specs()
    assert [(f.kind, f.target) for f in specs] == [("urpp-node", "urpp/host/x/node/*")]
    FaultInjector(sim, specs).start()
    horizon = 2e7
    sim.run(until=horizon)
    ups = ups + ([horizon] if len(ups) < len(downs) else [])
    down = np.array(ups) - np.array(downs)
    assert len(down) > 500 and group.group_failures == len(downs)
    # batch means over 20 equal slices of time: the unavailability and its standard error
    edges = np.linspace(0, horizon, 21)
    shares = []
    for a, b in itertools.pairwise(edges):
        overlap = np.clip(np.minimum(np.array(ups), b) - np.maximum(np.array(downs), a), 0, None)
        shares.append(overlap.sum() / (b - a))
    mean, se = float(np.mean(shares)), float(np.std(shares, ddof=1) / np.sqrt(len(shares)))
    theory = group_unavailability(n, lam, mu)  # every failed node repaired on its own
    assert abs(mean - theory) < 4 * se and se < 0.1 * theory


BANDIT_URPP = '\n[urpp]\nn_ports = 16\nversions = 3\nhosts = ["mes"]\nnode = {{ permanent_rate_per_s = {rate}, repair_mean_s = 600.0 }}\n'


@pytest.mark.timeout(300)
def test_the_mes_on_the_urpp_crashes_when_its_group_loses_the_majority(root) -> None:
    text = (root / "scenarios" / "bandit.toml").read_text()
    scn = factory.loads_scenario(text + BANDIT_URPP.format(rate=1 / 1800), str(root / "scenarios" / "bandit.toml"))
    res = factory.run(scn, until="8h", warmup="0s", events="summary")
    mes = res.computers.set_index("computer").loc["mes"]
    ev = res.events
    faults = ev[(ev["kind"] == "urpp-node-fault") & ev["entity"].str.startswith("urpp/host/mes/")]
    assert (res.faults["target"].str.startswith("urpp/host/mes/node/")).sum() == len(faults)
    crashes = ev[(ev["kind"] == "crash") & (ev["entity"] == "cim/mes")]
    assert len(faults) > 20 and mes["crashes"] == len(crashes) > 0
    assert mes["down_s"] > 0
    # the line goes on: the MES catches up when it is back (nothing is lost)
    assert res.kpis["orders_shipped"] > 400


def test_a_hosted_computer_cannot_have_its_own_crashes(root) -> None:
    text = (root / "scenarios" / "bandit.toml").read_text()
    text = text.replace(
        'name = "mes"\nkind = "mes"\n', 'name = "mes"\nkind = "mes"\ncrashes = { ttf = "10h", ttr = "5m" }\n'
    )
    with pytest.raises(factory.ScenarioError) as err:
        factory.loads_scenario(text + BANDIT_URPP.format(rate=1e-4), str(root / "scenarios" / "bandit.toml"))
    assert err.value.field.endswith("crashes") and "the URPP hosts" in err.value.message
    bad = (root / "scenarios" / "bandit.toml").read_text() + BANDIT_URPP.format(rate=1e-4).replace('"mes"', '"nope"')
    with pytest.raises(factory.ScenarioError) as err:
        factory.loads_scenario(bad, str(root / "scenarios" / "bandit.toml"))
    assert err.value.field == "urpp.hosts[0]" and "unknown computer 'nope'" in err.value.message

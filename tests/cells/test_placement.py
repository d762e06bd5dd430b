"""Placement robots, component feeders with lots, pretest stations and the AS/RS."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import factory
from factory.cells import Asrs, AsrsConfig, BuildContext, RepairCrews, Sink, SinkConfig

PLACER = """
[[sources]]
name = "boards"
part = "board"
schedule = [{{ at = "0s" }}, {{ at = "100s" }}, {{ at = "200s" }}, {{ at = "300s" }}]
to = "r1"
[[stations]]
name = "r1"
kind = "placer"
index = "2s"
cycle = "1s"
places = [{{ part = "A", qty = 3 }}, {{ part = "B", qty = 2 }}]
feeders = [
  {{ part = "A", capacity = 7, refill = "30s"{a_extra} }},
  {{ part = "B", capacity = 100{b_extra} }},
]
{extra}
to = "out"
[[sinks]]
name = "out"
"""


def test_placements_take_one_cycle_each_and_record_their_lots(run_toml) -> None:
    res = run_toml(PLACER.format(a_extra="", b_extra="", extra=""), until="500s")
    out = sorted(res.parts.loc[res.parts["fate"] == "out", "left_s"])
    # 2 s index + 5 placements of 1 s = 7 s per board; the third board empties A's reel
    # after one placement (7 = 3 + 3 + 1): the robot waits 30 s for the new reel
    # (the refill is asked for the moment the reel is empty, at 202 s: in at 232 s)
    assert out == pytest.approx([7.0, 107.0, 236.0, 307.0])
    comp = res.components
    a = comp[comp["part_number"] == "A"]
    assert a.groupby("lot")["qty"].sum().to_dict() == {"A-L0001": 7, "A-L0002": 5}
    per_unit = comp.groupby("into")["qty"].sum()
    assert (per_unit == 5).all() and len(per_unit) == 4
    assert res.stations.loc["r1", "placed"] == 20
    # all but the 28 s of work is starved: for boards, and 29 s for the new reel
    assert res.stations.loc["r1", "starved_share"] * 500 == pytest.approx(500 - 28, abs=1e-9)
    ev = res.events
    refills = ev[(ev["kind"] == "refill") & (ev["entity"] == "cells/r1/feeders/A")]
    assert list(zip(refills["time_s"], refills["info"], strict=True)) == [(232.0, "A-L0002")]


def test_supplier_and_placement_defects_are_counted_per_opportunity(run_toml) -> None:
    body = PLACER.replace(
        'schedule = [{{ at = "0s" }}, {{ at = "100s" }}, {{ at = "200s" }}, {{ at = "300s" }}]', 'interarrival = "10s"'
    )
    res = run_toml(
        body.format(a_extra=", supplier_ppm = 50000", b_extra="", extra="placement_ppm = 20000"),
        until="50000s",
        seed=3,
    )
    comp = res.components
    units = res.parts[res.parts["fate"] == "out"]
    placements = 5 * len(units)
    # every placement is an opportunity; supplier defects are recorded with their lots
    assert res.stations.loc["r1", "placed"] >= placements
    a_units = int(comp.loc[comp["part_number"] == "A", "qty"].sum())
    a_bad = int(comp.loc[comp["part_number"] == "A", "defects"].sum())
    assert abs(a_bad - 0.05 * a_units) < 4 * math.sqrt(a_units * 0.05 * 0.95)
    assert int(comp.loc[comp["part_number"] == "B", "defects"].sum()) == 0


def test_a_pretest_station_keeps_defective_key_components_out(run_toml) -> None:
    body = """
[[sources]]
name = "boards"
part = "board"
interarrival = "20s"
to = "r1"
[[stations]]
name = "r1"
kind = "placer"
cycle = "2s"
places = [{{ part = "IC", qty = 1 }}]
feeders = [{{ part = "IC", capacity = 10, pretested = true }}]
to = "out"
[[stations]]
name = "pt"
kind = "pretest"
feeds = "r1"
test = "5s"
miss = {miss}
supplies = [{{ part = "IC", capacity = 500, refill = "1m", supplier_ppm = 200000 }}]
[[sinks]]
name = "out"
"""
    good = run_toml(body.format(miss=0.0), until="20000s", seed=4)
    comp = good.components
    placed = comp[comp["fate"] == "placed"]
    scrapped = comp[comp["fate"] == "scrapped"]
    assert placed["defects"].sum() == 0
    assert (scrapped["defects"] == 1).all() and len(scrapped) > 100
    tested = good.stations.loc["pt", ["pretest_passed", "pretest_detected"]].sum()
    assert abs(scrapped["qty"].sum() - 0.2 * tested) < 4 * math.sqrt(tested * 0.2 * 0.8)
    blind = run_toml(body.format(miss=1.0), until="20000s", seed=4)
    assert (blind.components["fate"] == "placed").all()
    assert blind.components["defects"].sum() > 100


def test_inventory_balances() -> None:
    # every unit taken from a feeder is placed or scrapped loose: nothing vanishes
    scn = factory.loads_scenario(
        '[scenario]\nname = "x"\nuntil = "5000s"\n'
        + PLACER.format(a_extra=", supplier_ppm = 100000", b_extra="", extra="").replace(
            'schedule = [{ at = "0s" }, { at = "100s" }, { at = "200s" }, { at = "300s" }]', 'interarrival = "9s"'
        )
    )
    sim = factory.Simulation(1, events="full")
    model = factory.build(scn, sim)
    sim.run(5000.0)
    sim.finish()
    robot = model.node("r1")
    taken = sum(f.n_taken for f in robot.feeders.values())
    assert taken == sum(sim.recorder.components.qty)


def test_the_asrs_bounds_wip_by_its_pallets() -> None:
    from factory.cells import Machine, MachineConfig, RouteSpec

    sim = factory.Simulation(0, events="full")
    ctx = BuildContext(RepairCrews(sim.env, {}))
    asrs = Asrs(
        sim, AsrsConfig(name="asrs", pallets=3, load="10s", return_time="5s", to=RouteSpec("fixed", ("m",))), ctx
    )
    nodes = {
        "asrs": asrs,
        "m": Machine(sim, MachineConfig(name="m", process="100s", to="out"), ctx),
        "out": Sink(sim, SinkConfig(name="out"), ctx),
    }
    for n in nodes.values():
        n.connect(nodes)
    for n in nodes.values():
        n.start()
    for k in range(6):
        asrs.release({"work_order": f"WO{k}"})
    sim.run(1000.0)
    sim.finish()
    p = pd.DataFrame(sim.recorder.parts.as_dict()).sort_values("id")
    # three pallets: loads at 0-10, 10-20, 20-30; the fourth waits until the first
    # pallet is back (unit out at 110 s, pallet back at 115 s) and is loaded 115-125
    assert p["entered_s"].tolist() == [10.0, 20.0, 30.0, 125.0, 225.0, 325.0]
    assert p["left_s"].tolist() == [110.0, 210.0, 310.0, 410.0, 510.0, 610.0]
    # never more than three units in the system
    times = sorted([(t, 1) for t in p["entered_s"]] + [(t, -1) for t in p["left_s"]], key=lambda x: (x[0], x[1]))
    assert max(np.cumsum([d for _, d in times])) == 3
    back = [(t, i) for t, k, e, _, i in sim.recorder.events() if k == "pallet-back"]
    assert back[:3] == [(115.0, "P001"), (215.0, "P002"), (315.0, "P003")]
    assert asrs.raw_stats()["pallets_free"] == 3

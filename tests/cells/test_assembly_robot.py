"""Assembly by bill of materials, and robots working through an assembly sequence."""

from __future__ import annotations

import math

import pytest


def test_assembly_consumes_the_bill_of_materials(run_toml) -> None:
    res = run_toml(
        """
[[sources]]
name = "bases"
part = "base"
interarrival = "10s"
first = "0s"
to = "asm"
[[sources]]
name = "screws"
part = "screw"
interarrival = "2s"
first = "0s"
to = "asm"
[[stations]]
name = "asm"
kind = "assembly"
bom = { base = 1, screw = 4 }
output = "unit"
process = "5s"
to = "out"
[[sinks]]
name = "out"
""",
        until="1000s",
    )
    p = res.parts
    out = p[p["fate"] == "out"]
    assert set(out["type"]) == {"unit"}
    consumed = p[p["fate"] == "consume"]
    assert (consumed["type"] == "screw").all()
    # screw k arrives at 2k, base j at 10j: kit j is complete at max(10j, 8j + 6)
    # and done 5 s later, so the last of 100 units is done at 995 s
    assert len(out) == 100
    assert len(consumed) == 400
    assert sorted(out["left_s"])[:4] == pytest.approx([11.0, 19.0, 27.0, 35.0])
    # the assembled unit keeps the base's identity and entry time
    assert out["origin"].eq("cells/bases").all()


def test_robot_cycle_per_pick_and_sequence(run_toml) -> None:
    # a unit = housing (magazine) + 2 screws (bowl) + cover (magazine), 3 s per pick-and-place,
    # then 2 s of fastening: 14 s per unit when nothing is short
    res = run_toml(
        """
[[sources]]
name = "kits"
part = ["housing", "cover"]
batch = 2
interarrival = "1e-6s"
first = "0s"
to = "mag"
[[stations]]
name = "mag"
kind = "magazine"
slots = { housing = 2, cover = 2 }
[[stations]]
name = "bowl"
kind = "bowl_feeder"
part = "screw"
feed_rate_per_min = 600
track = 4
[[stations]]
name = "robot"
kind = "robot"
cycle = "3s"
process = "2s"
picks = [{ part = "housing", from = "mag" }, { part = "screw", from = "bowl", qty = 2 }, { part = "cover", from = "mag" }]
output = "product"
to = "out"
[[sinks]]
name = "out"
""",
        until="1400.5s",
    )
    assert res.kpis["parts_out"] == 100
    assert res.stations.loc["robot", "utilization"] == pytest.approx(1.0, abs=1e-3)
    p = res.parts
    assert set(p.loc[p["fate"] == "out", "type"]) == {"product"}
    # 2 screws and a cover consumed into each housing; the 101st unit has only its base
    assert res.kpis["parts_consumed"] == 300


def test_gripper_drops_are_scrapped_and_repicked(run_toml) -> None:
    drop = 0.05
    res = run_toml(
        f"""
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
to = "r"
[[stations]]
name = "r"
kind = "robot"
buffer = 0
cycle = "1s"
gripper = {{ drop = {drop} }}
to = "out"
[[sinks]]
name = "out"
""",
        until="20000s",
        seed=11,
        events="summary",
    )
    picks = res.kpis["parts_out"] + res.kpis["parts_scrapped"]
    assert picks == pytest.approx(20000, abs=1)
    sd = math.sqrt(picks * drop * (1 - drop))
    assert abs(res.kpis["parts_scrapped"] - drop * picks) < 4 * sd
    reasons = res.events.loc[res.events["kind"] == "scrap", "info"].unique().tolist()
    assert reasons == ["dropped"]


def test_misgrips_cost_extra_cycles(run_toml) -> None:
    m = 0.2
    res = run_toml(
        f"""
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
to = "r"
[[stations]]
name = "r"
kind = "robot"
buffer = 0
cycle = "1s"
gripper = {{ misgrip = {m} }}
to = "out"
[[sinks]]
name = "out"
""",
        until="20000s",
        seed=12,
        events="none",
    )
    # cycles per part are geometric with mean 1 / (1 - m)
    n = res.kpis["parts_out"]
    expected = 20000 * (1 - m)
    sd = math.sqrt(20000 * m)  # renewal count: var ~ T/mu * cv^2 = 20000 (1-m) * m/(1-m)... widened
    assert abs(n - expected) < 4 * sd
    assert res.kpis["parts_scrapped"] == 0

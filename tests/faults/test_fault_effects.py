"""Every registered fault kind has an effect: each is injected into a small model and the run is
compared with the same model (same seed) without it.

The test is parametrised over the fault-kind registry itself (``factory.faults.kind_names()``),
so a kind registered later without an effect check here fails (``no effect check``), and a kind
whose ``inject`` is mutated into a plain timeout fails its own check (tried for every kind).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pandas as pd
import pytest
from support import PLACER_TWO_BOARDS, URPP_PLACER_LINE, down_intervals

import factory
from factory.faults import FAULT_KINDS, kind_names

HEAD = '[scenario]\nname = "{name}"\nuntil = "{until}"\nwarmup = "0s"\n'

#: Small models, each run with and without one fault (deterministic times where it matters).
MODELS: dict[str, str] = {
    # a machine fed once a minute, 40 s a part
    "line": """
[[sources]]
name = "in"
part = "w"
interarrival = "60s"
to = "m1"
[[stations]]
name = "m1"
process = "40s"
to = "out"
[[sinks]]
name = "out"
""",
    # a 10 m belt at 0.5 m/s: 20 s of transit
    "belt": """
[[sources]]
name = "in"
part = "w"
schedule = [{ at = "0s" }]
to = "belt"
[[stations]]
name = "belt"
kind = "conveyor"
length_m = 10.0
speed_m_per_s = 0.5
pitch_m = 1.0
to = "out"
[[sinks]]
name = "out"
""",
    # a placer: 2 s index, 3 A and 2 B at 1 s each; boards at 0 s and 100 s
    "placer": PLACER_TWO_BOARDS,
    # a cell controller c1 in area a runs m1 and reports its status every 5 min to the area
    # controller a1 on the backbone: c1 -> a1 goes network/c1-a, network/a-backbone, network/backbone-a1
    "cim": """
[[sources]]
name = "in"
part = "w"
interarrival = "60s"
to = "m1"
[[stations]]
name = "m1"
process = "40s"
to = "out"
[[sinks]]
name = "out"
[network.areas.a]
[[computers]]
name = "c1"
kind = "cell"
area = "a"
controls = ["m1"]
status_every = "5m"
reports_to = "a1"
[[computers]]
name = "a1"
kind = "area"
cells = ["c1"]
reports_to = "c1"
""",
    # a robot station with its sub-simulations run every operation (short grip episodes)
    "robot": """
[[sources]]
name = "src"
part = "p"
interarrival = "10s"
to = "R07"
[[stations]]
name = "R07"
kind = "robot"
cycle = "5s"
robot_model = { fidelity = "physics", force_n = 1.2, lift_mm = 5, transfer_mm = 5, retries = 1 }
to = "out"
[[sinks]]
name = "out"
""",
    # a placer whose motions are computed by a URPP with distributed diagnosis
    "urpp": URPP_PLACER_LINE.format(controller="urpp", urpp="diagnosis = {}"),
}

#: Horizon of each model.
UNTIL = {"line": "2h", "belt": "200s", "placer": "400s", "cim": "40m", "robot": "60s", "urpp": "5m"}


@functools.cache
def _run(model: str, fault_json: str) -> factory.RunResult:
    faults = json.loads(fault_json)
    scn = factory.loads_scenario(HEAD.format(name=model, until=UNTIL[model]) + MODELS[model])
    return factory.run(scn, seed=1, events="full", faults=faults)


def run(model: str, fault: dict[str, Any] | None) -> factory.RunResult:
    """``model`` run with ``fault`` (or none); runs are shared between the kinds' checks."""
    return _run(model, json.dumps([fault] if fault else [], sort_keys=True))


def events(res: factory.RunResult, kind: str, prefix: str = "") -> pd.DataFrame:
    ev = res.events
    return ev[(ev["kind"] == kind) & ev["entity"].str.startswith(prefix)]


@dataclass(frozen=True)
class Case:
    """A fault injected into ``model``; ``effect(without, with_)`` asserts what it did."""

    model: str
    fault: dict[str, Any]
    effect: Callable[[factory.RunResult, factory.RunResult], None]


# -- the effects ----------------------------------------------------------------------------------------------
def _breakdown(base: factory.RunResult, hit: factory.RunResult) -> None:
    # m1 is down from the breakdown to the end of its repair, and makes fewer parts in the 2 h
    assert down_intervals(base.events, "cells/m1/0", base.until_s) == []
    assert down_intervals(hit.events, "cells/m1/0", hit.until_s) == [(3620.0, 3620.0 + 1800.0)]
    assert hit.stations.loc["m1", "parts_out"] < base.stations.loc["m1", "parts_out"] - 10


def _conveyor(base: factory.RunResult, hit: factory.RunResult) -> None:
    # the belt does not move while stopped: the part arrives 20 s of motion + the 30 s stop later
    assert base.parts["left_s"].tolist() == pytest.approx([20.0])
    assert hit.parts["left_s"].tolist() == pytest.approx([20.0 + 30.0])
    assert down_intervals(hit.events, "cells/belt/0", hit.until_s) == [(5.0, 35.0)]


def _feeder(base: factory.RunResult, hit: factory.RunResult) -> None:
    # B presents nothing from 99 s to 149 s: board 2's two B go in at 100 s without the jam, at 149 s
    # with it (when it is cleared), and the board leaves 44 s later
    def b_into_board_2(res: factory.RunResult) -> list[float]:
        c = res.components
        return c.loc[(c["part_number"] == "B") & (c["into"] == 1), "time_s"].tolist()

    assert b_into_board_2(base) == [100.0] and b_into_board_2(hit) == [149.0]

    def out(res: factory.RunResult) -> list[float]:
        return sorted(res.parts.loc[res.parts["fate"] == "out", "left_s"])

    assert out(base) == pytest.approx([7.0, 107.0]) and out(hit) == pytest.approx([7.0, 151.0])
    assert hit.feeders.set_index("feeder").loc["cells/r1/feeders/B", "jams"] == 1


def _reports(res: factory.RunResult, t0: float, t1: float) -> pd.DataFrame:
    """The messages c1 -> a1 sent between ``t0`` and ``t1`` (seconds)."""
    m = res.messages
    return m[(m["source"] == "cim/c1") & (m["dest"] == "cim/a1") & (m["sent_s"] > t0) & (m["sent_s"] < t1)]


def _link(base: factory.RunResult, hit: factory.RunResult) -> None:
    # status reports c1 -> a1 sent during the cut (10-22 min: the reports of 15 and 20 min) wait
    # on the cut link and arrive after it is restored; without the cut they take milliseconds
    sent = _reports(base, 600.0, 1320.0)
    assert len(sent) == 2 and (sent["latency_s"] < 0.1).all()
    held = _reports(hit, 600.0, 1320.0)
    assert len(held) == 2 and (held["delivered_s"] >= 1320.0).all()
    # and the ones after it are on time again
    assert (_reports(hit, 1320.0, 2400.0)["latency_s"] < 0.1).all()


def _crash(base: factory.RunResult, hit: factory.RunResult) -> None:
    # c1 is down 30-38 min and m1, its device, is down exactly as long: fewer parts in the 40 min
    assert events(hit, "crash", "cim/c1")["time_s"].tolist() == [1800.0]
    assert events(hit, "restart", "cim/c1")["time_s"].tolist() == [2280.0]
    assert hit.computers.set_index("computer").loc["c1", "down_s"] == 480.0
    assert down_intervals(base.events, "cells/m1/0", base.until_s) == []
    assert down_intervals(hit.events, "cells/m1/0", hit.until_s) == [(1800.0, 2280.0)]
    assert hit.kpis["parts_out"] <= base.kpis["parts_out"] - 5


def _gripper(base: factory.RunResult, hit: factory.RunResult) -> None:
    # 90 % of the grip force lost: every grip fails (drops, re-picks, parts lost), none without it
    b, h = base.stations.loc["R07"], hit.stations.loc["R07"]
    assert b["robot_drops"] == 0 and b["robot_lost"] == 0
    assert h["robot_drops"] == h["robot_grip_attempts"] > 0 and h["robot_lost"] == h["robot_ops"] > 0


def _miscalibration(base: factory.RunResult, hit: factory.RunResult) -> None:
    # drifted kinematics (0.5 mm per link length): placements off by more than the 0.5 mm tolerance
    b, h = base.stations.loc["R07"], hit.stations.loc["R07"]
    assert b["robot_place_error_p95_mm"] < 0.1 and b["robot_place_defects"] == 0
    assert h["robot_place_error_p50_mm"] > 0.5 and h["robot_place_defects"] == h["robot_ops"] > 0


def _urpp_node(base: factory.RunResult, hit: factory.RunResult) -> None:
    # a node emitting wrong values is found by the diagnosis (and no other node accused)
    assert base.kpis["urpp_detections"] == 0 and events(base, "urpp-suspect").empty
    assert hit.kpis["urpp_detections"] >= 1 and hit.kpis["urpp_false_accusations"] == 0
    accused = {info.split(":")[1] for info in events(hit, "urpp-declare")["info"]}  # <round>:<node>
    assert accused == {"1"}


def _isolated(base: factory.RunResult, hit: factory.RunResult, sources: set[str]) -> None:
    # the messages of the isolated processors are lost; the voters miss their results, and the
    # diagnosis suspects and declares nodes (a first-stage fault is seen as a processor fault)
    assert events(base, "urpp-lost").empty and events(base, "urpp-suspect").empty
    lost = events(hit, "urpp-lost")
    assert len(lost) > 10 and set(lost["entity"]) == sources
    assert len(events(hit, "urpp-suspect")) > 0 and hit.kpis["urpp_false_accusations"] >= 1


def _urpp_switch(base: factory.RunResult, hit: factory.RunResult) -> None:
    # first-stage switch 0-1 takes processors 1 and 9
    _isolated(base, hit, {"urpp/src/1", "urpp/src/9"})


def _urpp_link(base: factory.RunResult, hit: factory.RunResult) -> None:
    _isolated(base, hit, {"urpp/src/1"})


def _urpp_design(base: factory.RunResult, hit: factory.RunResult) -> None:
    # all three versions of one task fail (distinct wrong values): the voter finds no majority and
    # the robot stops safely for its 2 min recovery
    assert base.kpis["urpp_no_majority"] == 0 and base.stations.loc["r1", "down_share"] == 0.0
    assert hit.kpis["urpp_no_majority"] >= 1 and hit.kpis["urpp_agreed_wrong"] == 0
    stops = events(hit, "safe-stop")
    assert len(stops) == hit.kpis["urpp_no_majority"] and set(stops["info"]) == {"no-majority"}
    assert hit.stations.loc["r1", "parts_out"] < base.stations.loc["r1", "parts_out"]


def _fault(kind: str, target: str, at: str, duration: str, **params: Any) -> dict[str, Any]:
    spec: dict[str, Any] = {"kind": kind, "target": target, "at": at, "duration": duration}
    if params:
        spec["params"] = params
    return spec


CASES: dict[str, Case] = {
    "station-breakdown": Case("line", _fault("station-breakdown", "cells/m1", "3620s", "30m"), _breakdown),
    "conveyor-stop": Case("belt", _fault("conveyor-stop", "cells/belt", "5s", "30s"), _conveyor),
    "feeder-jam": Case("placer", _fault("feeder-jam", "cells/r1/feeders/B", "99s", "50s"), _feeder),
    "link-cut": Case("cim", _fault("link-cut", "network/a-backbone", "10m", "12m"), _link),
    "computer-crash": Case("cim", _fault("computer-crash", "cim/c1", "30m", "8m"), _crash),
    "gripper-wear": Case("robot", _fault("gripper-wear", "cells/R07", "0s", "1h", loss=0.9), _gripper),
    "miscalibration": Case(
        "robot", _fault("miscalibration", "cells/R07", "0s", "1h", length_sigma_mm=0.5), _miscalibration
    ),
    "urpp-node": Case("urpp", _fault("urpp-node", "urpp/node/1", "1m", "3m", persistence="permanent"), _urpp_node),
    "urpp-switch": Case("urpp", _fault("urpp-switch", "urpp/sw/0-1", "1m", "3m"), _urpp_switch),
    "urpp-link": Case("urpp", _fault("urpp-link", "urpp/link/src1-sw0.1", "1m", "3m"), _urpp_link),
    "urpp-design": Case("urpp", _fault("urpp-design", "urpp/version/dynamics/*", "1m", "3m"), _urpp_design),
}


@pytest.mark.timeout(120)
@pytest.mark.parametrize("kind", kind_names())
def test_every_registered_kind_models_an_effect(kind: str) -> None:
    case = CASES.get(kind)
    assert case is not None, f"fault kind {kind!r} ({type(FAULT_KINDS[kind]).__module__}) has no effect check here"
    assert case.fault["kind"] == kind
    hit = run(case.model, case.fault)
    assert len(hit.faults) >= 1 and set(hit.faults["kind"]) == {kind}  # it was injected
    case.effect(run(case.model, None), hit)


def test_the_checks_cover_only_registered_kinds() -> None:
    assert set(CASES) <= set(FAULT_KINDS)

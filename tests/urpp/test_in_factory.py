"""A URPP as the robots' control computer: `[urpp]` and `controller = "urpp"`."""

from __future__ import annotations

import pytest
from support import URPP_PLACER_LINE

import factory
from factory.reports.campaign import clopper_pearson

LINE = URPP_PLACER_LINE


def test_a_fault_free_urpp_computes_every_motion_in_time(run_toml) -> None:
    res = run_toml(LINE.format(controller="urpp", urpp=""), until="4h")
    local = run_toml(LINE.format(controller="local", urpp=""), until="4h")
    k = res.kpis
    # one control cycle per operation (a board: its motion), all agreed and correct, in time
    assert k["urpp_cycles"] == res.stations.loc["r1", "placed"] / 3 > 400
    assert k["urpp_agreed_correct"] == k["urpp_cycles"]
    assert k["urpp_latency_p99_s"] < 5e-3
    assert k["parts_out"] == local.kpis["parts_out"] and k["defects_made_shipped"] == 0
    assert res.stations.loc["r1", "down_share"] == 0.0


def test_split_votes_stop_the_robot_safely_at_the_rate_theory_says(run_toml) -> None:
    """Independent design faults with their own wrong values: a stage has no majority when two or
    more of its three versions fail, 3q^2 - 2q^3; a cycle of four stages fails when any does."""
    q = 0.05
    res = run_toml(LINE.format(controller="urpp", urpp=f"design_fault_probability = {q}"), until="8h", events="summary")
    k = res.kpis
    stage = 3 * q**2 - 2 * q**3
    p_cycle = 1 - (1 - stage) ** 4
    n, bad = k["urpp_cycles"], k["urpp_no_majority"]
    low, high = clopper_pearson(bad, n, 0.999)
    assert low <= p_cycle <= high and bad > 20
    assert k["urpp_agreed_wrong"] == 0  # distinct wrong values never agree
    stops = res.events[res.events["kind"] == "safe-stop"]
    assert len(stops) == bad and set(stops["info"]) == {"no-majority"}
    # each safe stop keeps the robot down for its 2 minute recovery
    span = res.until_s - res.warmup_s
    down = res.stations.loc["r1", "down_share"] * span
    in_window = (stops["time_s"] >= res.warmup_s).sum()
    assert down == pytest.approx(120.0 * in_window, abs=120.0 * 2)


def test_an_undetected_wrong_result_is_a_placement_defect(run_toml) -> None:
    """Correlated design faults that share their wrong value out-vote the correct version."""
    body = LINE.format(
        controller="urpp",
        urpp='design_fault_probability = 0.1\ndifficulty = "beta"\ndifficulty_concentration = 0.5\nshared_wrong_value = 1.0',
    )
    res = run_toml(body, until="4h")
    wrong = res.kpis["urpp_agreed_wrong"]
    assert wrong > 10
    parts = res.parts
    # every wrong motion put one defect into a board (no other defect source in this line)
    assert int(parts["defects"].sum()) == wrong
    assert res.digest() == run_toml(body, until="4h").digest()


@pytest.mark.parametrize(
    ("change", "field", "message"),
    [
        ("n_ports = 12", "urpp.n_ports", "expected a power of 2"),
        ("versions = 4", "urpp.versions", ""),
    ],
)
def test_invalid_urpp_tables_name_the_field(scenario, change: str, field: str, message: str) -> None:
    body = LINE.format(controller="urpp", urpp="").replace("n_ports = 16\nversions = 3", change)
    with pytest.raises(factory.ScenarioError) as err:
        scenario(body)
    assert err.value.field == field and message in err.value.message
    key = change.split(" = ")[0]
    assert err.value.line == 4 + [ln.split(" = ")[0] for ln in body.splitlines()].index(key) + 1


def test_a_urpp_controller_needs_the_urpp_table(scenario) -> None:
    body = LINE.format(controller="urpp", urpp="")
    body = body[: body.index("[urpp]")]
    with pytest.raises(factory.ScenarioError) as err:
        scenario(body)
    assert err.value.field == "stations[0].controller" and "no [urpp] table" in err.value.message
    head_lines = 4  # the [scenario] table the fixture puts first
    assert err.value.line == head_lines + body.splitlines().index('controller = "urpp"') + 1


@pytest.mark.timeout(300)
def test_on_the_bandit_line_a_faulty_node_is_diagnosed_and_reported_to_the_cell(root) -> None:
    """The Bandit robots controlled by a URPP with diagnosis: a permanent wrong-value fault of a
    node is declared by the diagnosis, its tasks move to a spare, the robots go on, and the
    cell controllers' status poll raises the alarm (the URPP's status, through the local I/O)."""
    text = (root / "scenarios" / "bandit.toml").read_text()
    text = text.replace(
        '[templates.robot]\nkind = "placer"\n', '[templates.robot]\nkind = "placer"\ncontroller = "urpp"\n'
    )
    text += '\n[urpp]\nn_ports = 16\nversions = 3\ndeadline = "5ms"\ndiagnosis = {}\n'
    scn = factory.loads_scenario(text, str(root / "scenarios" / "bandit.toml"))
    res = factory.run(
        scn,
        until="16m",  # the front robots are at work from about 5 minutes on
        warmup="0s",
        faults=[
            {
                "kind": "urpp-node",
                "target": "urpp/node/1",
                "at": "11m",
                "duration": "1h",
                "params": {"persistence": "permanent"},
            }
        ],
    )
    k = res.kpis
    assert k["urpp_detections"] >= 1 and k["urpp_false_accusations"] == 0
    assert k["urpp_reconfigurations"] >= 1
    # control cycles run when robots move, so a fault is found within the next few motions
    assert 0 < k["urpp_detection_latency_mean_s"] < 60 and k["urpp_reconfiguration_mean_s"] > 0
    # the robots kept working on agreed, correct results: no cycle was lost to the fault
    assert k["urpp_agreed_wrong"] == 0 and k["urpp_no_majority"] == 0 and k["urpp_deadline_miss"] == 0
    alarms = res.events[(res.events["kind"] == "alarm") & res.events["info"].str.startswith("urpp-node-declared")]
    assert len(alarms) >= 1 and set(alarms["info"]) == {"urpp-node-declared:urpp/node/1"}
    assert 660.0 < alarms["time_s"].min() <= 660.0 + 300.0 + 1.0  # the next 5-minute status poll
    f = res.faults.set_index("target")
    assert f.loc["urpp/node/1", "detected_by"] in set(alarms["entity"])


def test_node_fault_rates_are_scheduled_by_the_fault_framework(run_toml) -> None:
    body = LINE.format(
        controller="urpp",
        urpp='node = { transient_rate_per_s = 0.002, transient_mean_s = 5.0, effect = "omission" }',
    )
    res = run_toml(body, until="4h")
    faults = res.faults
    node_faults = res.events[res.events["kind"] == "urpp-node-fault"]
    # every node fault is an occurrence of the framework's schedule (fault log = event log)
    assert len(faults) == len(node_faults) > 100
    assert set(faults["kind"]) == {"urpp-node"} and faults["target"].str.match(r"urpp/node/\d+$").all()
    assert abs(faults["duration_s"].mean() / 5.0 - 1) < 4 / len(faults) ** 0.5

"""A cell controller's fieldbus (``io_latency``): every crossing to its devices takes time."""

from __future__ import annotations

from pathlib import Path

import pytest

import factory
from factory.scenario.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[2]

#: A saturated machine (2 s per part, parts every second) run by one cell controller.
SERVICE_S = 2.0


def _cell(latency_s: float | None, extra: str = "") -> factory.Scenario:
    latency = "" if latency_s is None else f"io_latency = {latency_s}"
    return factory.loads_scenario(
        f"""
[scenario]
name = "fieldbus"
until = "1h"
[[sources]]
name = "in"
part = "w"
interarrival = "1s"
to = "m1"
[[stations]]
name = "m1"
process = "{SERVICE_S}s"
buffer = 5
to = "out"
[[sinks]]
name = "out"
[[computers]]
name = "c1"
kind = "cell"
controls = ["m1"]
{latency}
{extra}
"""
    )


@pytest.mark.parametrize("latency_s", [0.0, 0.25, 0.5])
def test_each_part_waits_two_latencies_for_its_recipe(latency_s: float) -> None:
    # The station asks its controller for the recipe of every part: L up, L back. A saturated
    # station's cycle is S + 2 L, and it is starved (no instructions) 2 L of every cycle.
    res = factory.run(_cell(latency_s), events="none")
    cycle = SERVICE_S + 2 * latency_s
    assert abs(res.kpis["parts_out"] - 3600.0 / cycle) <= 1.0
    assert res.stations.loc["m1", "starved_share"] == pytest.approx(2 * latency_s / cycle, abs=2e-3)


def test_status_reports_go_out_two_latencies_after_their_timer() -> None:
    extra = 'status_every = "5m"\nreports_to = "a1"\n[[computers]]\nname = "a1"\nkind = "area"\ncells = ["c1"]\nreports_to = "c1"\n'
    res = factory.run(_cell(0.125, extra), events="none")
    sent = res.messages[(res.messages["type"] == "status-report") & (res.messages["source"] == "cim/c1")]["sent_s"]
    assert len(sent) == 11  # 5, 10, ..., 55 minutes
    assert list(sent) == pytest.approx([300.0 * k + 0.25 for k in range(1, 12)], abs=1e-9)


def test_a_crash_stops_the_devices_one_latency_later_and_a_restart_lets_them_go_one_later() -> None:
    fault = [{"kind": "computer-crash", "target": "cim/c1", "at": "10m", "duration": "2m"}]
    res = factory.run(_cell(0.5), faults=fault, events="full")
    ev = res.events
    crash = ev[(ev["kind"] == "crash") & (ev["entity"] == "cim/c1")]["time_s"].tolist()
    restart = ev[(ev["kind"] == "restart") & (ev["entity"] == "cim/c1")]["time_s"].tolist()
    fail = ev[(ev["kind"] == "fail") & (ev["info"] == "controller:c1")]["time_s"].tolist()
    repair = ev[(ev["kind"] == "repair") & (ev["info"] == "controller:c1")]["time_s"].tolist()
    assert crash == [600.0] and restart == [720.0]
    assert fail == [600.5] and repair == [720.5]


def test_no_latency_is_the_instantaneous_local_io() -> None:
    # io_latency = 0 builds no fieldbus at all: the same run, event for event, as before it existed
    model = factory.build(_cell(0.0), factory.Simulation())
    assert model.computers["c1"].fieldbus is None  # type: ignore[attr-defined]
    assert factory.run(_cell(None), events="none").digest() == factory.run(_cell(0.0), events="none").digest()
    assert factory.run(_cell(None), events="none").digest() != factory.run(_cell(1e-3), events="none").digest()


def test_a_negative_latency_is_a_scenario_error() -> None:
    with pytest.raises(ScenarioError, match="io_latency"):
        _cell(-0.1)

"""Conveyors: transit time, pitch, capacity, accumulation, stops."""

from __future__ import annotations

import pytest

import factory


def conveyor_line(accumulating: bool, process: str, arrivals: str, length: float = 10.0, extra: str = "") -> str:
    return f"""
[[sources]]
name = "in"
part = "p"
{arrivals}
to = "belt"
[[stations]]
name = "belt"
kind = "conveyor"
length_m = {length}
speed_m_per_s = 1.0
pitch_m = 1.0
accumulating = {"true" if accumulating else "false"}
to = "m"
{extra}
[[stations]]
name = "m"
process = "{process}"
buffer = 0
to = "out"
[[sinks]]
name = "out"
"""


def arrivals_at(*times: float) -> str:
    rows = ", ".join(f'{{ at = "{t}s" }}' for t in times)
    return f"schedule = [{rows}]"


def starts(res: factory.RunResult, entity: str = "cells/m/0") -> list[float]:
    e = res.events
    return e.loc[(e["kind"] == "start") & (e["entity"] == entity), "time_s"].tolist()


def test_capacity_and_transit_time_from_the_geometry() -> None:
    cfg = factory.cells.ConveyorConfig(name="c", length_m=5.0, speed_m_per_s=0.25, pitch_m=0.4, to="x")
    assert cfg.capacity == 12  # floor(5 / 0.4)
    assert cfg.transit_s == 20.0


@pytest.mark.parametrize("accumulating", [True, False])
def test_a_lone_part_takes_length_over_speed(run_toml, accumulating: bool) -> None:
    res = run_toml(conveyor_line(accumulating, "1s", arrivals_at(3.5)), until="100s")
    assert starts(res) == [13.5]


def test_accumulating_parts_queue_one_pitch_apart(run_toml) -> None:
    # parts enter at 0, 3, 6; machine 8 s. p0 reaches the end at 10 (machine 10-18);
    # p1 arrives at 13 and waits; p2 arrives at 16, one pitch behind p1, so it can
    # leave only one pitch time (1 s) after p1 left: max(16, 18 + 1) = 19 <= 26.
    res = run_toml(conveyor_line(True, "8s", arrivals_at(0, 3, 6)), until="100s")
    assert starts(res) == [10.0, 18.0, 26.0]
    # the conveyor is blocked while its head part waits: 13-18 and 19-26
    assert res.stations.loc["belt", "blocked_share"] == pytest.approx(12 / 100)


def test_non_accumulating_belt_stops_when_its_end_is_blocked(run_toml) -> None:
    # same arrivals; p1 reaches the end at 13 and the belt stops until 18; p2 (at
    # 7 m then) needs 3 more seconds of belt motion: it arrives at 21 and waits.
    res = run_toml(conveyor_line(False, "8s", arrivals_at(0, 3, 6)), until="100s")
    assert starts(res) == [10.0, 18.0, 26.0]
    assert res.stations.loc["belt", "blocked_share"] == pytest.approx(10 / 100)


@pytest.mark.parametrize(("accumulating", "on_belt"), [(True, 9), (False, 6)])
def test_a_blocked_end_fills_an_accumulating_belt_only(run_toml, accumulating: bool, on_belt: int) -> None:
    # 9 m belt (9 places), a part offered every 2 s, the machine takes one and then
    # holds it for 1000 s. Accumulating: the belt fills up to its 9 places.
    # Non-accumulating: the belt stops when p1 reaches the end at 11.3 s, with the
    # parts placed at 2.3, 4.3, 6.3, 8.3 and 10.3 on it; the last is one pitch from
    # the entrance, so one more fits (at 12.3 s), and then no pitch ever frees up.
    res = run_toml(
        conveyor_line(accumulating, "1000s", 'interarrival = "2s"\nfirst = "0.3s"', length=9.0),
        until="200s",
    )
    assert res.kpis["wip_end"] == 1 + on_belt


def test_saturated_belt_carries_one_part_per_pitch_time(run_toml) -> None:
    res = run_toml(
        conveyor_line(True, "0.5s", 'interarrival = "1e-6s"\nfirst = "0s"'),
        until="1000.5s",
        warmup="100.5s",
    )
    # speed / pitch = 1 part/s
    assert res.kpis["throughput_per_hour"] == pytest.approx(3600.0, rel=1e-3)
    assert res.stations.loc["belt", "mean_queue_len"] == pytest.approx(10.0, abs=0.05)


@pytest.mark.parametrize("accumulating", [True, False])
def test_a_failure_stops_the_belt(run_toml, accumulating: bool) -> None:
    # the belt fails at 6 s for 4 s: a part entering at 0 arrives at 14 instead of 10
    res = run_toml(
        conveyor_line(accumulating, "1s", arrivals_at(0), extra='failures = { ttf = "6s", ttr = "4s" }'),
        until="15s",
    )
    assert starts(res) == [14.0]
    assert res.stations.loc["belt", "down_share"] == pytest.approx(4 / 15)

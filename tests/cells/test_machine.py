"""Machines: blocking, parallel servers, setups, failures and their policies,
repair crews, maintenance and shifts — with deterministic times, so every
expectation below is worked out by hand."""

from __future__ import annotations

import pytest

import factory
from factory.cells import breakdown
from factory.reports import SHARE_COLUMNS

SATURATED = """
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
first = "0s"
to = "m1"
"""


def exits(res: factory.RunResult) -> list[float]:
    p = res.parts
    return sorted(p.loc[p["fate"] == "out", "left_s"].tolist())


def events(res: factory.RunResult, kind: str, entity: str | None = None) -> list[tuple[float, str]]:
    e = res.events
    e = e[e["kind"] == kind]
    if entity is not None:
        e = e[e["entity"] == entity]
    return list(zip(e["time_s"].tolist(), e["info"].tolist(), strict=True))


def test_blocking_after_service(run_toml) -> None:
    # m1 (1 s) feeds m2 (3 s) with no waiting room: m1 finishes and holds its part
    # until m2 takes it, so it is blocked 2 s of every 3 in steady state.
    res = run_toml(
        SATURATED
        + """
[[stations]]
name = "m1"
process = "1s"
buffer = 0
to = "m2"
[[stations]]
name = "m2"
process = "3s"
buffer = 0
to = "out"
[[sinks]]
name = "out"
""",
        until="3001s",
        warmup="1s",
    )
    st = res.stations
    assert st.loc["m1", "utilization"] == pytest.approx(1 / 3, abs=1e-9)
    assert st.loc["m1", "blocked_share"] == pytest.approx(2 / 3, abs=1e-9)
    assert st.loc["m2", "utilization"] == pytest.approx(1.0, abs=1e-9)
    # m2 completes at 4, 7, 10, ...: first part reaches m2 at t=1
    assert exits(res)[:3] == pytest.approx([4.0, 7.0, 10.0], abs=1e-5)
    # exits at 4, 7, ..., 2998 fall in the window [1 s, 3001 s)
    assert res.kpis["parts_out"] == 999


def test_parallel_servers(run_toml) -> None:
    res = run_toml(
        SATURATED
        + """
[[stations]]
name = "m1"
servers = 3
process = "3s"
buffer = 0
to = "out"
[[sinks]]
name = "out"
""",
        until="300.5s",
    )
    assert len(exits(res)) == 300
    assert res.stations.loc["m1", "utilization"] == pytest.approx(1.0, abs=1e-2)


def test_setup_when_the_part_type_changes(run_toml) -> None:
    # types alternate a, a, b, b, ...: a 5 s setup before every second part
    res = run_toml(
        """
[[sources]]
name = "in"
part = ["a", "a", "b", "b"]
interarrival = "1e-6s"
to = "m1"
[[stations]]
name = "m1"
process = "2s"
setup = "5s"
buffer = 0
to = "out"
[[sinks]]
name = "out"
""",
        until="100s",
    )
    # parts finish at 2, 4, (setup 4..9) 11, 13, (setup) 20, 22, ...
    assert exits(res)[:6] == pytest.approx([2.0, 4.0, 11.0, 13.0, 20.0, 22.0], abs=1e-5)
    assert res.stations.loc["m1", "setup_share"] == pytest.approx(50 / 100, abs=0.06)


LINE = """
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
first = "0s"
limit = 6
to = "m1"
[[stations]]
name = "m1"
process = "10s"
to = "out"
failures = {{ ttf = "14s", ttr = "5s", policy = "{policy}" }}
[[sinks]]
name = "out"
"""


@pytest.mark.parametrize(
    ("policy", "expected"),
    [
        # failures at 14, 33, 52, 71, 90 (ttf counted from the end of each repair)
        # resume: part 1 10-14 + 19-25; part 2 25-33 + 38-40; part 3 40-50; part 4 50-52 + 57-65; ...
        ("resume", [10.0, 25.0, 40.0, 50.0, 65.0, 80.0]),
        # restart: part 1 10-14 lost, 19-29; part 2 29-33 lost, 38-48; part 3 48-52 lost, 57-67; ...
        ("restart", [10.0, 29.0, 48.0, 67.0, 86.0, 105.0]),
        # scrap: part 1 scrapped at 14; part 2 19-29; part 3 scrapped at 33; part 4 38-48; part 5 at 52
        ("scrap", [10.0, 29.0, 48.0]),
    ],
)
def test_failure_policies(run_toml, policy: str, expected: list[float]) -> None:
    res = run_toml(LINE.format(policy=policy), until="200s")
    assert exits(res) == pytest.approx(expected, abs=1e-4)
    fails = [t for t, _ in events(res, "fail", "cells/m1/0")]
    assert fails[:3] == pytest.approx([14.0, 33.0, 52.0], abs=1e-4)
    if policy == "scrap":
        assert res.kpis["parts_scrapped"] == 3
        scrapped = res.parts[res.parts["fate"] == "scrap"]
        assert sorted(scrapped["left_s"].round(4).tolist()) == [14.0, 33.0, 52.0]


def test_busy_clock_counts_only_working_time(run_toml) -> None:
    # arrivals every 20 s, 10 s of work each: busy 10 s of every 20. A 14 s busy-time
    # ttf expires 4 s into the second part (t = 24), not at t = 14.
    res = run_toml(
        """
[[sources]]
name = "in"
part = "p"
interarrival = "20s"
first = "0s"
to = "m1"
[[stations]]
name = "m1"
process = "10s"
to = "out"
failures = { ttf = "14s", ttr = "5s", clock = "busy" }
[[sinks]]
name = "out"
""",
        until="100s",
    )
    fails = [t for t, _ in events(res, "fail", "cells/m1/0")]
    # part 1: 20-24, down 24-29, 29-35; the clock restarts at 29 with 14 s:
    # 6 s (29-35) + 8 s of part 2 (40-48) -> fails at 48, down 48-53, ends 55;
    # then 2 s (53-55) + 10 s (60-70) + 2 s of part 4 (80-82) -> 82
    assert fails[:3] == pytest.approx([24.0, 48.0, 82.0])
    assert exits(res)[:4] == pytest.approx([10.0, 35.0, 55.0, 70.0])


def test_shared_repair_crew_makes_the_second_machine_wait(run_toml) -> None:
    res = run_toml(
        """
[crews.maint]
size = 1
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
to = { m1 = 0.5, m2 = 0.5 }
[[stations]]
name = "m1"
process = "1000s"
buffer = 0
to = "out"
failures = { ttf = "100s", ttr = "10s", crew = "maint" }
[[stations]]
name = "m2"
process = "1000s"
buffer = 0
to = "out"
failures = { ttf = "100s", ttr = "10s", crew = "maint" }
[[sinks]]
name = "out"
""",
        until="150s",
    )
    st = res.stations
    # both fail at 100; m1 repaired 100-110; m2 waits 100-110, repaired 110-120
    assert st.loc["m1", "down_repair_share"] == pytest.approx(10 / 150)
    assert st.loc["m1", "down_waiting_share"] == pytest.approx(0.0)
    assert st.loc["m2", "down_waiting_share"] == pytest.approx(10 / 150)
    assert st.loc["m2", "down_repair_share"] == pytest.approx(10 / 150)
    assert [t for t, _ in events(res, "repair")] == [110.0, 120.0]


def test_without_a_crew_repairs_start_at_once(run_toml) -> None:
    res = run_toml(
        """
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
to = { m1 = 0.5, m2 = 0.5 }
[[stations]]
name = "m1"
process = "1000s"
buffer = 0
to = "out"
failures = { ttf = "100s", ttr = "10s" }
[[stations]]
name = "m2"
process = "1000s"
buffer = 0
to = "out"
failures = { ttf = "100s", ttr = "10s" }
[[sinks]]
name = "out"
""",
        until="150s",
    )
    assert [t for t, _ in events(res, "repair")] == [110.0, 110.0]


def test_maintenance_waits_for_the_operation_in_hand(run_toml) -> None:
    # maintenance due at 25 s while a part runs 20-30: it starts at 30 and lasts 7 s
    res = run_toml(
        """
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
first = "0s"
to = "m1"
[[stations]]
name = "m1"
process = "10s"
buffer = 0
to = "out"
maintenance = { every = "100s", first = "25s", duration = "7s" }
[[sinks]]
name = "out"
""",
        until="100s",
    )
    m = events(res, "maintenance", "cells/m1/0")
    assert m[:2] == [(30.0, "start"), (37.0, "end")]
    assert exits(res)[:4] == pytest.approx([10.0, 20.0, 30.0, 47.0])
    assert res.stations.loc["m1", "scheduled_down_share"] == pytest.approx(7 / 100)


def test_shifts_pause_work_and_resume_it(run_toml) -> None:
    # works 0-8h of each day; a 3 h job started at 6 h pauses at 8 h and resumes next day
    res = run_toml(
        """
[calendars.day]
work = [["0h", "8h"]]
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
first = "0s"
to = "m1"
[[stations]]
name = "m1"
process = "3h"
buffer = 0
calendar = "day"
to = "out"
[[sinks]]
name = "out"
""",
        until="55h",
    )
    h = 3600.0
    # 0-3, 3-6, 6-8 + 24-25 -> 25h, 25-28, 28-31, 31-32 + 48-50 -> 50h, 50-53
    assert exits(res) == pytest.approx([3 * h, 6 * h, 25 * h, 28 * h, 31 * h, 50 * h, 53 * h])
    # off 8-24 h and 32-48 h
    assert res.stations.loc["m1", "off_shift_share"] == pytest.approx(32 / 55)


def test_injected_breakdown_uses_the_same_mechanism(scenario) -> None:
    scn = scenario(
        LINE.replace('failures = {{ ttf = "14s", ttr = "5s", policy = "{policy}" }}\n', ""),
        until="200s",
    )
    sim = factory.Simulation(0, events="full")
    model = factory.build(scn, sim)
    server = model.node("m1").servers[0]

    def inject():
        yield sim.timeout(15.0)
        breakdown(server, 5.0, mode="injected", policy="resume")

    sim.process(inject())
    sim.run(200.0)
    sim.finish()
    out = sorted(t for t, k in zip(sim.recorder.parts.left_s, sim.recorder.parts.fate, strict=True) if k == "out")
    assert out[:3] == pytest.approx([10.0, 25.0, 35.0])
    kinds = [(t, k, i) for t, k, e, _, i in sim.recorder.events() if e == "cells/m1/0" and k in ("fail", "repair")]
    assert kinds == [(15.0, "fail", "injected"), (20.0, "repair", "injected")]


def test_states_sum_to_one_for_every_station(run_toml) -> None:
    res = run_toml(
        """
[crews.c]
size = 1
[calendars.shift]
work = [["0h", "16h"]]
[[sources]]
name = "in"
part = ["a", "b"]
interarrival = { dist = "exponential", mean = "50s" }
to = "m1"
[[stations]]
name = "m1"
servers = 2
process = { dist = "exponential", mean = "70s" }
setup = "10s"
buffer = 3
to = "m2"
failures = [{ ttf = { dist = "exponential", mean = "2h" }, ttr = { dist = "exponential", mean = "10m" }, crew = "c" },
            { name = "jam", ttf = { dist = "exponential", mean = "1h" }, ttr = "1m", clock = "busy", policy = "restart" }]
maintenance = { every = "8h", duration = "30m", crew = "c" }
[[stations]]
name = "m2"
process = { dist = "exponential", mean = "40s" }
buffer = 0
calendar = "shift"
to = "out"
failures = { ttf = { dist = "exponential", mean = "3h" }, ttr = { dist = "exponential", mean = "20m" }, crew = "c", policy = "scrap" }
[[sinks]]
name = "out"
""",
        until="5d",
        warmup="12h",
    )
    for name in ("m1", "m2"):
        row = res.stations.loc[name, list(SHARE_COLUMNS)]
        assert float(row.sum()) == pytest.approx(1.0, abs=1e-9)
        assert (row >= -1e-12).all()
    st = res.stations
    # off shift 16-24 h each day: 40 h of the 108 h window; a failure during the night
    # books down time instead (down states take precedence over off-shift)
    night = 40 / 108
    assert st.loc["m2", "off_shift_share"] <= night + 1e-9
    assert st.loc["m2", "off_shift_share"] + st.loc["m2", "down_share"] >= night - 1e-9
    assert st.loc["m1", "blocked_share"] > 0 and st.loc["m1", "scheduled_down_share"] > 0


def test_restart_after_resume_restarts_the_whole_operation(scenario) -> None:
    # one 10 s job; a resume-policy stop at 4 s (2 s) and a restart-policy stop at 8 s
    # (1 s): 4 s done, resume at 6 with 6 s left, at 8 restart from scratch at 9 -> 19 s
    scn = scenario(
        """
[[sources]]
name = "in"
part = "p"
schedule = [{ at = "0s" }]
to = "m1"
[[stations]]
name = "m1"
process = "10s"
to = "out"
[[sinks]]
name = "out"
""",
        until="100s",
    )
    sim = factory.Simulation(0, events="full")
    model = factory.build(scn, sim)
    server = model.node("m1").servers[0]

    def inject():
        yield sim.timeout(4.0)
        breakdown(server, 2.0, mode="a", policy="resume")
        yield sim.timeout(4.0)
        breakdown(server, 1.0, mode="b", policy="restart")

    sim.process(inject())
    sim.run(100.0)
    sim.finish()
    out = [t for t, f in zip(sim.recorder.parts.left_s, sim.recorder.parts.fate, strict=True) if f == "out"]
    assert out == pytest.approx([19.0])


def test_calendar_off_periods_and_working_share() -> None:
    from factory.cells import CalendarConfig

    cal = CalendarConfig(period=86400.0, work=[(6 * 3600.0, 14 * 3600.0), (14 * 3600.0, 22 * 3600.0)])
    assert cal.off_periods() == [(0.0, 6 * 3600.0), (22 * 3600.0, 86400.0)]
    assert cal.working_share() == pytest.approx(16 / 24)

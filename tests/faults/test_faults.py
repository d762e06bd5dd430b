"""The fault framework: specs, targets by glob, schedules, each kind's effect, detection."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from support import PLACER_TWO_BOARDS, down_intervals

import factory
from factory.faults import FAULT_KINDS, FaultKind, FaultSpec, matches, register_fault_kind

LINE = """
[crews.fitters]
size = 1
[[sources]]
name = "in"
part = "w"
interarrival = {{ dist = "exponential", mean = "60s" }}
to = "m1"
[[stations]]
name = "m1"
process = {{ dist = "exponential", mean = "40s" }}
{m1}
to = "m2"
[[stations]]
name = "m2"
process = {{ dist = "exponential", mean = "20s" }}
to = "out"
[[sinks]]
name = "out"
{faults}
"""


def test_globs_match_whole_segments() -> None:
    assert matches("cells/R*", "cells/R07")
    assert not matches("cells/R*", "cells/R07/feeders/A")
    assert matches("cells/*/feeders/*", "cells/R07/feeders/A")
    assert matches("cells/R07", "cells/R07") and not matches("cells/R0", "cells/R07")


def test_a_kind_without_a_target_class_is_refused() -> None:
    # (each registered kind's effect is checked in test_fault_effects.py)
    with pytest.raises(ValueError, match="unknown target class"):

        @register_fault_kind
        class Nothing(FaultKind):
            name = "nothing"
            target = "nowhere"

    assert "nothing" not in FAULT_KINDS


def test_an_injected_breakdown_is_the_sampled_failure_mechanism(run_toml) -> None:
    """Fixed failures (1 h up, 10 min repair, scrap the part in process) sampled by the core
    and the same schedule injected as a fault give the same parts and station states."""
    sampled = run_toml(
        LINE.format(
            m1='failures = { ttf = "1h", ttr = "10m", policy = "scrap" }',
            faults="",
        ),
        until="2d",
        seed=5,
    )
    injected = run_toml(
        LINE.format(
            m1="",
            faults='[[faults]]\nkind = "station-breakdown"\ntarget = "cells/m1"\nat = "1h"\n'
            'every = "1h"\nduration = "10m"\nparams = { policy = "scrap" }',
        ),
        until="2d",
        seed=5,
    )
    assert injected.kpis["parts_scrapped"] > 10  # the policy really applied
    pd.testing.assert_frame_equal(sampled.parts, injected.parts)
    cols = ["utilization", "starved_share", "blocked_share", "down_share", "parts_out", "parts_scrapped"]
    pd.testing.assert_frame_equal(sampled.stations[cols], injected.stations[cols])
    # starts at 1 h + k (1 h + 10 min) before 2 d, each logged as a fault with its end
    assert len(injected.faults) == math.floor((2 * 86400 - 3600) / 4200) + 1
    assert injected.faults["start_s"].iloc[:3].tolist() == [3600.0, 7800.0, 12000.0]
    assert (injected.faults["end_s"] - injected.faults["start_s"]).dropna().eq(600.0).all()


def test_a_breakdown_waits_for_its_crew(run_toml) -> None:
    # both machines break at 1 h; one fitter repairs m1 (10 min) then m2 (10 min)
    res = run_toml(
        LINE.format(
            m1="",
            faults='[[faults]]\nkind = "station-breakdown"\ntarget = "cells/m*"\nat = "1h"\n'
            'duration = "10m"\nparams = { crew = "fitters" }',
        ),
        until="3h",
    )
    f = res.faults.set_index("target")
    assert list(f.index) == ["cells/m1", "cells/m2"]
    assert f.loc["cells/m1", "end_s"] == 3600.0 + 600.0
    assert f.loc["cells/m2", "end_s"] == 3600.0 + 1200.0
    st = res.stations
    span = 3 * 3600.0
    assert st.loc["m1", "down_share"] * span == pytest.approx(600.0, abs=1e-6)
    assert st.loc["m2", "down_share"] * span == pytest.approx(1200.0, abs=1e-6)
    assert st.loc["m2", "down_waiting_share"] * span == pytest.approx(600.0, abs=1e-6)


def test_recurring_faults_are_common_random_numbers(run_toml) -> None:
    """A random fault on m1 draws the same times with or without another fault elsewhere."""
    one = '[[faults]]\nname = "m1-random"\nkind = "station-breakdown"\ntarget = "cells/m1"\nevery = { dist = "exponential", mean = "3h" }\nduration = { dist = "exponential", mean = "10m" }'
    two = one + '\n[[faults]]\nkind = "station-breakdown"\ntarget = "cells/m2"\nat = "5h"\nduration = "1h"'
    a = run_toml(LINE.format(m1="", faults=one), until="2d", seed=9)
    b = run_toml(LINE.format(m1="", faults=two), until="2d", seed=9)
    fa = a.faults[a.faults["target"] == "cells/m1"][["start_s", "duration_s"]].reset_index(drop=True)
    fb = b.faults[b.faults["target"] == "cells/m1"][["start_s", "duration_s"]].reset_index(drop=True)
    pd.testing.assert_frame_equal(fa, fb)
    # and the up times are exponential with the stated mean (1 - 1/e of them below it)
    c = run_toml(LINE.format(m1="", faults=one), until="200d", seed=9, events="none")
    ups = c.faults["start_s"].to_numpy()[1:] - c.faults["end_s"].to_numpy()[:-1]
    assert len(ups) > 1000
    assert abs(ups.mean() / 10800.0 - 1.0) < 4 / math.sqrt(len(ups))
    assert abs((ups < 10800.0).mean() - (1 - math.exp(-1))) < 4 * math.sqrt(0.23 / len(ups))


def test_a_trigger_starts_a_fault_when_an_event_is_logged(run_toml) -> None:
    body = LINE.format(
        m1="",
        faults='[[faults]]\nkind = "station-breakdown"\ntarget = "cells/m1"\nat = "2h"\nduration = "30m"\n'
        '[[faults]]\nname = "knock-on"\nkind = "station-breakdown"\ntarget = "cells/m2"\n'
        'trigger = { event = "fail", entity = "cells/m1/*", delay = "5m" }\nduration = "15m"',
    )
    res = run_toml(body, until="5h")
    f = res.faults.set_index("fault")
    assert f.loc["knock-on", "start_s"] == 7200.0 + 300.0
    assert f.loc["knock-on", "end_s"] == 7200.0 + 300.0 + 900.0
    assert len(res.faults) == 2  # the trigger fires once (count defaults to 1)


def test_a_feeder_jam_starves_the_robot_until_it_is_cleared(run_toml) -> None:
    body = (
        PLACER_TWO_BOARDS
        + """[[faults]]
kind = "feeder-jam"
target = "cells/r1/feeders/B"
at = "99s"
duration = "50s"
"""
    )
    res = run_toml(body, until="400s")
    out = sorted(res.parts.loc[res.parts["fate"] == "out", "left_s"])
    # board 1: 2 s + 5 x 1 s; board 2 places its 3 A by 105 s, waits for B until 149 s, then 2 s
    assert out == pytest.approx([7.0, 151.0])
    comp = res.components
    b = comp[(comp["part_number"] == "B") & (comp["time_s"] > 50)]
    assert b["time_s"].min() >= 149.0
    assert res.feeders.set_index("feeder").loc["cells/r1/feeders/B", "jams"] == 1
    # productive 7 s per board; all else starved, including the 44 s waiting for the jammed B
    assert res.stations.loc["r1", "utilization"] * 400 == pytest.approx(14.0, abs=1e-9)
    assert res.stations.loc["r1", "starved_share"] * 400 == pytest.approx(386.0, abs=1e-9)


def test_a_conveyor_stop_holds_the_parts_on_the_belt(run_toml) -> None:
    body = """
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
[[faults]]
kind = "conveyor-stop"
target = "cells/belt"
at = "5s"
duration = "30s"
"""
    res = run_toml(body, until="200s")
    left = res.parts.loc[res.parts["fate"] == "out", "left_s"].tolist()
    assert left == pytest.approx([20.0 + 30.0])  # 20 s of belt motion plus the 30 s stop
    assert res.stations.loc["belt", "down_share"] * 200 == pytest.approx(30.0, abs=1e-9)


def test_spec_errors_name_the_field() -> None:
    with pytest.raises(factory.ScenarioError, match=r"faults\[0\]\.trigger"):
        factory.run(
            "scenarios/two_machines.toml",
            until="1h",
            warmup=0,
            faults=[
                {
                    "kind": "station-breakdown",
                    "target": "cells/m1",
                    "at": "1h",
                    "trigger": {"event": "fail"},
                    "duration": "1m",
                }
            ],
        )
    assert (
        FaultSpec.model_validate(
            {"kind": "link-cut", "target": "network/x", "every": "1h", "duration": "1m"}
        ).occurrences
        == math.inf
    )


@pytest.mark.timeout(300)
def test_faults_on_the_bandit_line_have_their_effects_and_are_detected(root) -> None:
    scn = factory.load_scenario(root / "scenarios" / "bandit.toml")
    res = factory.run(
        scn,
        until="3h",
        faults=[
            # 20 min: found by the next 5-minute status poll of its cell controller
            {"kind": "station-breakdown", "target": "cells/R01", "at": "1h", "duration": "20m"},
            # 1 min between two polls (at 1h05m and 1h10m): nobody notices
            {"kind": "station-breakdown", "target": "cells/R02", "at": "1h6m", "duration": "1m"},
            {"kind": "computer-crash", "target": "cim/c-f2", "at": "2h", "duration": "30m"},
            {"kind": "link-cut", "target": "network/backbone-mes", "at": "1h30m", "duration": "10m"},
        ],
    )
    f = res.faults.set_index("target")
    assert f.loc["cells/R01", "detected_by"] == "cim/front"
    assert 3600.0 < f.loc["cells/R01", "detected_s"] <= 3600.0 + 300.0 + 1.0
    assert math.isnan(f.loc["cells/R02", "detected_s"])
    # the crashed cell controller falls silent; its area notices within 3 status periods
    assert f.loc["cim/c-f2", "detected_by"] == "cim/front"
    assert 7200.0 + 600.0 <= f.loc["cim/c-f2", "detected_s"] <= 7200.0 + 900.0
    crashes = res.computers.set_index("computer")
    assert crashes.loc["c-f2", "crashes"] == 1
    assert crashes.loc["c-f2", "down_s"] == 1800.0
    # its devices were down for exactly the crash: the servers of the devices c-f2 controls (its
    # local I/O stops them, failure mode controller:c-f2) are booked down-in-repair from the crash
    # at 2 h to the restart at 2 h 30 min, and down at no other time of the 3 h
    ev = res.events
    assert ev.loc[(ev["kind"] == "crash") & (ev["entity"] == "cim/c-f2"), "time_s"].tolist() == [7200.0]
    assert ev.loc[(ev["kind"] == "restart") & (ev["entity"] == "cim/c-f2"), "time_s"].tolist() == [9000.0]
    (cell,) = [c for c in scn.computers if c.name == "c-f2"]
    servers = [f"cells/{d}/{i}" for d in cell.controls for i in range(int(res.stations.loc[d, "servers"]))]
    assert len(servers) == 3  # R04, R05, R06
    for server in servers:
        assert down_intervals(ev, server, res.until_s) == [(7200.0, 9000.0)], server
    by_crash = ev[ev["info"] == "controller:c-f2"]
    assert sorted(by_crash.loc[by_crash["kind"] == "fail", "entity"]) == servers
    assert sorted(by_crash.loc[by_crash["kind"] == "repair", "entity"]) == servers
    assert set(by_crash["time_s"]) == {7200.0, 9000.0}
    for d in cell.controls:  # the 30 min down of the 2 h window after the 1 h warm-up
        assert res.stations.loc[d, "down_share"] * (res.until_s - res.warmup_s) == pytest.approx(1800.0, rel=1e-12)
    # messages to the MES sent during the cut arrive only after it is restored
    m = res.messages
    to_mes = m[(m["dest"] == "cim/mes") & (m["sent_s"] > 5400.0 + 1) & (m["sent_s"] < 6000.0 - 1)]
    delivered = to_mes["delivered_s"].dropna()
    assert len(delivered) > 10 and (delivered >= 6000.0).all()
    assert res.kpis["faults_injected"] == 4 and res.kpis["faults_detected"] == 2


def test_no_fault_no_change(root) -> None:
    """A schedule whose only fault starts after the horizon changes nothing but the log of it."""
    base = factory.run(root / "scenarios" / "two_machines.toml", until="5h", warmup=0, seed=3)
    late = factory.run(
        root / "scenarios" / "two_machines.toml",
        until="5h",
        warmup=0,
        seed=3,
        faults=[{"kind": "station-breakdown", "target": "cells/m1", "at": "6h", "duration": "1m"}],
    )
    assert base.digest() == late.digest()
    assert late.faults.empty
    assert np.isnan(late.kpis["fault_detect_mean_s"])


def test_a_trigger_without_entity_fires_on_any_and_counts(run_toml) -> None:
    body = LINE.format(
        m1='failures = { ttf = { dist = "exponential", mean = "2h" }, ttr = "10m" }',
        faults='[[faults]]\nname = "after-any-repair"\nkind = "station-breakdown"\ntarget = "cells/m2"\n'
        'trigger = { event = "repair" }\ncount = 3\nduration = "1m"',
    )
    res = run_toml(body, until="2d")
    repairs = res.events[(res.events["kind"] == "repair") & res.events["entity"].str.startswith("cells/m1/")]
    first = float(repairs["time_s"].iloc[0])
    # the first repair of m1 starts it; then the repair ending each 1-minute fault of m2
    # is itself a repair event, so the next follows it, until count = 3 is reached
    assert res.faults["start_s"].tolist() == pytest.approx([first, first + 60.0, first + 120.0], abs=1e-9)


def test_several_occurrences_need_a_recurrence(scenario) -> None:
    with pytest.raises(factory.ScenarioError, match=r"faults\[0\]\.count: more than one occurrence"):
        scenario(
            LINE.format(
                m1="",
                faults='[[faults]]\nkind = "station-breakdown"\ntarget = "cells/m1"\nat = "1h"\ncount = 2\nduration = "1m"',
            )
        )

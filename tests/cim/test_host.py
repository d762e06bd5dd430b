"""The flexible cell's control system: vision computer -> host -> feeding robot, over the bus."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from support import down_intervals

import factory

ROOT = Path(__file__).resolve().parents[2]
CELL = ROOT / "scenarios" / "flexible_cell.toml"


def run(until: str = "8h", overrides: tuple[str, ...] = (), seed: int = 1) -> factory.RunResult:
    scn = factory.load_scenario(CELL, list(overrides))
    return factory.run(scn, seed=seed, until=until, events="full")


def test_the_robot_picks_a_part_only_after_the_host_was_told_what_it_is() -> None:
    res = run()
    ev = res.events
    inspected = ev[(ev["kind"] == "inspect") & (ev["info"] != "unrecognised")]
    msgs = res.messages[res.messages["type"] == "quality-result"].sort_values("seq")
    # one recognition message per inspection, sent at the inspection, in the same order
    recognised = ev[ev["kind"] == "inspect"]
    assert len(msgs) == len(recognised)
    assert (msgs["sent_s"].to_numpy() == recognised["time_s"].to_numpy()).all()
    delivered = dict(zip(recognised["part"], msgs["delivered_s"], strict=True))
    starts = ev[(ev["kind"] == "start") & (ev["entity"] == "cells/feeding_robot/0")]
    checked = 0
    for pid, t in zip(starts["part"], starts["time_s"], strict=True):
        if pid in delivered and pid in set(inspected["part"]):
            assert t >= delivered[pid] > 0
            checked += 1
    assert checked > 100
    assert (msgs["status"] == "delivered").all()
    assert msgs["latency_s"].min() > 0


def test_program_changes_are_changeovers() -> None:
    # kits come as housing, board, cover: almost every pick needs another program
    res = run()
    setup = res.stations.loc["feeding_robot", "setup_share"]
    picks = res.stations.loc["feeding_robot", "parts_out"]
    assert setup * res.kpis["observed_s"] == pytest.approx(picks * 0.8, rel=0.05)
    same = run(overrides=("programs[0].load=0", "programs[1].load=0", "programs[2].load=0"))
    assert same.stations.loc["feeding_robot", "setup_share"] == 0.0


def test_without_the_host_the_cell_would_not_know_the_parts() -> None:
    # with no vision computer, the host never hears of recognised parts: only the
    # ones identified by hand are picked, and the feeding robot soon stalls
    scn = factory.load_scenario(CELL)
    text = CELL.read_text().replace('reports_to = "host"', 'reports_to = "vision_pc"')
    res = factory.run(factory.loads_scenario(text), until="2h", events="none")
    assert res.kpis["parts_out"] < 5
    assert scn is not None


def test_a_host_crash_stops_its_devices_and_it_catches_up_after() -> None:
    crash = 'crashes = { ttf = { dist = "fixed", value = "2h" }, ttr = { dist = "fixed", value = "10m" } }'
    text = CELL.read_text().replace(
        'crashes = { ttf = { dist = "exponential", mean = "500h" }, ttr = { dist = "exponential", mean = "15m" } }',
        crash,
    )
    res = factory.run(factory.loads_scenario(text), seed=2, until="8h", events="full")
    ev = res.events
    assert ev.loc[ev["kind"] == "crash", "time_s"].tolist() == [7200.0, 14400.0 + 600.0, 21600.0 + 1200.0]
    fails = ev[(ev["kind"] == "fail") & (ev["info"] == "controller:host")]
    assert set(fails["entity"]) == {"cells/feeding_robot/0", "cells/identify/0"}
    # the devices were down exactly while the host was: each of their servers is down from each
    # crash to the restart 10 min later and at no other time (3 x 10 min of the 7.5 h window)
    restarts = ev.loc[ev["kind"] == "restart", "time_s"].tolist()
    assert restarts == [7200.0 + 600.0, 15000.0 + 600.0, 22800.0 + 600.0]
    crashes = list(zip(ev.loc[ev["kind"] == "crash", "time_s"].tolist(), restarts, strict=True))
    for device in ("feeding_robot", "identify"):
        assert down_intervals(ev, f"cells/{device}/0", res.until_s) == crashes, device
        down = res.stations.loc[device, "down_share"] * res.kpis["observed_s"]
        assert down == pytest.approx(3 * 600.0, rel=1e-12)
    # what the vision computer sent during a crash was lost, then sent again
    lost_or_resent = res.messages[(res.messages["type"] == "quality-result") & (res.messages["dest"] == "cim/host")]
    assert len(lost_or_resent) > len(ev[ev["kind"] == "inspect"])
    # and the cell keeps producing: no part waits forever for its identification
    assert res.kpis["throughput_per_hour"] > 35
    comp = res.computers.set_index("computer")
    assert comp.loc["host", "crashes"] == 3 and comp.loc["host", "down_s"] == pytest.approx(1800.0)


def test_messages_and_computers_are_saved(tmp_path: Path) -> None:
    res = run(until="2h")
    res.save(tmp_path)
    msgs = pd.read_parquet(tmp_path / "messages.parquet")
    assert len(msgs) == len(res.messages) and set(msgs["type"]) == {"quality-result"}
    comps = pd.read_csv(tmp_path / "computers.csv")
    assert set(comps["computer"]) == {"host", "vision_pc"}
    by_type = res.summary()["messages_by_type"]
    assert by_type[0]["type"] == "quality-result" and by_type[0]["dropped"] == 0
    assert res.kpis["messages_sent"] == by_type[0]["sent"] > 0


def test_digest_is_deterministic_with_the_control_system() -> None:
    assert run(until="3h").digest() == run(until="3h").digest()
    assert run(until="3h").digest() != run(until="3h", seed=2).digest()

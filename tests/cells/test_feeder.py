"""Bowl feeders: feed rate, orientation efficiency, jams and hopper refills."""

from __future__ import annotations

import math

import pytest


def feeder(extra: str = "", eff: float = 1.0, rate: float = 60.0) -> str:
    # a robot that picks from the track far faster than the feeder feeds
    return f"""
[[stations]]
name = "bowl"
kind = "bowl_feeder"
part = "screw"
feed_rate_per_min = {rate}
orientation_efficiency = {eff}
track = 5
{extra}
[[stations]]
name = "r"
kind = "robot"
cycle = "0.01s"
picks = [{{ part = "screw", from = "bowl" }}]
to = "out"
[[sinks]]
name = "out"
"""


def test_feed_rate_without_losses(run_toml) -> None:
    res = run_toml(feeder(), until="1000.5s")
    assert res.kpis["parts_out"] == 1000  # one part per second, each picked at once


def test_orientation_efficiency_scales_the_rate(run_toml) -> None:
    # oriented parts need a geometric number of gate passes, mean 1 / E
    eff, hours = 0.4, 20
    res = run_toml(feeder(eff=eff), until=f"{hours}h", seed=3, events="none")
    n = res.kpis["parts_out"]
    expected = eff * 60 * 60 * hours
    # count of a renewal process: var ~ n * cv^2 with cv^2 = 1 - E of the geometric passes
    sd = math.sqrt(expected * (1 - eff))
    assert abs(n - expected) < 4 * sd


def test_jams_take_the_feeder_down(run_toml) -> None:
    # feeding time between jams exponential(mean 10 min), 1 min to clear:
    # availability 10/11 of the time feeding. Over 200 h there are ~1090 jams; the
    # down share's standard error is about (1/11) (10/11) / sqrt(1090) = 0.0025.
    res = run_toml(feeder('jams = { mtbj = "10m", clear = "1m" }', rate=6.0), until="200h", seed=5, events="none")
    down = res.stations.loc["bowl", "down_share"]
    assert down == pytest.approx(1 / 11, abs=4 * 0.0025)
    assert res.kpis["throughput_per_hour"] == pytest.approx(360 * (1 - down), rel=1e-3)


def test_hopper_refill_cycle(run_toml) -> None:
    # 100 parts feed in 100 s, then the hopper is empty: a 60 s refill, and so on
    res = run_toml(feeder('hopper = { capacity = 100, reorder_at = 0, refill = "60s" }'), until="1600.5s")
    assert res.kpis["parts_out"] == 1000
    assert res.stations.loc["bowl", "starved_share"] == pytest.approx(600 / 1600.5, abs=1e-3)
    assert res.stations.loc["bowl", "refills"] == 10


def test_early_reorder_keeps_the_feeder_going(run_toml) -> None:
    res = run_toml(feeder('hopper = { capacity = 100, reorder_at = 70, refill = "20s" }'), until="1000.5s")
    assert res.kpis["parts_out"] == 1000
    assert res.stations.loc["bowl", "starved_share"] == 0.0


def test_a_full_track_blocks_the_feeder(run_toml) -> None:
    res = run_toml(feeder().replace('cycle = "0.01s"', 'cycle = "4s"'), until="4000s", warmup="100s")
    assert res.stations.loc["bowl", "blocked_share"] == pytest.approx(0.75, abs=0.01)
    assert res.kpis["throughput_per_hour"] == pytest.approx(900, rel=0.01)


def test_oriented_rate_is_boothroyds_e_times_f() -> None:
    from factory.cells import BowlFeederConfig

    cfg = BowlFeederConfig(name="b", part="s", feed_rate_per_min=120.0, orientation_efficiency=0.25)
    assert cfg.oriented_rate_per_s == pytest.approx(0.5)

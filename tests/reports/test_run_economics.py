"""The `[economics]` table of a scenario: the seed's robot economics valued with a simulated run."""

from __future__ import annotations

from fractions import Fraction

import pytest

import factory

LINE = """
[[sources]]
name = "in"
part = "w"
interarrival = {{ dist = "exponential", mean = "60s" }}
to = "robot"
[[stations]]
name = "robot"
kind = "machine"
process = {{ dist = "exponential", mean = "40s" }}
{failures}
to = "out"
[[sinks]]
name = "out"
[economics]
investment = 72000
life_years = 8
labor_rate = 20.0
upkeep_rate = 6.0
days_per_year = 250
{extra}
"""


def test_a_reliable_robot_reproduces_the_seeds_tables(run_toml) -> None:
    one = run_toml(LINE.format(failures="", extra="shifts_per_day = 1"), until="8h", events="none")
    two = run_toml(LINE.format(failures="", extra="shifts_per_day = 2"), until="8h", events="none")
    # Table 1 / Table 2: S = L - (D + E), ROI = S / I, payback = I / (L - E)
    assert one.kpis["annual_savings"] == 19000.0 and two.kpis["annual_savings"] == 47000.0
    assert one.kpis["roi_percent"] == pytest.approx(float(Fraction(19000, 72000) * 100), rel=1e-15)
    assert two.kpis["roi_percent"] == pytest.approx(float(Fraction(47000, 72000) * 100), rel=1e-15)
    assert one.kpis["payback_years"] == pytest.approx(72000 / (14 * 2000), rel=1e-15)
    assert two.kpis["payback_years"] == pytest.approx(72000 / (14 * 4000), rel=1e-15)


def test_downtime_and_output_are_valued_from_the_run(run_toml) -> None:
    body = LINE.format(
        failures='failures = { ttf = { dist = "exponential", mean = "2h" }, ttr = { dist = "exponential", mean = "15m" } }',
        extra="downtime_cost_per_minute = 0.25\nvalue_per_unit = 0.1\nbaseline_per_hour = 50.0",
    )
    res = run_toml(body, until="5d", events="none", seed=4)
    k = res.kpis
    span = res.until_s - res.warmup_s
    down_min = res.stations.loc["robot", "down_share"] * span / 60.0
    assert k["down_minutes"] == pytest.approx(down_min, rel=1e-12) and down_min > 100
    hours = 8 * 250
    assert k["annual_downtime_cost"] == pytest.approx(down_min / (span / 3600.0) * hours * 0.25, rel=1e-12)
    assert k["annual_extra_value"] == pytest.approx((k["throughput_per_hour"] - 50.0) * 0.1 * hours, rel=1e-12)
    assert k["annual_savings"] == pytest.approx(
        40000 + k["annual_extra_value"] - k["annual_downtime_cost"] - 9000 - 12000, rel=1e-12
    )
    assert k["payback_years"] == pytest.approx(
        72000 / (40000 + k["annual_extra_value"] - k["annual_downtime_cost"] - 12000), rel=1e-12
    )


def test_bad_economics_name_the_line(scenario) -> None:
    body = LINE.format(failures="", extra="shifts_per_day = 0")
    with pytest.raises(factory.ScenarioError) as err:
        scenario(body)
    assert err.value.field == "economics.shifts_per_day"
    head_lines = 4  # the [scenario] table the fixture puts first
    assert err.value.line == head_lines + body.splitlines().index("shifts_per_day = 0") + 1

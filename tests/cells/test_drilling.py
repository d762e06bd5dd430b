"""The drilling cell against its theory: holes per hour from the cycle, operator calls
against P(|deviation| > hard limit) of the deviation model (a Gaussian row trend plus
Gaussian residuals: the reading's length is Rayleigh), and the interpolation error
against the row trend (least-squares prediction variance plus the fit's bias).

Every run is seeded, so each statistical check is deterministic; the tolerances say
how many standard deviations of the estimate they allow.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import factory
from factory.cells.special.drilling import (
    DrillingConfig,
    expected_interpolation_mse,
    expected_operator_calls,
    expected_soft_corrections,
    mean_panel_time,
)
from factory.reports import SHARE_COLUMNS

ROOT = Path(__file__).resolve().parents[2]

SATURATED = """
[[sources]]
name = "in"
part = "panel"
interarrival = "1e-6s"
first = "0s"
to = "drill"
"""
SINK = """
[[sinks]]
name = "out"
"""


def cell(keys: str, *, servers: int = 1, head: str = "") -> str:
    return (
        head
        + SATURATED
        + f'[[stations]]\nname = "drill"\nkind = "drilling"\nservers = {servers}\nbuffer = 0\nto = "out"\n'
        + keys.strip()
        + "\n"
        + SINK
    )


def drill_row(res: factory.RunResult) -> dict:
    return res.stations.loc["drill"].to_dict()


def config(res_scn: factory.Scenario) -> DrillingConfig:
    cfg = res_scn.stations[0]
    assert isinstance(cfg, DrillingConfig)
    return cfg


def reading_var(cfg: DrillingConfig) -> np.ndarray:
    """Per-axis variance of the sensor reading along a row, from the model's definition."""
    u = np.arange(cfg.holes_per_row) / (cfg.holes_per_row - 1)
    s = {"offset": np.ones_like(u), "linear": u, "bow": 4 * u * (1 - u), "sine": np.sin(2 * np.pi * u)}
    return cfg.trend_mm**2 * s[cfg.trend_shape] ** 2 + cfg.residual_mm**2 + cfg.sensor_mm**2


def calls_per_row_mc(cfg: DrillingConfig, limit: float, n_rows: int = 200_000) -> tuple[float, float]:
    """Mean and variance of the hard-limit count of one row, by Monte Carlo of the model
    (the trend makes the holes of a row dependent, so the count is not binomial)."""
    rng = np.random.default_rng(12345)
    u = np.arange(cfg.holes_per_row) / (cfg.holes_per_row - 1)
    s = {"offset": np.ones_like(u), "linear": u, "bow": 4 * u * (1 - u), "sine": np.sin(2 * np.pi * u)}
    a = rng.standard_normal((n_rows, 1, 2)) * cfg.trend_mm
    d = a * s[cfg.trend_shape][None, :, None] + rng.standard_normal((n_rows, cfg.holes_per_row, 2)) * math.hypot(
        cfg.residual_mm, cfg.sensor_mm
    )
    n = (np.hypot(d[..., 0], d[..., 1]) > limit).sum(axis=1)
    return float(n.mean()), float(n.var())


# -- holes per hour -------------------------------------------------------------
def test_holes_per_hour_is_the_cycle(run_toml) -> None:
    # fixed times, no limiter trips: 30 s teach + 80 x (2 s measure + 6 s drill) = 670 s a panel
    keys = 'teach = "30s"\nmeasure = "2s"\ndrill = "6s"\nsoft_limit_mm = 50\nhard_limit_mm = 100'
    res = run_toml(cell(keys), until="67001s")
    row = drill_row(res)
    assert res.kpis["parts_out"] == 100
    assert row["holes_drilled"] == 8000 and row["holes_measured"] == 8000 and row["holes_interpolated"] == 0
    assert row["operator_calls"] == 0 and row["soft_limit_corrections"] == 0
    holes_per_hour = row["holes_drilled"] * 3600.0 / res.kpis["observed_s"]
    assert holes_per_hour == pytest.approx(80 * 3600 / 670, rel=1e-4)  # 429.9 holes/h
    assert row["utilization"] == pytest.approx(1.0, abs=1e-9)
    # with interpolation only 4 holes a row are measured: 30 + 16 x 2 + 80 x 6 = 542 s
    res = run_toml(cell(keys + "\ninterpolation = { measured_per_row = 4 }"), until="54201s")
    row = drill_row(res)
    assert res.kpis["parts_out"] == 100
    assert (row["holes_measured"], row["holes_interpolated"]) == (1600, 6400)
    assert res.kpis["throughput_per_hour"] * 80 == pytest.approx(80 * 3600 / 542, rel=1e-4)  # 531.4 holes/h


def test_holes_per_hour_with_operator_calls(run_toml) -> None:
    # independent holes (no trend): P(call) = exp(-h^2 / 2 v) per hole, each call 60 s down
    keys = (
        'teach = "30s"\nmeasure = "2s"\ndrill = "6s"\npath = "1s"\noperator_repair = "60s"\n'
        "trend_mm = 0\nresidual_mm = 0.3\nsoft_limit_mm = 0.6\nhard_limit_mm = 0.9"
    )
    res = run_toml(cell(keys), until="200h")
    cfg = config(factory.loads_scenario('[scenario]\nname = "x"\nuntil = "1h"\n' + cell(keys)))
    v = 0.3**2 + cfg.sensor_mm**2
    p_hard, p_soft = math.exp(-(0.9**2) / (2 * v)), math.exp(-(0.6**2) / (2 * v))
    assert expected_operator_calls(cfg) == pytest.approx(80 * p_hard, rel=1e-12)  # 0.89 a panel
    assert expected_soft_corrections(cfg) == pytest.approx(80 * (p_soft - p_hard), rel=1e-12)
    cycle = 670 + 80 * (p_soft - p_hard) * 1.0 + 80 * p_hard * 60.0
    assert mean_panel_time(cfg) == pytest.approx(cycle, rel=1e-12)
    row = drill_row(res)
    n = res.kpis["parts_out"]
    # operator calls: a binomial count (holes independent), within 4 sigma (+2 for the panel in hand)
    sd = math.sqrt(n * 80 * p_hard * (1 - p_hard))
    assert abs(row["operator_calls"] - n * 80 * p_hard) < 4 * sd + 2
    # holes per hour: the mean cycle; its relative sd over ~1000 panels is ~0.25 %
    holes_per_hour = row["holes_drilled"] * 3600.0 / res.kpis["observed_s"]
    assert holes_per_hour == pytest.approx(80 * 3600 / cycle, rel=0.01)
    # every call is a breakdown "operator" of 60 s, booked down-in-repair (no crew)
    fails = res.events[(res.events["kind"] == "fail") & (res.events["info"] == "operator")]
    assert len(fails) == row["operator_calls"]
    down_s = row["down_repair_share"] * res.kpis["observed_s"]
    assert abs(down_s - 60.0 * row["operator_calls"]) <= 60.0 + 1e-6


# -- operator calls against the deviation model -----------------------------------
@pytest.mark.parametrize("shape", ["linear", "bow"])
def test_operator_calls_follow_the_deviation_model(run_toml, shape: str) -> None:
    # a row trend plus residuals: v_j = trend^2 s(u_j)^2 + residual^2 + sensor^2
    keys = (
        f'trend_shape = "{shape}"\ntrend_mm = 0.4\nresidual_mm = 0.1\nsoft_limit_mm = 0.5\nhard_limit_mm = 0.8\n'
        'operator_repair = "30s"\nteach = "30s"\nmeasure = "2s"\ndrill = "6s"'
    )
    body = cell(keys)
    cfg = config(factory.loads_scenario('[scenario]\nname = "x"\nuntil = "1h"\n' + body))
    v = reading_var(cfg)
    theory = cfg.rows * float(np.exp(-(0.8**2) / (2 * v)).sum())
    assert expected_operator_calls(cfg) == pytest.approx(theory, rel=1e-12)
    mc_mean, mc_var = calls_per_row_mc(cfg, 0.8)
    assert mc_mean * cfg.rows == pytest.approx(theory, rel=0.02)  # the closed form is the model's
    res = run_toml(body, until="300h", seed=4)
    row = drill_row(res)
    n = res.kpis["parts_out"]
    sd = math.sqrt(n * cfg.rows * mc_var)
    assert abs(row["operator_calls"] - n * theory) < 4 * sd + 2, (row["operator_calls"], n * theory, sd)
    # soft-limit path modifications: readings between the two limits
    soft = expected_soft_corrections(cfg)
    _, mc_var_soft = calls_per_row_mc(cfg, 0.5)
    sd = math.sqrt(n * cfg.rows * (mc_var_soft + mc_var))
    assert abs(row["soft_limit_corrections"] - n * soft) < 4 * sd + 20


def test_operator_waits_when_the_crew_is_busy(run_toml) -> None:
    # two robots share one operator: a call while the operator is busy waits (down-waiting-repair)
    keys = 'trend_mm = 0\nresidual_mm = 0.3\nhard_limit_mm = 0.75\noperator_repair = "2m"\noperator_crew = "ops"'
    res = run_toml(cell(keys, servers=2, head="[crews.ops]\nsize = 1\n"), until="100h")
    row = drill_row(res)
    assert row["operator_calls"] > 100
    assert row["down_waiting_share"] > 0.005 and row["down_repair_share"] > 0.05
    st = res.stations[res.stations["servers"] > 0]
    assert (st[list(SHARE_COLUMNS)].sum(axis=1) - 1).abs().max() < 1e-9
    k = res.kpis
    assert k["wip_start"] + k["parts_in"] == k["parts_out"] + k["parts_scrapped"] + k["wip_end"]


# -- interpolation along the rows ---------------------------------------------------
INTERP = (
    'teach = "1s"\nmeasure = "1s"\ndrill = "1s"\nsoft_limit_mm = 50\nhard_limit_mm = 100\n'
    "trend_mm = 0.3\nresidual_mm = 0.02\nrepeatability_mm = 0.005\n"
)


def test_interpolation_error_is_the_prediction_variance(run_toml) -> None:
    # linear trend, straight-line fit through 4 of 20 holes: no bias; per axis the error of
    # hole j is residual^2 (1 + lev_j) + sensor^2 lev_j + repeatability^2 with the
    # regression leverage lev_j = 1/k + (u_j - mean u)^2 / Sxx
    body = cell(INTERP + 'trend_shape = "linear"\ninterpolation = { measured_per_row = 4, degree = 1 }')
    cfg = config(factory.loads_scenario('[scenario]\nname = "x"\nuntil = "1h"\n' + body))
    u = np.arange(20) / 19
    idx = np.array([0, 6, 13, 19])
    free = np.setdiff1d(np.arange(20), idx)
    um = u[idx]
    lev = 1 / 4 + (u[free] - um.mean()) ** 2 / ((um - um.mean()) ** 2).sum()
    per_axis = 0.02**2 * (1 + lev) + cfg.sensor_mm**2 * lev + 0.005**2
    theory = 2 * float(per_axis.mean())
    assert expected_interpolation_mse(cfg) == pytest.approx(theory, rel=1e-12)
    res = run_toml(body, until="100h", seed=5)  # ~2,000 panels, ~130,000 interpolated holes
    row = drill_row(res)
    assert row["holes_interpolated"] == 64 * res.kpis["parts_out"]
    assert row["interpolated_error_rms_mm"] ** 2 == pytest.approx(theory, rel=0.03)  # ~0.034 mm rms
    # measured holes keep the sensor's accuracy: the error there is sensor + repeatability
    full = run_toml(cell(INTERP + 'trend_shape = "linear"'), until="20h", seed=5)
    rms = drill_row(full)["hole_error_rms_mm"]
    assert rms**2 == pytest.approx(2 * (cfg.sensor_mm**2 + 0.005**2), rel=0.03)  # ~0.0079 mm rms


def test_interpolation_error_against_the_row_trend(run_toml) -> None:
    # a bowed row fitted with a straight line: the fit's bias against the trend dominates;
    # a parabola follows the bow, and its error falls back to the prediction variance
    line = cell(INTERP + 'trend_shape = "bow"\ninterpolation = { measured_per_row = 5, degree = 1 }')
    parabola = cell(INTERP + 'trend_shape = "bow"\ninterpolation = { measured_per_row = 5, degree = 2 }')
    head = '[scenario]\nname = "x"\nuntil = "1h"\n'
    biased, unbiased = (expected_interpolation_mse(config(factory.loads_scenario(head + b))) for b in (line, parabola))
    assert biased > 10 * unbiased  # ~0.14 mm against ~0.035 mm rms
    for body, theory in ((line, biased), (parabola, unbiased)):
        row = drill_row(run_toml(body, until="100h", seed=6))
        assert row["interpolated_error_rms_mm"] ** 2 == pytest.approx(theory, rel=0.05)


def test_variants_see_the_same_holes(run_toml) -> None:
    # common random numbers: each panel draws every hole, measured or not, so measuring
    # fewer holes can only drop operator calls (the same panels, a subset of holes)
    base = (
        'trend_mm = 0.4\nresidual_mm = 0.1\nhard_limit_mm = 0.8\noperator_repair = "30s"\n'
        '[[sources]]\nname = "in"\npart = "panel"\ninterarrival = "1s"\nlimit = 300\nto = "drill"\n'
    )
    head = '[[stations]]\nname = "drill"\nkind = "drilling"\nto = "out"\n'
    full = drill_row(run_toml(head + base + SINK, until="200h", seed=8))
    few = drill_row(run_toml(head + "interpolation = { measured_per_row = 4 }\n" + base + SINK, until="200h", seed=8))
    assert full["parts_out"] == few["parts_out"] == 300
    assert 0 < few["operator_calls"] < full["operator_calls"]


# -- configuration errors -------------------------------------------------------------
HEAD = """[scenario]
name = "d"
until = "1h"
[[sources]]
name = "in"
part = "panel"
interarrival = "1h"
to = "drill"
[[stations]]
name = "drill"
kind = "drilling"
to = "out"
"""


@pytest.mark.parametrize(
    ("key", "message"),
    [
        (
            "soft_limit_mm = 2.0",
            "stations[0].soft_limit_mm: soft limit 2 mm is not below the hard limit 1 mm "
            "(expected soft_limit_mm < hard_limit_mm)",
        ),
        (
            "interpolation = { measured_per_row = 30 }",
            "stations[0].interpolation.measured_per_row: got 30 (expected at most holes_per_row = 20)",
        ),
        (
            "interpolation = { measured_per_row = 2, degree = 2 }",
            "stations[0].interpolation.measured_per_row: got 2 (expected at least degree + 1 = 3 holes to fit)",
        ),
        ("residual_mm = -0.1", "stations[0].residual_mm: got -0.1 (expected a length in mm >= 0)"),
        ("pitch_mm = 0", "stations[0].pitch_mm: got 0 (expected a length in mm > 0)"),
        ('residual_mm = "0.1mm"', "stations[0].residual_mm: got '0.1mm' (expected a length in mm >= 0)"),
        ("holes_per_row = 0", "stations[0].holes_per_row: got 0 (expected a whole number >= 1)"),
        (
            'trend_shape = "zigzag"',
            "stations[0].trend_shape: got 'zigzag' (expected 'offset', 'linear', 'bow' or 'sine')",
        ),
        (
            'operator_crew = "ops"',
            "stations[0].operator_crew: unknown crew 'ops' (expected one of [crews.<name>]: none defined)",
        ),
        (
            'operator_repair = { dist = "exponential", mean = "-5m" }',
            "stations[0].operator_repair.mean: got '-5m' (expected a value > 0)",
        ),
        (
            "interpolation = { measured = 3 }",
            "stations[0].interpolation.measured: unknown key (expected one of: degree, measured_per_row)",
        ),
    ],
)
def test_bad_config(key: str, message: str) -> None:
    with pytest.raises(factory.ScenarioError) as exc:
        factory.loads_scenario(HEAD + key + '\n[[sinks]]\nname = "out"\n')
    assert str(exc.value) == f"<memory>:13: {message}"


# -- the scenario file ------------------------------------------------------------------
def test_drilling_cell_scenario_runs_and_balances() -> None:
    path = ROOT / "scenarios" / "drilling_cell.toml"
    text = path.read_text()
    assert text.count("ASSUMPTION") >= 15 and text.count("SOURCE") >= 4
    res = factory.run(path, until="200h", events="none")
    k = res.kpis
    assert k["parts_out"] > 0
    assert k["wip_start"] + k["parts_in"] == k["parts_out"] + k["parts_scrapped"] + k["parts_consumed"] + k["wip_end"]
    st = res.stations[res.stations["servers"] > 0]
    assert (st[list(SHARE_COLUMNS)].sum(axis=1) - 1).abs().max() < 1e-9
    row = drill_row(res)
    assert row["holes_drilled"] == 80 * row["parts_out"]
    holes_per_hour = row["holes_drilled"] * 3600.0 / k["observed_s"]
    assert 300 < holes_per_hour < 330  # panels come every 15 min: 320 holes/h
    scn = factory.load_scenario(path)
    cfg = config(scn)
    expected = expected_operator_calls(cfg) * row["parts_out"]  # ~0.16 a panel
    assert abs(row["operator_calls"] - expected) < 5 * math.sqrt(expected) + 2
    assert row["hole_error_p95_mm"] < cfg.tolerance_mm
    assert k["dpmo"] < 100  # holes beyond the 0.001 in stem clearance, per million holes
    assert k["roi_percent"] > 0 and k["payback_years"] < (scn.economics.life_years if scn.economics else 0)

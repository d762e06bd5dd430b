"""Robot economics against the seed's Tables 1 and 2, the IRS MACRS tables and
closed-form discounting."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from factory.reports.economics import (
    DEPRECIATION_METHODS,
    MACRS_CLASSES,
    RobotInvestment,
    annualize,
    default_macrs_class,
    downtime_cost,
    internal_rate_of_return,
    macrs_rates,
    net_present_value,
)

# The seed's example inputs (Table 1 and Table 2).
INV, LIFE, L_RATE, E_RATE, DAYS = 72_000, 8, 20, 6, 250


def seed_robot(hours_per_day: float, **kw: object) -> RobotInvestment:
    return RobotInvestment(
        investment=INV,
        life_years=LIFE,
        labor_rate=L_RATE,
        upkeep_rate=E_RATE,
        hours_per_day=hours_per_day,
        days_per_year=DAYS,
        **kw,  # type: ignore[arg-type]
    )


def truncate(x: Fraction, places: int = 1) -> Fraction:
    return Fraction(math.floor(x * 10**places), 10**places)


def round_half_up(x: Fraction, places: int = 1) -> Fraction:
    return Fraction(math.floor(x * 10**places + Fraction(1, 2)), 10**places)


# ---------------------------------------------------------------- Table 1: ROI


@pytest.mark.parametrize(
    ("hours", "upkeep", "cost", "labor", "savings", "printed_roi", "rounding"),
    [
        # One shift: ROI = 19,000 / 72,000 x 100 = 26.3888...; the paper prints "26.3 %",
        # i.e. it TRUNCATED (rounding would give 26.4).
        (8, 12_000, 21_000, 40_000, 19_000, Fraction(263, 10), truncate),
        # Two shifts: 47,000 / 72,000 x 100 = 65.2777...; the paper prints "65.3 %",
        # i.e. here it ROUNDED (truncating would give 65.2).
        (16, 24_000, 33_000, 80_000, 47_000, Fraction(653, 10), round_half_up),
    ],
)
def test_table1_roi(
    hours: int, upkeep: int, cost: int, labor: int, savings: int, printed_roi: Fraction, rounding: object
) -> None:
    robot = seed_robot(hours)
    # Exact arithmetic of the table, from the stated assumptions.
    depreciation = Fraction(INV, LIFE)
    assert depreciation == 9_000
    assert Fraction(E_RATE * DAYS * hours) == upkeep
    assert depreciation + upkeep == cost
    assert Fraction(L_RATE * DAYS * hours) == labor
    assert labor - cost == savings
    roi = Fraction(savings, INV) * 100
    assert rounding(roi) == printed_roi  # type: ignore[operator]
    # The code: dollar amounts are integers, exact in floating point.
    assert robot.operating_hours_per_year == DAYS * hours
    assert robot.annual_depreciation == depreciation
    assert robot.annual_upkeep == upkeep
    assert robot.annual_cost == cost
    assert robot.annual_labor == labor
    assert robot.annual_savings == savings
    # ROI unrounded: one correctly rounded division away from the exact fraction.
    assert robot.roi_percent == pytest.approx(float(roi), rel=4e-16)


def test_roi_percent_is_not_rounded_like_the_paper() -> None:
    assert seed_robot(8).roi_percent > 26.38
    assert seed_robot(16).roi_percent < 65.28


# ---------------------------------------------------------------- Table 2: payback


@pytest.mark.parametrize(
    ("hours", "printed", "left_printed"),
    [
        # P = 72,000 / (20 (250 x 8) - 6 (250 x 8)) = 72,000 / 28,000 = 2.5714...: printed 2.6
        # (rounded; truncation would be 2.5); "this leaves 5.4 years" = 8 - 2.6.
        (8, Fraction(26, 10), Fraction(54, 10)),
        # P = 72,000 / 56,000 = 1.2857...: printed 1.3 (rounded); "6.7 years are left" = 8 - 1.3.
        (16, Fraction(13, 10), Fraction(67, 10)),
    ],
)
def test_table2_payback(hours: int, printed: Fraction, left_printed: Fraction) -> None:
    exact = Fraction(INV, L_RATE * DAYS * hours - E_RATE * DAYS * hours)
    assert exact == Fraction(72_000, 14 * DAYS * hours)
    assert round_half_up(exact) == printed
    assert truncate(exact) != printed
    assert LIFE - printed == left_printed
    robot = seed_robot(hours)
    assert robot.payback_years == pytest.approx(float(exact), rel=4e-16)
    # depreciation does not enter the payback
    assert robot.payback_years == pytest.approx(robot.investment / (robot.annual_labor - robot.annual_upkeep))


def test_workers_displaced_scales_labour() -> None:
    # The seed: a GM robot displaced 1.7 workers (double shift).
    robot = seed_robot(16, workers_displaced=1.7)
    labor = Fraction(L_RATE) * Fraction(17, 10) * DAYS * 16
    assert robot.annual_labor == pytest.approx(float(labor), rel=1e-15)
    assert robot.annual_savings == pytest.approx(float(labor - 33_000), rel=1e-15)
    assert robot.payback_years == pytest.approx(float(Fraction(INV) / (labor - 24_000)), rel=1e-15)


def test_extra_savings_and_downtime_enter_savings_and_payback() -> None:
    down = downtime_cost(down_minutes=600, cost_per_minute=5.0)
    assert down == 3_000.0
    robot = seed_robot(8, extra_annual_savings=10_000.0, annual_downtime_cost=down)
    assert robot.annual_savings == 19_000 + 10_000 - 3_000
    assert robot.roi_percent == pytest.approx(26_000 / 72_000 * 100)
    assert robot.payback_years == pytest.approx(72_000 / (28_000 + 10_000 - 3_000))


@pytest.mark.parametrize(("labor_rate", "downtime"), [(6.0, 0.0), (5.0, 0.0), (20.0, 28_000.0), (20.0, 30_000.0)])
def test_payback_infinite_when_savings_do_not_exceed_upkeep(labor_rate: float, downtime: float) -> None:
    robot = RobotInvestment(
        investment=INV, life_years=LIFE, labor_rate=labor_rate, upkeep_rate=6.0, annual_downtime_cost=downtime
    )
    assert robot.payback_years == math.inf
    assert math.isnan(robot.irr())  # every yearly flow <= 0: no rate makes the NPV zero


# ---------------------------------------------------------------- depreciation

# IRS Publication 946, Table A-1 (GDS, 200 % / 150 % DB, half-year convention), in %.
IRS_TABLE_A1 = {
    3: [33.33, 44.45, 14.81, 7.41],
    5: [20.00, 32.00, 19.20, 11.52, 11.52, 5.76],
    7: [14.29, 24.49, 17.49, 12.49, 8.93, 8.92, 8.93, 4.46],
    10: [10.00, 18.00, 14.40, 11.52, 9.22, 7.37, 6.55, 6.55, 6.56, 6.55, 3.28],
    15: [5.00, 9.50, 8.55, 7.70, 6.93, 6.23, 5.90, 5.90, 5.91, 5.90, 5.91, 5.90, 5.91, 5.90, 5.91, 2.95],
    20: [
        3.750,
        7.219,
        6.677,
        6.177,
        5.713,
        5.285,
        4.888,
        4.522,
        4.462,
        4.461,
        4.462,
        4.461,
        4.462,
        4.461,
        4.462,
        4.461,
        4.462,
        4.461,
        4.462,
        4.461,
        2.231,
    ],
}


@pytest.mark.parametrize("class_years", sorted(IRS_TABLE_A1))
def test_macrs_rates_match_irs_table(class_years: int) -> None:
    published = IRS_TABLE_A1[class_years]
    assert math.isclose(sum(published), 100.0, abs_tol=1e-9)  # guards the transcription
    rates = macrs_rates(class_years)
    assert len(rates) == class_years + 1
    assert sum(rates) == pytest.approx(1.0, abs=1e-12)
    # The IRS rounds each rate to the printed digits and nudges the last digit so the
    # column sums to 100 %; the exact rule therefore agrees to one unit in the last place.
    unit = 0.001 if class_years == 20 else 0.01
    for year, (rate, pct) in enumerate(zip(rates, published, strict=True), start=1):
        assert abs(100 * rate - pct) <= unit + 1e-9, (class_years, year, 100 * rate, pct)


def test_macrs_rates_five_and_seven_year_printed_values() -> None:
    assert [round(100 * r, 2) for r in macrs_rates(5)] == [20.00, 32.00, 19.20, 11.52, 11.52, 5.76]
    seven = [round(100 * r, 2) for r in macrs_rates(7)]
    assert seven[:4] == [14.29, 24.49, 17.49, 12.49] and seven[-1] == 4.46


def test_macrs_rejects_unknown_class() -> None:
    with pytest.raises(ValueError, match="MACRS class"):
        macrs_rates(8)


def test_default_macrs_class_is_nearest_not_above_life() -> None:
    for life in range(1, 30):
        expected = max([c for c in MACRS_CLASSES if c <= life], default=3)
        assert default_macrs_class(life) == expected


@pytest.mark.parametrize("salvage", [0.0, 8_000.0])
def test_straight_line_sums_to_investment_minus_salvage(salvage: float) -> None:
    robot = seed_robot(8, salvage=salvage)
    schedule = robot.depreciation_schedule()
    assert len(schedule) == LIFE
    assert sum(schedule) == pytest.approx(INV - salvage)
    assert len(set(schedule)) == 1
    assert robot.annual_depreciation == (INV - salvage) / LIFE


@pytest.mark.parametrize("life", [3, 5, 8, 12, 25])
def test_macrs_schedule_recovers_the_investment_within_the_life(life: int) -> None:
    robot = RobotInvestment(investment=INV, life_years=life, labor_rate=20, upkeep_rate=6, depreciation="macrs")
    schedule = robot.depreciation_schedule()
    rates = macrs_rates(default_macrs_class(life))
    assert len(schedule) == life
    assert sum(schedule) == pytest.approx(INV)
    # the tax years inside the life follow the table; the rest is written off in the last year
    inside = min(life, len(rates)) - 1
    assert schedule[:inside] == pytest.approx([INV * r for r in rates[:inside]])
    assert schedule[inside] == pytest.approx(INV * sum(rates[inside:]))
    assert robot.annual_depreciation == pytest.approx(INV * rates[0])


def test_depreciation_registry_names() -> None:
    assert {"straight", "macrs"} <= set(DEPRECIATION_METHODS)


# ---------------------------------------------------------------- cash flows, NPV, IRR


def annuity_factor(rate: float, years: int) -> float:
    return (1 - (1 + rate) ** -years) / rate


@pytest.mark.parametrize(("rate", "tax", "salvage"), [(0.08, 0.0, 0.0), (0.12, 0.0, 8_000.0), (0.10, 0.3, 8_000.0)])
def test_npv_matches_annuity_formula(rate: float, tax: float, salvage: float) -> None:
    robot = seed_robot(8, salvage=salvage)
    cash = 20 * 2_000 - 6 * 2_000  # L - E, $/yr
    dep = (INV - salvage) / LIFE
    yearly = cash * (1 - tax) + tax * dep  # after-tax cash with the depreciation tax shield
    expected = -INV + yearly * annuity_factor(rate, LIFE) + salvage * (1 + rate) ** -LIFE
    assert robot.npv(rate, tax_rate=tax) == pytest.approx(expected, rel=1e-12)
    flows = robot.cash_flows(tax)
    assert flows[0] == -INV and len(flows) == LIFE + 1
    assert flows[1:-1] == pytest.approx([yearly] * (LIFE - 1))


def test_npv_at_zero_rate_is_the_plain_sum() -> None:
    flows = [-100.0, 30.0, 40.0, 50.0]
    assert net_present_value(0.0, flows) == pytest.approx(20.0)
    with pytest.raises(ValueError, match="rate"):
        net_present_value(-1.0, flows)


def test_irr_of_two_year_flows_matches_the_quadratic() -> None:
    # -100 + 60/(1+r) + 60/(1+r)^2 = 0  <=>  100 y^2 - 60 y - 60 = 0 with y = 1 + r,
    # y = (60 + sqrt(60^2 + 4 * 100 * 60)) / 200 = 0.3 + sqrt(0.69).
    closed_form = (60 + math.sqrt(60**2 + 4 * 100 * 60)) / 200 - 1
    assert internal_rate_of_return([-100.0, 60.0, 60.0]) == pytest.approx(closed_form, rel=1e-12)
    robot = RobotInvestment(
        investment=100, life_years=2, labor_rate=60, upkeep_rate=0, hours_per_day=1, days_per_year=1
    )
    assert robot.cash_flows() == [-100.0, 60.0, 60.0]
    assert robot.irr() == pytest.approx(closed_form, rel=1e-12)
    assert robot.npv(robot.irr()) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(("hours", "tax"), [(8, 0.0), (16, 0.0), (8, 0.35)])
def test_irr_of_the_seed_robot_zeroes_npv_and_matches_polynomial_roots(hours: int, tax: float) -> None:
    robot = seed_robot(hours)
    r = robot.irr(tax)
    assert robot.npv(r, tax) == pytest.approx(0.0, abs=1e-6)
    # second implementation: NPV is a polynomial in x = 1/(1+r); its positive real root
    flows = robot.cash_flows(tax)
    roots = np.roots(flows[::-1])  # sum_t c_t x^t, highest power first
    x = [z.real for z in roots if abs(z.imag) < 1e-9 and z.real > 0]
    assert len(x) == 1  # one sign change: Descartes' rule of signs
    assert r == pytest.approx(1 / x[0] - 1, rel=1e-9)
    # annuity: INV = A * annuity_factor(r, N)
    cash = (L_RATE - E_RATE) * DAYS * hours
    if tax == 0:
        assert cash * annuity_factor(r, LIFE) == pytest.approx(INV, rel=1e-10)
        assert r > 0 and r < 1 / robot.payback_years  # IRR of a finite annuity is below 1 / payback


def test_macrs_shifts_tax_shield_earlier() -> None:
    tax = 0.3
    straight = seed_robot(8, salvage=8_000.0)
    macrs = seed_robot(8, salvage=8_000.0, depreciation="macrs")
    # The same total deduction (MACRS recovers all of INV but taxes the salvage as a gain) ...
    assert sum(macrs.cash_flows(tax)) == pytest.approx(sum(straight.cash_flows(tax)))
    assert sum(straight.cash_flows(tax)) == pytest.approx(
        -INV + LIFE * 28_000 * (1 - tax) + tax * (INV - 8_000) + 8_000
    )
    # ... received earlier, so it is worth more at a positive discount rate, and
    # without tax the depreciation method does not change the cash.
    assert macrs.npv(0.1, tax) > straight.npv(0.1, tax)
    assert macrs.cash_flows() == pytest.approx(straight.cash_flows())


def test_irr_without_sign_change_is_nan() -> None:
    assert math.isnan(internal_rate_of_return([100.0, 10.0, 10.0]))
    assert math.isnan(internal_rate_of_return([-100.0, -10.0]))


def test_cash_flows_reject_bad_tax_rate() -> None:
    with pytest.raises(ValueError, match="tax_rate"):
        seed_robot(8).cash_flows(tax_rate=1.0)


# ---------------------------------------------------------------- helpers and validation


def test_annualize_scales_by_operating_time() -> None:
    # a window of exactly one year's operating time gives the amount itself
    assert annualize(123.0, 2_000 * 3600.0, 2_000) == pytest.approx(123.0)
    # 8 h of simulated operation -> 2000 h/yr is a factor 250
    assert annualize(45.0, 8 * 3600.0, 2_000) == pytest.approx(45.0 * 250)
    with pytest.raises(ValueError, match="window_s"):
        annualize(1.0, 0.0, 2_000)


def test_downtime_cost_validation() -> None:
    assert downtime_cost(0.0, 100.0) == 0.0
    with pytest.raises(ValueError):
        downtime_cost(-1.0, 2.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"investment": -72_000}, "investment must be positive"),
        ({"investment": 0}, "investment must be positive"),
        ({"life_years": 0}, "life_years must be an integer >= 1"),
        ({"life_years": 2.5}, "life_years must be an integer >= 1"),
        ({"depreciation": "sum-of-years"}, "unknown depreciation method 'sum-of-years'"),
        ({"salvage": 80_000}, "salvage"),
        ({"macrs_class_years": 8, "depreciation": "macrs"}, "macrs_class_years"),
        ({"upkeep_rate": -1.0}, "upkeep_rate"),
        ({"hours_per_day": 25}, "hours_per_day"),
        ({"labor_rate": math.nan}, "labor_rate must be a finite number"),
    ],
)
def test_validation_errors(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {"investment": INV, "life_years": LIFE, "labor_rate": 20.0, "upkeep_rate": 6.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        RobotInvestment(**args)  # type: ignore[arg-type]

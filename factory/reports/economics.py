"""Robot economics: return on investment, payback, depreciation, NPV and IRR.

The seed paper's model (its Tables 1 and 2, after Tanner et al. 1981):

* ``ROI = S / I x 100`` with ``I`` the investment in the robot and accessories ($) and
  ``S`` the annual savings ($/yr): labour displaced minus the robot's annual cost,
  ``S = L - (D + E)`` (``L`` labour, ``D`` depreciation, ``E`` upkeep, all $/yr).
* Payback ``P = I / (L - E)`` years: cash savings only, depreciation is not a cash
  outflow.

A simulation feeds two more yearly terms: ``extra_annual_savings`` (e.g. the value of
extra throughput) adds to ``L``, ``annual_downtime_cost`` (e.g. downtime minutes x cost
per minute, see :func:`downtime_cost` and :func:`annualize`) subtracts from it.
Money is in dollars, rates in $/h, time in hours per day, days per year and years.

The paper's example: $72,000, 8 years straight line, labour $20/h, upkeep $6/h,
250 days/yr, one shift:

>>> robot = RobotInvestment(investment=72_000, life_years=8, labor_rate=20.0, upkeep_rate=6.0,
...                         hours_per_day=8, days_per_year=250)
>>> robot.annual_depreciation, robot.annual_upkeep, robot.annual_cost, robot.annual_labor
(9000.0, 12000.0, 21000.0, 40000.0)
>>> robot.annual_savings
19000.0
>>> robot.roi_percent  # the paper prints 26.3 %
26.38888888888889
>>> robot.payback_years  # the paper prints 2.6 years
2.5714285714285716

Beyond the paper: MACRS tax depreciation (:func:`macrs_rates`), yearly cash flows with
a depreciation tax shield, net present value and internal rate of return.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DEPRECIATION_METHODS",
    "MACRS_CLASSES",
    "DepreciationMethod",
    "RobotInvestment",
    "annualize",
    "default_macrs_class",
    "downtime_cost",
    "economics_kpis",
    "internal_rate_of_return",
    "macrs_rates",
    "net_present_value",
]

#: GDS recovery classes of personal property (years) that :func:`macrs_rates` knows.
MACRS_CLASSES = (3, 5, 7, 10, 15, 20)


def _macrs_fractions(class_years: int) -> tuple[Fraction, ...]:
    if class_years not in MACRS_CLASSES:
        raise ValueError(f"unknown MACRS class {class_years!r}; GDS classes are {MACRS_CLASSES}")
    factor = Fraction(2) if class_years <= 10 else Fraction(3, 2)
    db_rate = factor / class_years
    book = Fraction(1)
    rates: list[Fraction] = []
    for year in range(1, class_years + 2):
        if year == 1:
            dep = db_rate / 2  # half-year convention: placed in service mid-year
        else:
            remaining = Fraction(class_years) - Fraction(2 * year - 3, 2)  # years left at the start of the year
            # straight line over what is left; in the last half-year that is all of it
            straight = book if remaining <= 1 else book / remaining
            dep = max(book * db_rate, straight)
        dep = min(dep, book)
        rates.append(dep)
        book -= dep
    return tuple(rates)


def macrs_rates(class_years: int) -> tuple[float, ...]:
    """MACRS GDS depreciation rates (fractions of the basis, one per tax year).

    Half-year convention, 200 % declining balance switching to straight line when
    that is larger for the 3, 5, 7 and 10-year classes, 150 % for 15 and 20 years
    (IRS Publication 946, Table A-1). ``class_years + 1`` rates that sum to 1; they are
    computed (exactly, with fractions) from the rule, so they differ from the published
    two-decimal percentages by the table's rounding (at most 0.01 percentage point).

    >>> [round(100 * r, 2) for r in macrs_rates(5)]
    [20.0, 32.0, 19.2, 11.52, 11.52, 5.76]
    """
    return tuple(float(r) for r in _macrs_fractions(class_years))


def default_macrs_class(life_years: int) -> int:
    """The GDS class used when none is given: the largest of 3, 5, 7, 10, 15, 20 not above
    the useful life (3 for lives under 3 years).

    The IRS assigns the class by asset type, not by useful life (pass
    ``macrs_class_years`` for the real one; machinery of many manufacturing activities is
    7-year property); the class closest to the life from below keeps the tax schedule
    (``class + 1`` tax years) within the economic life where it can.

    >>> default_macrs_class(8), default_macrs_class(2), default_macrs_class(12)
    (7, 3, 10)
    """
    fitting = [c for c in MACRS_CLASSES if c <= life_years]
    return fitting[-1] if fitting else MACRS_CLASSES[0]


#: A depreciation method: the investment -> depreciation per year of its life ($/yr,
#: ``life_years`` values, year 1 first).
DepreciationMethod = Callable[["RobotInvestment"], list[float]]


def _straight_line(inv: RobotInvestment) -> list[float]:
    return [(inv.investment - inv.salvage) / inv.life_years] * inv.life_years


def _macrs(inv: RobotInvestment) -> list[float]:
    class_years = inv.macrs_class_years if inv.macrs_class_years is not None else default_macrs_class(inv.life_years)
    rates = macrs_rates(class_years)
    schedule = [inv.investment * r for r in rates[: inv.life_years]]
    schedule += [0.0] * (inv.life_years - len(schedule))
    # disposed of at the end of its life: the basis not yet recovered is written off then
    schedule[-1] += inv.investment * float(sum(_macrs_fractions(class_years)[inv.life_years :]))
    return schedule


#: Registered depreciation methods by name (the ``depreciation`` field of
#: :class:`RobotInvestment`). Straight line depreciates ``investment - salvage`` evenly;
#: MACRS depreciates the whole investment (MACRS ignores salvage), so a salvage value
#: is a taxable gain at disposal.
DEPRECIATION_METHODS: dict[str, DepreciationMethod] = {"straight": _straight_line, "macrs": _macrs}


def _finite(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")


@dataclass(frozen=True)
class RobotInvestment:
    """A robot installation's economics, after the seed's Tables 1 and 2.

    Attributes:
        investment: robot and accessories, $ (> 0).
        life_years: useful life, years (integer >= 1).
        labor_rate: wage with fringes of one displaced worker, $/h.
        upkeep_rate: robot upkeep, $ per operating hour.
        hours_per_day: operating hours per day (8 = one shift, 16 = two).
        days_per_year: working days per year.
        workers_displaced: workers one robot replaces per operating hour (the paper's
            GM figure: 1.7 on a double shift).
        depreciation: a key of :data:`DEPRECIATION_METHODS` ("straight" or "macrs").
        macrs_class_years: GDS class for "macrs"; default :func:`default_macrs_class`.
        salvage: value at the end of the life, $ (0 <= salvage <= investment).
        extra_annual_savings: further savings, $/yr (e.g. extra throughput's value).
        annual_downtime_cost: cost of the robot's downtime, $/yr (>= 0).
    """

    investment: float
    life_years: int
    labor_rate: float
    upkeep_rate: float
    hours_per_day: float = 8.0
    days_per_year: float = 250.0
    workers_displaced: float = 1.0
    depreciation: str = "straight"
    macrs_class_years: int | None = None
    salvage: float = 0.0
    extra_annual_savings: float = 0.0
    annual_downtime_cost: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "investment",
            "labor_rate",
            "upkeep_rate",
            "hours_per_day",
            "days_per_year",
            "workers_displaced",
            "salvage",
            "extra_annual_savings",
            "annual_downtime_cost",
        ):
            _finite(name, getattr(self, name))
        if self.investment <= 0:
            raise ValueError(f"investment must be positive ($), got {self.investment!r}")
        life = self.life_years
        if isinstance(life, bool) or not isinstance(life, numbers.Integral) or life < 1:
            raise ValueError(f"life_years must be an integer >= 1, got {self.life_years!r}")
        for name in ("labor_rate", "upkeep_rate", "workers_displaced", "annual_downtime_cost"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if not 0 <= self.hours_per_day <= 24:
            raise ValueError(f"hours_per_day must be in [0, 24], got {self.hours_per_day!r}")
        if not 0 <= self.days_per_year <= 366:
            raise ValueError(f"days_per_year must be in [0, 366], got {self.days_per_year!r}")
        if not 0 <= self.salvage <= self.investment:
            raise ValueError(f"salvage must be in [0, investment], got {self.salvage!r}")
        if self.depreciation not in DEPRECIATION_METHODS:
            raise ValueError(
                f"unknown depreciation method {self.depreciation!r}; known: {sorted(DEPRECIATION_METHODS)}"
            )
        if self.macrs_class_years is not None and self.macrs_class_years not in MACRS_CLASSES:
            raise ValueError(f"macrs_class_years must be one of {MACRS_CLASSES}, got {self.macrs_class_years!r}")

    @property
    def operating_hours_per_year(self) -> float:
        """Robot operating hours per year, h/yr."""
        return float(self.hours_per_day * self.days_per_year)

    def depreciation_schedule(self) -> list[float]:
        """Depreciation per year of the life, $ (``life_years`` values, year 1 first).

        Straight line: ``(investment - salvage) / life_years`` each year. MACRS:
        ``investment x`` :func:`macrs_rates`; what the tax schedule has not recovered by
        the end of the life is written off in the last year (disposal), so the schedule
        sums to the investment.
        """
        return [float(v) for v in DEPRECIATION_METHODS[self.depreciation](self)]

    @property
    def annual_depreciation(self) -> float:
        """Depreciation in year 1, $/yr (every year's, for straight line)."""
        return self.depreciation_schedule()[0]

    @property
    def annual_upkeep(self) -> float:
        """Upkeep per year, $/yr (``E``)."""
        return float(self.upkeep_rate * self.operating_hours_per_year)

    @property
    def annual_labor(self) -> float:
        """Wages of the labour displaced per year, $/yr (``L``)."""
        return float(self.labor_rate * self.workers_displaced * self.operating_hours_per_year)

    @property
    def annual_cost(self) -> float:
        """Total annual robot cost, depreciation (year 1) + upkeep, $/yr."""
        return self.annual_depreciation + self.annual_upkeep

    @property
    def annual_operating_savings(self) -> float:
        """Yearly cash savings before depreciation and tax, $/yr:
        ``labour + extra - downtime - upkeep``."""
        return self.annual_labor + self.extra_annual_savings - self.annual_downtime_cost - self.annual_upkeep

    @property
    def annual_savings(self) -> float:
        """Annual savings ``S``, $/yr: ``labour + extra - downtime - (depreciation + upkeep)``."""
        return self.annual_labor + self.extra_annual_savings - self.annual_downtime_cost - self.annual_cost

    @property
    def roi_percent(self) -> float:
        """Return on investment ``S / I x 100``, % (unrounded; year-1 depreciation)."""
        return self.annual_savings / self.investment * 100.0

    @property
    def payback_years(self) -> float:
        """Payback period ``I / (L + extra - downtime - E)``, years (inf if never paid back)."""
        cash = self.annual_operating_savings
        return self.investment / cash if cash > 0 else math.inf

    def cash_flows(self, tax_rate: float = 0.0) -> list[float]:
        """Net cash flow per year, $: year 0 is ``-investment``, then ``life_years`` years.

        Year ``t``: ``c - tax_rate x (c - D_t)`` with ``c`` the operating savings
        (:attr:`annual_operating_savings`) and ``D_t`` the depreciation of year ``t``
        (its tax shield is ``tax_rate x D_t``; a negative taxable amount is taken as a
        tax saving elsewhere in the firm). The last year adds the salvage, less the tax on
        its gain over the book value left.
        """
        if not 0 <= tax_rate < 1:
            raise ValueError(f"tax_rate must be in [0, 1), got {tax_rate!r}")
        schedule = self.depreciation_schedule()
        cash = self.annual_operating_savings
        flows = [-float(self.investment)]
        flows += [cash - tax_rate * (cash - dep) for dep in schedule]
        book_left = self.investment - sum(schedule)
        flows[-1] += self.salvage - tax_rate * (self.salvage - book_left)
        return flows

    def npv(self, rate: float, tax_rate: float = 0.0) -> float:
        """Net present value of :meth:`cash_flows` at a yearly discount ``rate`` (0.08 = 8 %), $."""
        return net_present_value(rate, self.cash_flows(tax_rate))

    def irr(self, tax_rate: float = 0.0) -> float:
        """Internal rate of return of :meth:`cash_flows` (fraction per year; NaN if none)."""
        return internal_rate_of_return(self.cash_flows(tax_rate))


def net_present_value(rate: float, cash_flows: Sequence[float] | NDArray[np.float64]) -> float:
    """``sum_t cash_flows[t] / (1 + rate)^t``, $ (``t = 0`` undiscounted; ``rate > -1``).

    >>> net_present_value(0.25, [-100.0, 50.0, 100.0])  # -100 + 40 + 64
    4.0
    """
    if not rate > -1:
        raise ValueError(f"rate must be > -1, got {rate!r}")
    flows = np.asarray(cash_flows, dtype=float)
    return float(np.sum(flows / (1.0 + rate) ** np.arange(flows.size)))


def internal_rate_of_return(cash_flows: Sequence[float] | NDArray[np.float64]) -> float:
    """The rate at which :func:`net_present_value` is 0 (fraction per year).

    Rates from -99 % to 10^6 are scanned for sign changes of the NPV and each bracket
    is solved with Brent's method; of several roots (unconventional flows) the one
    nearest 0 is returned, and NaN when the NPV never changes sign.

    >>> round(internal_rate_of_return([-100.0, 60.0, 60.0]), 6)  # 0.3 + sqrt(0.69) - 1
    0.130662
    """
    flows = np.asarray(cash_flows, dtype=float)
    if flows.size < 2 or not np.isfinite(flows).all():
        return math.nan
    grid = np.concatenate([np.linspace(-0.99, 1.0, 400, endpoint=False), np.geomspace(1.0, 1e6, 200)])

    def f(r: float) -> float:
        return net_present_value(r, flows)

    from scipy import optimize  # imported when needed

    values = np.array([f(r) for r in grid])
    roots: list[float] = [float(r) for r, v in zip(grid, values, strict=True) if v == 0.0]
    for i in np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)[0]:
        roots.append(float(optimize.brentq(f, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-14, maxiter=500)))
    if not roots:
        return math.nan
    return min(roots, key=abs)


def downtime_cost(down_minutes: float, cost_per_minute: float) -> float:
    """Cost of downtime, $: ``down_minutes`` (min) x ``cost_per_minute`` ($/min).

    >>> downtime_cost(90, 25.0)
    2250.0
    """
    if down_minutes < 0 or cost_per_minute < 0:
        raise ValueError("down_minutes and cost_per_minute must be >= 0")
    return float(down_minutes * cost_per_minute)


def annualize(amount_in_window: float, window_s: float, operating_hours_per_year: float) -> float:
    """Scale an amount observed over ``window_s`` seconds of simulated operation to a year.

    ``amount_in_window x operating_hours_per_year x 3600 / window_s`` (per year): e.g.
    120 extra parts in an 8 h window, 2000 operating h/yr -> 30,000 parts/yr.

    >>> annualize(120, 8 * 3600, 2000)
    30000.0
    """
    if not window_s > 0:
        raise ValueError(f"window_s must be positive (s), got {window_s!r}")
    if operating_hours_per_year < 0:
        raise ValueError(f"operating_hours_per_year must be >= 0, got {operating_hours_per_year!r}")
    return float(amount_in_window * operating_hours_per_year * 3600.0 / window_s)


def economics_kpis(params: Mapping[str, Any], kpis: Mapping[str, Any], span_s: float) -> dict[str, Any]:
    """A run's economics KPIs: the investment of a scenario's ``[economics]`` table valued with
    the run's throughput and downtime, per year (the window scaled to a year of operating hours).

    Args:
        params: the ``[economics]`` table's fields (summary.json ``economics``; see
            docs/scenarios.md): ``investment`` ($), ``life_years``, ``depreciation``,
            ``macrs_class_years``, ``salvage`` ($), ``labor_rate`` and ``upkeep_rate`` ($/h),
            ``workers_displaced``, ``shifts_per_day``, ``hours_per_shift`` (h),
            ``days_per_year``, ``value_per_unit`` ($), ``baseline_per_hour`` (units/h),
            ``downtime_cost_per_minute`` ($/min), ``discount_rate`` and ``tax_rate``.
        kpis: the run's ``throughput_per_hour`` and ``down_minutes`` (station-minutes down).
        span_s: the observation window, s.

    Returns:
        ``annual_labor``, ``annual_upkeep``, ``annual_depreciation``, ``annual_extra_value``
        (``(throughput - baseline_per_hour) x value_per_unit`` per hour, per year),
        ``annual_downtime_cost`` (station-minutes down per hour x ``downtime_cost_per_minute``,
        per year), ``annual_savings`` ($/yr), ``roi_percent``, ``payback_years``, ``npv`` ($) and
        ``irr`` (per year).

    >>> params = {"investment": 72000, "life_years": 8, "depreciation": "straight", "macrs_class_years": None,
    ...           "salvage": 0.0, "labor_rate": 20.0, "workers_displaced": 1.0, "upkeep_rate": 6.0,
    ...           "shifts_per_day": 1, "hours_per_shift": 8.0, "days_per_year": 250.0, "value_per_unit": 0.0,
    ...           "baseline_per_hour": 0.0, "downtime_cost_per_minute": 0.0, "discount_rate": 0.1, "tax_rate": 0.0}
    >>> k = economics_kpis(params, {"throughput_per_hour": 10.0, "down_minutes": 0.0}, 3600.0)
    >>> k["annual_savings"], round(k["roi_percent"], 2)
    (19000.0, 26.39)
    """
    hours_per_day = float(params["shifts_per_day"] * params["hours_per_shift"])
    hours_per_year = hours_per_day * params["days_per_year"]
    extra_per_hour = (float(kpis["throughput_per_hour"]) - params["baseline_per_hour"]) * params["value_per_unit"]
    down_per_hour = float(kpis["down_minutes"]) * 3600.0 / span_s if span_s > 0 else 0.0
    robot = RobotInvestment(
        investment=params["investment"],
        life_years=params["life_years"],
        labor_rate=params["labor_rate"],
        upkeep_rate=params["upkeep_rate"],
        hours_per_day=hours_per_day,
        days_per_year=params["days_per_year"],
        workers_displaced=params["workers_displaced"],
        depreciation=params["depreciation"],
        macrs_class_years=params["macrs_class_years"],
        salvage=params["salvage"],
        extra_annual_savings=extra_per_hour * hours_per_year if math.isfinite(extra_per_hour) else 0.0,
        annual_downtime_cost=down_per_hour * hours_per_year * params["downtime_cost_per_minute"],
    )
    discount, tax = params["discount_rate"], params["tax_rate"]
    return {
        "annual_labor": robot.annual_labor,
        "annual_upkeep": robot.annual_upkeep,
        "annual_depreciation": robot.annual_depreciation,
        "annual_extra_value": robot.extra_annual_savings,
        "annual_downtime_cost": robot.annual_downtime_cost,
        "annual_savings": robot.annual_savings,
        "roi_percent": robot.roi_percent,
        "payback_years": robot.payback_years,
        "npv": robot.npv(discount, tax),
        "irr": robot.irr(tax),
    }

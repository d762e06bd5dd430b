"""The `[economics]` table: what the simulated line is worth, after the seed's robot economics.

A run of a scenario with an ``[economics]`` table turns its simulated throughput
and downtime into money (see :mod:`factory.reports.economics`): the robot
investment of the seed's Tables 1 and 2 (labour displaced, upkeep, depreciation),
plus the value of the units the line makes beyond what the alternative (manual
work, the line before the change) makes, minus the cost of station downtime.
Figures per year scale the observed window to ``shifts_per_day x hours_per_shift
x days_per_year`` operating hours. A campaign varies any of these with factors
(``economics.shifts_per_day``), so it reports ROI and payback with confidence
intervals.

>>> cfg = EconomicsConfig.model_validate({"investment": 72000, "life_years": 8})
>>> cfg.hours_per_day, cfg.labor_rate
(8.0, 20.0)
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from ..config import MAX_REAL, Config, Money, NonNegativeMoney, PositiveMoney, Real, Whole, config_error

#: A useful life or recovery period, years: 1 to 100 (the horizon bound).
Years = Annotated[int, Whole(1, 100)]
#: A number of workers or units per hour, >= 0 (at most 1e12).
Rate = Annotated[float, Real(0.0, MAX_REAL)]

__all__ = ["EconomicsConfig"]


class EconomicsConfig(Config):
    """The economics of the scenario's robot investment (`[economics]`)."""

    doc_title = "economics"

    investment: PositiveMoney = Field(description="Robots and accessories, $.")
    life_years: Years = Field(description="Useful life, years.")
    depreciation: Literal["straight", "macrs"] = Field(
        "straight", description="Depreciation: straight line, or MACRS (GDS, half-year convention)."
    )
    macrs_class_years: Literal[3, 5, 7, 10, 15, 20] | None = Field(
        None, description="MACRS recovery class, years (default: the largest class not above the life)."
    )
    salvage: NonNegativeMoney = Field(0.0, description="Value at the end of the life, $.")
    labor_rate: NonNegativeMoney = Field(20.0, description="Wage with fringes of a displaced worker, $/h.")
    workers_displaced: Rate = Field(1.0, description="Workers the robots replace per operating hour.")
    upkeep_rate: NonNegativeMoney = Field(6.0, description="Upkeep of the robots, $ per operating hour.")
    shifts_per_day: Annotated[int, Whole(1, 24)] = Field(
        1, description="Shifts per day (shifts x hours per shift at most 24 h)."
    )
    hours_per_shift: Annotated[float, Real(0.0, 24.0, above=True)] = Field(
        8.0, description="Operating hours per shift, h."
    )
    days_per_year: Annotated[float, Real(0.0, 366.0, above=True)] = Field(250.0, description="Working days per year.")
    value_per_unit: Money = Field(
        0.0, description="Margin of one unit shipped above `baseline_per_hour`, $ (0: output is not valued)."
    )
    baseline_per_hour: Rate = Field(0.0, description="Units per hour the alternative makes (the manual line), units/h.")
    downtime_cost_per_minute: NonNegativeMoney = Field(
        0.0, description="Cost of one station-minute down (failed or waiting for repair), $/min."
    )
    discount_rate: Annotated[float, Real(0.0, 1.0, below=True)] = Field(
        0.10, description="Discount rate of the NPV, per year."
    )
    tax_rate: Annotated[float, Real(0.0, 1.0, below=True)] = Field(
        0.0, description="Income tax rate (depreciation is a tax shield)."
    )

    @model_validator(mode="after")
    def _day(self) -> EconomicsConfig:
        if self.hours_per_day > 24.0:
            raise config_error(
                f"{self.shifts_per_day} shifts of {self.hours_per_shift:g} h make {self.hours_per_day:g} h a day "
                "(expected at most 24 h)",
                sub="shifts_per_day",
            )
        return self

    @property
    def hours_per_day(self) -> float:
        """Operating hours per day, h."""
        return float(self.shifts_per_day * self.hours_per_shift)

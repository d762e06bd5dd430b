"""Numbers a person reads: rounded for display only (terminal tables, the HTML page).

The stored results (CSV, Parquet, JSON) keep every value exact, float residue
included: a wait that is zero in exact arithmetic may be stored as ``7.98e-16``
s. Shown to a person it is ``0``, and every number is shown with the digits its
quantity deserves. A column's quantity comes from its name (the same naming rules
as the units in the headers, :func:`unit_of`):

========  =====================================  ==============================
quantity  columns                                shown as
========  =====================================  ==============================
share     fractions of time (0..1): utilization,  percent, one decimal
          ``*_share``, oee, the six big losses
fraction  a share where the header has no unit   4 significant digits
          (a KPI row, a campaign summary row)
percent   ``*_percent``                          one decimal
duration  ``*_s``, ``*_minutes``, ``*_years``    4 significant digits
rate      ``*_per_hour``                         4 significant digits
count     parts, WIP, queues, messages, faults   integers as integers, else 4
                                                 significant digits
money     npv, investment, ``annual_*``,          whole units from 100 up, else
          ``*_cost``, ``*_savings``, ``*_value``  cents
number    anything else                          4 significant digits
========  =====================================  ==============================

Large values are never cut to an exponent (``12600`` s, not ``1.26e+04``); small
ones get one (``1.318e-05`` s). **Residue**: a value is shown as ``0`` when it is
smaller than its quantity's floor (:data:`RESIDUE_FLOOR`: 1e-12 s for a duration, a
billionth of a part for a count, ...; none for plain numbers, which may be tiny
probabilities) or, given the ``scale`` of its column (its largest magnitude), when
it is within a billionth of it: such a value cannot be told from zero at the 4
significant digits the column is shown with. No sign is shown on a zero.

>>> display_number(7.98e-16, "duration"), display_number(3.2e-15, quantity_of("mean_wait_s"))
('0', '0')
>>> display_number(117.6123, "duration"), display_number(12600.4, "duration"), display_number(1.318e-05, "duration")
('117.6', '12600', '1.318e-05')
>>> display_number(0.7414, "share"), display_number(-1e-17, "share"), display_number(84.0, "count")
('74.1', '0.0', '84')
>>> display_number(-12345.678, "money"), display_number(12.5, "money"), display_number(float("nan"), "duration")
('-12346', '12.50', '-')
>>> display_number(3e-7, "number", scale=120.0), display_number(3e-13, "number", scale=120.0)
('3e-07', '0')
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
import pandas as pd

from .kpis import STATES
from .oee import SIX_BIG_LOSSES

__all__ = [
    "RELATIVE_RESIDUE",
    "RESIDUE_FLOOR",
    "ROW_KEYS",
    "ROW_VALUE_COLUMNS",
    "Quantity",
    "column_scale",
    "display_frame",
    "display_number",
    "is_share",
    "quantity_of",
    "unit_of",
]

#: What a number measures, for display (see the module docstring).
Quantity = Literal["share", "fraction", "percent", "duration", "rate", "count", "money", "number"]

#: Magnitudes below these (in the quantity's unit: fraction, %, s / min / years, 1/h, parts, $)
#: are float residue and shown as 0. Plain numbers have none: they may be tiny probabilities.
RESIDUE_FLOOR: dict[Quantity, float] = {
    "share": 1e-12,
    "fraction": 1e-12,
    "percent": 1e-10,
    "duration": 1e-12,
    "rate": 1e-9,
    "count": 1e-9,
    "money": 1e-9,
    "number": 0.0,
}

#: A value within this share of its column's largest magnitude is shown as 0.
RELATIVE_RESIDUE = 1e-9

#: Columns that name the quantity of each row of a long table (``kpis``, campaign summaries) ...
ROW_KEYS = ("kpi", "metric")
#: ... and the columns of such a table that hold a value of that quantity.
ROW_VALUE_COLUMNS = frozenset(
    {"value", "mean", "half_width", "low", "high", "std", "mean_diff", "fault_free_mean", "change"}
)

_SHARES = frozenset({"utilization", "availability", "performance", "quality", "oee", "mission_share"})
_MONEY = frozenset({"npv", "investment", "salvage", "labor_rate", "upkeep_rate"})
_COUNTS = frozenset({"failures", "n", "successes", "injected", "detected", "undetected", "servers", "crashes", "jams"})
_COUNT_PREFIXES = ("parts", "wip", "messages_", "faults_", "defects_", "orders_", "opportunities_", "units_")


def unit_of(name: str) -> str:
    """The unit of a column, from its name (``""`` for counts without a unit and fractions).

    >>> unit_of("lead_time_mean_s"), unit_of("throughput_per_hour"), unit_of("roi_percent")
    ('s', '1/h', '%')
    >>> unit_of("down_minutes"), unit_of("payback_years"), unit_of("wip_mean")
    ('min', 'years', 'parts')
    """
    if name.endswith("_per_hour"):
        return "1/h"
    if name.endswith("_s") or name in ("start_s", "end_s"):
        return "s"
    if name.endswith("_minutes"):
        return "min"
    if name.endswith("_percent"):
        return "%"
    if name.endswith("_years"):
        return "years"
    if name.startswith(("wip", "parts_")):
        return "parts"
    return ""


def is_share(name: str) -> bool:
    """Whether a column holds a fraction of time (0..1), shown as a percentage.

    >>> is_share("starved"), is_share("down_share"), is_share("oee"), is_share("npv")
    (True, True, True, False)
    """
    return name in STATES or name.endswith("_share") or name in _SHARES or name in SIX_BIG_LOSSES


def quantity_of(name: str) -> Quantity:
    """The quantity a column (or a KPI) called ``name`` holds.

    >>> [quantity_of(n) for n in ("starved_share", "roi_percent", "mean_wait_s", "down_minutes")]
    ['share', 'percent', 'duration', 'duration']
    >>> [quantity_of(n) for n in ("throughput_per_hour", "parts_out", "mean_queue_len", "npv", "dpmo")]
    ['rate', 'count', 'count', 'money', 'number']
    """
    if is_share(name):
        return "share"
    unit = unit_of(name)
    if unit == "%":
        return "percent"
    if unit in ("s", "min", "years"):
        return "duration"
    if unit == "1/h":
        return "rate"
    if name in _MONEY or name.startswith("annual_") or name.endswith(("_cost", "_costs", "_savings", "_value")):
        return "money"
    if unit == "parts" or name in _COUNTS or name.startswith(_COUNT_PREFIXES) or "queue" in name:
        return "count"
    return "number"


def _significant(x: float, digits: int) -> str:
    """``x`` to ``digits`` significant digits, whole numbers from ``10**digits`` up (no exponent)."""
    if abs(x) >= 10**digits:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def display_number(value: Any, quantity: Quantity = "number", *, scale: float | None = None, missing: str = "-") -> str:
    """``value`` as a person should read it (see the module docstring); ``scale`` is the largest
    magnitude of its column, if known; ``missing`` is shown for NaN and None."""
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if value is None or value is pd.NA:
        return missing
    if isinstance(value, int | np.integer):
        return str(int(value))
    if not isinstance(value, float | np.floating):
        return str(value)
    x = float(value)
    if math.isnan(x):
        return missing
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if abs(x) < RESIDUE_FLOOR[quantity] or (scale is not None and abs(x) <= RELATIVE_RESIDUE * scale):
        x = 0.0
    if quantity == "share":
        text = f"{100.0 * x:.1f}"
    elif quantity == "percent":
        text = f"{x:.1f}"
    elif quantity == "money":
        text = f"{x:.0f}" if abs(x) >= 100 else f"{x:.2f}"
    elif quantity == "count" and x.is_integer():
        text = f"{x:.0f}"
    else:
        text = _significant(x, 4)
    # a value that rounds to zero is shown without a sign
    return text[1:] if text.startswith("-") and not text.strip("-0.") else text


def column_scale(values: Any) -> float | None:
    """The largest finite magnitude among the floats of ``values`` (None if there is none).

    >>> column_scale([0.5, -3.0, float("nan"), "x", 2])
    3.0
    """
    mags = [abs(float(v)) for v in values if isinstance(v, float | np.floating) and math.isfinite(v)]
    return max(mags) if mags else None


def display_frame(table: pd.DataFrame, missing: str = "-") -> pd.DataFrame:
    """``table`` as display strings (same columns and index): each column by its quantity and
    scale; in a long table (one with a ``kpi`` or ``metric`` column) the value columns of each
    row by that row's quantity (shares stay fractions there: their header has no unit).

    >>> t = pd.DataFrame({"station": ["a", "b"], "starved_share": [0.25, 1e-17], "mean_wait_s": [7.98e-16, 117.61]})
    >>> display_frame(t).to_dict("list")
    {'station': ['a', 'b'], 'starved_share': ['25.0', '0.0'], 'mean_wait_s': ['0', '117.6']}
    >>> kpis = pd.DataFrame({"kpi": ["line_oee", "lead_time_mean_s"], "value": [0.741427, 3.2e-15]})
    >>> display_frame(kpis)["value"].tolist()
    ['0.7414', '0']
    """
    key = next((k for k in ROW_KEYS if k in table.columns), None)
    out: dict[Any, list[str]] = {}
    for col in table.columns:
        name = str(col)
        values = table[col].tolist()
        if key is not None and name in ROW_VALUE_COLUMNS:
            quantities = [quantity_of(str(k)) for k in table[key].tolist()]
            out[col] = [
                display_number(v, "fraction" if q == "share" else q, missing=missing)
                for v, q in zip(values, quantities, strict=True)
            ]
        else:
            quantity, scale = quantity_of(name), column_scale(values)
            out[col] = [display_number(v, quantity, scale=scale, missing=missing) for v in values]
    return pd.DataFrame(out, index=table.index, columns=table.columns)

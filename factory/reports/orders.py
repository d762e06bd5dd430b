"""Order and quality KPIs, from the orders and parts tables.

* Order-to-ship: from the moment an order is placed to the moment its unit
  leaves through a sink (the parts table's ``order`` column joins the two),
  over orders shipped in the window. An order is *late* when it shipped after
  its due time, or is still not shipped at the end of the run past its due time.
* Quality: DPMO of the units shipped in the window — defects they carry per
  million defect opportunities (placements, joints) — and the sigma level with
  the usual 1.5 sigma shift: ``sigma = z(1 - DPMO / 1e6) + 1.5`` (so 3.4 DPMO is
  6 sigma and 233 DPMO is 5 sigma).
"""

from __future__ import annotations

import math
from statistics import NormalDist
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["SIGMA_SHIFT", "order_kpis", "quality_kpis", "sigma_level"]

#: The long-term shift of the six-sigma convention.
SIGMA_SHIFT = 1.5


def sigma_level(dpmo: float) -> float:
    """Sigma level of a defect rate in DPMO, with the 1.5 sigma shift (NaN for 0 or >= 1e6)."""
    if not 0 < dpmo < 1e6:
        return math.nan
    return NormalDist().inv_cdf(1.0 - dpmo / 1e6) + SIGMA_SHIFT


def quality_kpis(parts: pd.DataFrame, warmup_s: float, until_s: float) -> dict[str, Any]:
    """DPMO and sigma level of the units that left through sinks in the window."""
    shipped = parts[(parts["fate"] == "out") & (parts["left_s"] >= warmup_s)]
    defects = int(shipped["defects"].sum()) if "defects" in shipped else 0
    opportunities = int(shipped["opportunities"].sum()) if "opportunities" in shipped else 0
    dpmo = defects / opportunities * 1e6 if opportunities else math.nan
    return {
        "defects_shipped": defects,
        "opportunities_shipped": opportunities,
        "units_defective_shipped": int((shipped["defects"] > 0).sum()) if "defects" in shipped else 0,
        "dpmo": dpmo,
        "sigma_level": sigma_level(dpmo) if opportunities else math.nan,
    }


def order_kpis(orders: pd.DataFrame, parts: pd.DataFrame, warmup_s: float, until_s: float) -> dict[str, Any]:
    """Order-to-ship times (s) and late orders; ``orders`` has ``order_id``, ``placed_s``, ``due_s``."""
    empty = {
        "orders_placed": 0,
        "orders_shipped": 0,
        "orders_open": 0,
        "orders_late": 0,
        "orders_shipped_late": 0,
        "orders_open_late": 0,
        "order_to_ship_mean_s": math.nan,
        "order_to_ship_p50_s": math.nan,
        "order_to_ship_p95_s": math.nan,
        "order_to_ship_max_s": math.nan,
    }
    if orders.empty:
        return empty
    out = parts[(parts["fate"] == "out") & (parts["order"] != "")][["order", "left_s"]]
    merged = orders.merge(out, left_on="order_id", right_on="order", how="left")
    shipped = merged[merged["left_s"].notna() & (merged["left_s"] >= warmup_s)]
    t = (shipped["left_s"] - shipped["placed_s"]).to_numpy(dtype=float)
    late_shipped = int((shipped["left_s"] > shipped["due_s"]).sum())
    open_ = merged[merged["left_s"].isna()]
    late_open = int((open_["due_s"] < until_s).sum())
    placed = int((orders["placed_s"] >= warmup_s).sum())
    return {
        "orders_placed": placed,
        "orders_shipped": len(shipped),
        "orders_open": len(open_),
        "orders_late": late_shipped + late_open,
        "orders_shipped_late": late_shipped,
        "orders_open_late": late_open,
        "order_to_ship_mean_s": float(t.mean()) if len(t) else math.nan,
        "order_to_ship_p50_s": float(np.percentile(t, 50)) if len(t) else math.nan,
        "order_to_ship_p95_s": float(np.percentile(t, 95)) if len(t) else math.nan,
        "order_to_ship_max_s": float(t.max()) if len(t) else math.nan,
    }

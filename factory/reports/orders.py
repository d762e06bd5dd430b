"""Order and quality KPIs, from the orders and parts tables.

* Order-to-ship: from the moment an order is placed to the moment its unit
  leaves through a sink (the parts table's ``order`` column joins the two),
  over orders shipped in the window. An order is *late* when it shipped after
  its due time, or is still not shipped at the end of the run past its due time.
* Quality: outgoing DPMO of the units shipped in the window — defects they
  still carry per million defect opportunities (placements, joints) — and the
  sigma level with the usual 1.5 sigma shift: ``sigma = z(1 - DPMO / 1e6) + 1.5``
  (so 3.4 DPMO is 6 sigma and 233 DPMO is 5 sigma). With no defect shipped the
  sigma level is undefined (NaN; ``null`` in summary.json); ``dpmo_upper95``
  is the one-sided 95 % upper confidence bound of the DPMO (Poisson count of
  defects, :func:`poisson_upper`; with none shipped, ``-ln 0.05 = 3.0`` defects
  over the opportunities, the "rule of three"), and ``sigma_level_lower95`` the
  sigma level it corresponds to. First-pass (in-process) DPMO
  counts every defect made in those units, including the ones that inspection
  caught and rework repaired: it measures the process, outgoing DPMO what the
  customer gets.
"""

from __future__ import annotations

import math
from statistics import NormalDist
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["SIGMA_SHIFT", "order_backlog", "order_kpis", "poisson_upper", "quality_kpis", "sigma_level"]

#: The long-term shift of the six-sigma convention.
SIGMA_SHIFT = 1.5


def sigma_level(dpmo: float) -> float:
    """Sigma level of a defect rate in DPMO, with the 1.5 sigma shift (NaN for 0 or >= 1e6)."""
    if not 0 < dpmo < 1e6:
        return math.nan
    return NormalDist().inv_cdf(1.0 - dpmo / 1e6) + SIGMA_SHIFT


def poisson_upper(count: int, confidence: float = 0.95) -> float:
    """One-sided upper confidence bound of a Poisson mean after observing ``count`` events.

    The ``lam`` with ``P(X <= count; lam) = 1 - confidence`` (the exact, Garwood bound).

    >>> round(poisson_upper(0), 4), round(poisson_upper(1), 4), round(poisson_upper(5), 3)
    (2.9957, 4.7439, 10.513)
    """
    if count < 0 or not 0 < confidence < 1:
        raise ValueError("count must be >= 0 and confidence in (0, 1)")
    alpha = 1.0 - confidence

    def cdf(lam: float) -> float:
        term = total = math.exp(-lam)
        for k in range(1, count + 1):
            term *= lam / k
            total += term
        return total

    lo, hi = 0.0, max(1.0, 2.0 * count + 10.0)
    while cdf(hi) > alpha:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if cdf(mid) > alpha:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * hi:
            break
    return 0.5 * (lo + hi)


def quality_kpis(parts: pd.DataFrame, warmup_s: float, until_s: float) -> dict[str, Any]:
    """Outgoing and first-pass DPMO and sigma levels of the units that left through sinks in the window."""
    shipped = parts[(parts["fate"] == "out") & (parts["left_s"] >= warmup_s)]

    def total(col: str) -> int:
        return int(shipped[col].sum()) if col in shipped else 0

    defects, made, opportunities = total("defects"), total("defects_made"), total("opportunities")
    dpmo = defects / opportunities * 1e6 if opportunities else math.nan
    first_pass = made / opportunities * 1e6 if opportunities else math.nan
    upper = poisson_upper(defects) / opportunities * 1e6 if opportunities else math.nan
    return {
        "defects_shipped": defects,
        "defects_made_shipped": made,
        "opportunities_shipped": opportunities,
        "units_defective_shipped": int((shipped["defects"] > 0).sum()) if "defects" in shipped else 0,
        "dpmo": dpmo,
        "dpmo_upper95": upper,
        "sigma_level": sigma_level(dpmo) if opportunities else math.nan,
        "sigma_level_lower95": sigma_level(upper) if opportunities else math.nan,
        "dpmo_first_pass": first_pass,
        "sigma_level_first_pass": sigma_level(first_pass) if opportunities else math.nan,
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


def _shipped_at(orders: pd.DataFrame, parts: pd.DataFrame) -> np.ndarray:
    """Per order (in ``orders``' row order), the time its unit shipped (s), NaN if it has not."""
    out = parts[(parts["fate"] == "out") & (parts["order"] != "")][["order", "left_s"]]
    merged = orders[["order_id"]].merge(out, left_on="order_id", right_on="order", how="left")
    return merged["left_s"].to_numpy(dtype=float)


def order_backlog(orders: pd.DataFrame, parts: pd.DataFrame, times_s: Any) -> pd.DataFrame:
    """The order book at each time in ``times_s`` (s): a tidy frame for the timeseries table.

    Rows ``(time_s, entity="orders", metric, value)`` with metrics ``placed`` and
    ``shipped`` (cumulative counts since the start), ``open`` (placed and not yet
    shipped) and ``open_late`` (open and past their due time). Over capacity the
    ``open`` series grows; at a sustainable load it stays level.

    >>> o = pd.DataFrame({"order_id": ["a", "b"], "placed_s": [0.0, 10.0], "due_s": [50.0, 60.0]})
    >>> p = pd.DataFrame({"order": ["a"], "fate": ["out"], "left_s": [40.0]})
    >>> order_backlog(o, p, [30, 100]).pivot(index="time_s", columns="metric", values="value")["open"].tolist()
    [2.0, 1.0]
    """
    times = np.asarray(list(times_s), dtype=float)
    cols = ["time_s", "entity", "metric", "value"]
    if orders.empty or not len(times):
        return pd.DataFrame(columns=cols)
    placed = np.sort(orders["placed_s"].to_numpy(dtype=float))
    shipped_at = _shipped_at(orders, parts)
    shipped = np.sort(shipped_at[~np.isnan(shipped_at)])
    n_placed = np.searchsorted(placed, times, side="right")
    n_shipped = np.searchsorted(shipped, times, side="right")
    due = orders["due_s"].to_numpy(dtype=float)
    t_placed = orders["placed_s"].to_numpy(dtype=float)
    done = np.where(np.isnan(shipped_at), np.inf, shipped_at)
    late = [int(((t_placed <= t) & (done > t) & (due < t)).sum()) for t in times]
    frames = [
        pd.DataFrame({"time_s": times, "entity": "orders", "metric": name, "value": np.asarray(v, dtype=float)})
        for name, v in (
            ("placed", n_placed),
            ("shipped", n_shipped),
            ("open", n_placed - n_shipped),
            ("open_late", late),
        )
    ]
    return pd.concat(frames, ignore_index=True)[cols]

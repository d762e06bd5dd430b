"""Overall equipment effectiveness (OEE) and the six big losses, from the stations table.

Every server of a station is in one of the eight equipment states; the stations
table holds the share of server time in each over the observation window. With
the shares ``u`` (productive, ``utilization``), ``su`` (setup), ``st``
(starved), ``b`` (blocked), ``d`` (down: waiting for or in repair), ``sd``
(scheduled-down) and ``off`` (off-shift), which sum to 1:

* **planned time** excludes off-shift and scheduled-down:
  ``planned_share = P = 1 - off - sd`` (the rest is not planned for production);
* **run time** is planned time minus down and setup time: ``R = P - d - su = u + st + b``;
* ``availability = R / P``;
* ``performance = u * f / R``, with the **speed factor** ``f = ideal x (parts_out
  + parts_scrapped) / productive time`` when an ideal cycle (s per part per
  server) is given for the station, else ``f = 1``. Productive time is ``u x
  servers x observed_s`` server-seconds. ``f < 1``: slower than ideal; ``f > 1``
  means the ideal cycle is slower than what was achieved (the reduced-speed loss
  is then negative: give the fastest possible cycle);
* ``quality = parts_out / (parts_out + parts_scrapped)`` (good parts over parts
  made, scrapped ones included; 1 when the station made none);
* ``oee = availability x performance x quality = u * f * quality / P``.

The six big losses, as shares of planned time, so that they and ``oee`` sum to 1
per station (exactly, up to rounding):

========================  =====================================================
``breakdowns``            ``d / P`` (availability loss)
``setup_adjustments``     ``su / P`` (availability loss)
``small_stops``           ``(st + b) / P``: starved and blocked within run time
``reduced_speed``         ``u (1 - f) / P``
``startup_rejects``       0 (the stations table does not tell scrap after a
                          start-up or setup from other scrap)
``production_rejects``    ``u f (1 - quality) / P``: all scrap
========================  =====================================================

Only equipment (rows with ``servers > 0``) is rated; stations without planned
time (``P = 0``) get NaN. :func:`line_oee` rates the line by its bottleneck
station; :func:`oee_waterfall` lays a station's losses out for a waterfall plot.

>>> import pandas as pd
>>> st = pd.DataFrame(
...     {
...         "kind": ["machine"], "servers": [1], "utilization": [0.45], "setup_share": [0.05],
...         "starved_share": [0.1], "blocked_share": [0.05], "down_share": [0.15],
...         "scheduled_down_share": [0.0], "off_shift_share": [0.2], "parts_out": [90], "parts_scrapped": [10],
...     },
...     index=pd.Index(["m1"], name="station"),
... )
>>> row = oee_table(st).loc["m1"]
>>> [round(float(row[c]), 6) for c in ("planned_share", "availability", "performance", "quality", "oee")]
[0.8, 0.75, 0.75, 0.9, 0.50625]
>>> round(float(row[list(SIX_BIG_LOSSES)].sum() + row["oee"]), 12)
1.0
>>> oee_waterfall(row)["step"].tolist()[:2], oee_waterfall(row)["step"].tolist()[-1]
(['planned', 'breakdowns'], 'oee')
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["OEE_COLUMNS", "SIX_BIG_LOSSES", "line_oee", "oee_bottleneck", "oee_table", "oee_waterfall"]

#: The six big losses, in the order of the waterfall (availability, performance, quality).
SIX_BIG_LOSSES = (
    "breakdowns",
    "setup_adjustments",
    "small_stops",
    "reduced_speed",
    "startup_rejects",
    "production_rejects",
)

#: Columns of :func:`oee_table`, in order.
OEE_COLUMNS = ("planned_share", "availability", "performance", "quality", "oee", "speed_factor", *SIX_BIG_LOSSES)


def _col(stations: pd.DataFrame, name: str) -> pd.Series:
    if name in stations.columns:
        return stations[name].astype(float).fillna(0.0)
    return pd.Series(0.0, index=stations.index)


def oee_table(
    stations: pd.DataFrame,
    ideal_cycle_s: Mapping[str, float] | None = None,
    *,
    observed_s: float | None = None,
) -> pd.DataFrame:
    """OEE, its factors and the six big losses per equipment station.

    Args:
        stations: the stations table (``RunResult.stations``): ``servers``, the
            share columns, ``parts_out`` and ``parts_scrapped``.
        ideal_cycle_s: ideal (fastest) time per part of one server, s, by
            station name; stations not in it get the speed factor 1.
        observed_s: length of the observation window, s (``kpis["observed_s"]``);
            needed to turn ``utilization`` into productive seconds when
            ``ideal_cycle_s`` names a station of the table.

    Returns:
        Index ``station`` (rows with ``servers > 0``, in order); columns
        :data:`OEE_COLUMNS`: ``planned_share`` (share of the window), the
        factors ``availability``, ``performance``, ``quality``, ``oee``, the
        ``speed_factor`` used, and one column per loss of :data:`SIX_BIG_LOSSES`
        (share of planned time). See the module docstring for the definitions.

    Raises:
        ValueError: ``ideal_cycle_s`` names a station but ``observed_s`` is missing,
            or an ideal cycle is not > 0.
    """
    eq = stations[_col(stations, "servers") > 0]
    u = _col(eq, "utilization")
    su = _col(eq, "setup_share")
    st = _col(eq, "starved_share")
    b = _col(eq, "blocked_share")
    d = _col(eq, "down_share")
    planned = 1.0 - _col(eq, "off_shift_share") - _col(eq, "scheduled_down_share")
    run = u + st + b
    out_n = _col(eq, "parts_out")
    scrap_n = _col(eq, "parts_scrapped")
    made = out_n + scrap_n

    speed = pd.Series(1.0, index=eq.index)
    servers = dict(zip(eq.index, _col(eq, "servers").to_numpy(dtype=float), strict=True))
    productive = dict(zip(eq.index, u.to_numpy(dtype=float), strict=True))
    n_made = dict(zip(eq.index, made.to_numpy(dtype=float), strict=True))
    for name, ideal in (ideal_cycle_s or {}).items():
        if name not in eq.index:
            continue
        if not ideal > 0:
            raise ValueError(f"ideal cycle of {name!r} must be > 0 s, got {ideal!r}")
        if observed_s is None or not observed_s > 0:
            raise ValueError("observed_s (the window length, s) is needed with ideal_cycle_s")
        productive_s = productive[name] * servers[name] * observed_s
        if productive_s > 0:
            speed[name] = ideal * n_made[name] / productive_s

    quality = (out_n / made.where(made > 0)).fillna(1.0)
    p = planned.where(planned > 0)
    res = pd.DataFrame(index=pd.Index(eq.index, name="station"))
    res["planned_share"] = planned
    res["availability"] = run / p
    res["performance"] = (u * speed / run.where(run > 0)).where(p.notna())
    res["quality"] = quality.where(p.notna())
    res["oee"] = u * speed * quality / p
    res["speed_factor"] = speed
    res["breakdowns"] = d / p
    res["setup_adjustments"] = su / p
    res["small_stops"] = (st + b) / p
    res["reduced_speed"] = u * (1.0 - speed) / p
    res["startup_rejects"] = 0.0 * p
    res["production_rejects"] = u * speed * (1.0 - quality) / p
    return res[list(OEE_COLUMNS)]


def oee_bottleneck(stations: pd.DataFrame) -> str:
    """The station that rates the line in :func:`line_oee` by default.

    The equipment station with the largest active share of planned time,
    ``(utilization + setup_share + down_share) / planned_share`` (the states
    in which the active-period method of :mod:`factory.reports.bottleneck` calls
    a station active, with planned time as in :func:`oee_table`); the first
    such station on ties. The observed states decide, not the modelled
    capacity (``kpis["bottleneck"]`` comes from the capacity table, which
    covers only the station kinds with a modelled operation time).

    Raises:
        ValueError: the table has no equipment station.
    """
    eq = stations[_col(stations, "servers") > 0]
    if eq.empty:
        raise ValueError("the stations table has no equipment (no row with servers > 0)")
    planned = 1.0 - _col(eq, "off_shift_share") - _col(eq, "scheduled_down_share")
    active = (_col(eq, "utilization") + _col(eq, "setup_share") + _col(eq, "down_share")) / planned.where(planned > 0)
    values = active.fillna(-1.0).to_numpy()
    return str(eq.index[int(np.argmax(values))])


def line_oee(
    stations: pd.DataFrame,
    kpis: Mapping[str, Any] | None = None,
    ideal_cycle_s: Mapping[str, float] | None = None,
    *,
    station: str | None = None,
) -> dict[str, float]:
    """Line OEE: the OEE of the line's bottleneck station.

    The bottleneck sets the pace of the line, so the line's effectiveness is the
    bottleneck's. The bottleneck is ``station`` when given (for instance
    ``bottleneck(res.events, res.until_s, res.warmup_s)`` of
    :mod:`factory.reports.bottleneck`), else :func:`oee_bottleneck`. Returned
    keys: ``planned_share``, ``availability``, ``performance``, ``quality``,
    ``oee`` and the six losses of that station (as in :func:`oee_table`), and
    ``output_oee``: good output of the whole line against the bottleneck's ideal
    capacity over its planned time, ``kpis["parts_out"] x ideal / (servers x
    planned_share x kpis["observed_s"])`` (NaN without ``kpis`` or without an
    ideal cycle for the bottleneck). It differs from ``oee`` where parts are
    scrapped after the bottleneck or where the line's output is not the
    bottleneck's.

    Args:
        stations: the stations table.
        kpis: the run's KPIs (``parts_out``, ``observed_s``), optional.
        ideal_cycle_s: ideal time per part of one server, s, by station name
            (needs ``kpis["observed_s"]`` when it names the bottleneck).
        station: the bottleneck station's name (default: :func:`oee_bottleneck`).

    Raises:
        ValueError: no equipment station, ``station`` is not equipment of the
            table, or an ideal cycle for the bottleneck without ``kpis``.
    """
    name = oee_bottleneck(stations) if station is None else station
    eq = stations[_col(stations, "servers") > 0]
    if name not in eq.index:
        raise ValueError(f"station {name!r} is not equipment of the stations table")
    observed = None if kpis is None else kpis.get("observed_s")
    observed_s = float(observed) if observed is not None else None
    cycles = ideal_cycle_s or {}
    table = oee_table(eq.loc[[name]], cycles, observed_s=observed_s)
    row: dict[Any, Any] = table.to_dict("index")[name]
    out = {col: float(row[col]) for col in ("planned_share", "availability", "performance", "quality", "oee")}
    out.update({loss: float(row[loss]) for loss in SIX_BIG_LOSSES})
    out_oee = math.nan
    if kpis is not None and name in cycles and observed_s:
        servers = float(_col(eq, "servers").to_dict()[name])
        planned_s = servers * float(row["planned_share"]) * observed_s
        if planned_s > 0:
            out_oee = float(kpis["parts_out"]) * float(cycles[name]) / planned_s
    out["output_oee"] = out_oee
    return out


def oee_waterfall(row: pd.Series) -> pd.DataFrame:
    """Ordered steps of a waterfall plot of one station's OEE (a row of :func:`oee_table`).

    Returns:
        Columns ``step``, ``value``, ``start``, ``end`` (shares of planned time):
        ``planned`` (value 1, from 0 to 1), then each loss of
        :data:`SIX_BIG_LOSSES` (value ``-loss``, from the previous end down to
        ``end = start - loss``), then ``oee`` (value ``oee``, from 0 to ``oee``).
        The last loss ends at ``oee`` (up to rounding).
    """
    steps: list[tuple[str, float, float, float]] = [("planned", 1.0, 0.0, 1.0)]
    level = 1.0
    for loss in SIX_BIG_LOSSES:
        v = float(row[loss])
        steps.append((loss, -v, level, level - v))
        level -= v
    oee = float(row["oee"])
    steps.append(("oee", oee, 0.0, oee))
    return pd.DataFrame(steps, columns=["step", "value", "start", "end"])

"""Observed availability, MTBF and MTTR per station, from the events and stations tables.

For every equipment station (a row of the stations table with ``servers > 0``),
over the observation window ``[warmup_s, until_s]``:

* ``failures``: the ``fail`` events of its servers (``cells/<station>/<i>``) at
  times in ``[warmup_s, until_s)``;
* ``downtime_s``: server-seconds down (``down-waiting-repair`` or
  ``down-in-repair``), from the state rows (:func:`~factory.reports.bottleneck.state_intervals`);
* ``uptime_s``: the other server-seconds of the window, ``servers x (until_s -
  warmup_s) - downtime_s`` (idle, blocked, off-shift and maintenance included:
  time not failed);
* ``availability = uptime_s / (uptime_s + downtime_s)``, the observed,
  time-based availability; it equals ``1 - down_share`` of the stations table,
  computed there from the servers' own state accounting;
* ``mtbf_s = uptime_s / failures``: mean up time between failures per server;
  with an ``always`` failure clock it estimates the mean time to failure
  (MTTF). With a ``busy`` clock it is longer than the configured MTTF (idle
  time counts as up);
* ``mttr_s``: the mean time from a ``fail`` event to the ``repair`` event of the
  same server and failure mode (paired in order), over failures that began in
  the window and were repaired by ``until_s``: time to restore, including any
  wait for a repair crew.

``mtbf_s`` and ``mttr_s`` are NaN where there was no failure (or no completed
repair). Times are seconds. This availability (time not failed over all time)
differs from OEE's (:mod:`factory.reports.oee`), which is over planned time and
also counts setup as lost.

>>> import pandas as pd
>>> ev = pd.DataFrame(
...     {
...         "time_s": [10.0, 10.0, 14.0, 14.0],
...         "kind": ["fail", "state", "repair", "state"],
...         "entity": ["cells/m1/0"] * 4,
...         "part": [-1] * 4,
...         "info": ["jam", "down-in-repair", "jam", "productive"],
...     }
... )
>>> st = pd.DataFrame({"kind": ["machine"], "servers": [1]}, index=pd.Index(["m1"], name="station"))
>>> availability_table(ev, st, until_s=20.0).loc["m1"].tolist()
[1.0, 16.0, 4.0, 0.8, 16.0, 4.0]
"""

from __future__ import annotations

from collections import defaultdict, deque

import numpy as np
import pandas as pd

from .bottleneck import state_intervals

__all__ = ["AVAILABILITY_COLUMNS", "DOWN_STATE_NAMES", "availability_table"]

#: Columns of :func:`availability_table`, in order.
AVAILABILITY_COLUMNS = ("failures", "uptime_s", "downtime_s", "availability", "mtbf_s", "mttr_s")

#: The state names that count as down.
DOWN_STATE_NAMES = ("down-waiting-repair", "down-in-repair")

_SERVER = r"^cells/(?P<station>[^/]+)/\d+$"


def _repair_times(events: pd.DataFrame, warmup_s: float, until_s: float) -> dict[str, list[float]]:
    """Per station, fail -> repair durations (s) of failures begun in the window and repaired by ``until_s``."""
    fr = events[events["kind"].isin(("fail", "repair"))]
    station = fr["entity"].astype(str).str.extract(_SERVER)["station"]
    fr = fr[station.notna().to_numpy()]
    station = station[station.notna()]
    open_fails: dict[tuple[str, str], deque[float]] = defaultdict(deque)
    out: dict[str, list[float]] = defaultdict(list)
    for t, kind, entity, info, name in zip(
        fr["time_s"].to_numpy(dtype=float),
        fr["kind"].to_numpy(),
        fr["entity"].astype(str).to_numpy(),
        fr["info"].astype(str).to_numpy(),
        station.to_numpy(),
        strict=True,
    ):
        key = (entity, info)
        if kind == "fail":
            open_fails[key].append(float(t))
        elif open_fails[key]:
            t0 = open_fails[key].popleft()
            if warmup_s <= t0 < until_s and t <= until_s:
                out[str(name)].append(float(t) - t0)
    return out


def availability_table(
    events: pd.DataFrame, stations: pd.DataFrame, until_s: float, warmup_s: float = 0.0
) -> pd.DataFrame:
    """Failures, up and down time, observed availability, MTBF and MTTR per equipment station.

    Args:
        events: the events table (``state``, ``fail`` and ``repair`` rows are used;
            they are kept at the default events level ``summary``).
        stations: the stations table (index ``station``, column ``servers``).
        until_s: end of the window (the run's horizon), s.
        warmup_s: start of the window, s.

    Returns:
        Index ``station`` (the stations with ``servers > 0``, in the stations
        table's order); columns :data:`AVAILABILITY_COLUMNS` (see the module
        docstring; ``uptime_s`` and ``downtime_s`` are server-seconds).

    Raises:
        ValueError: an empty events table (the run kept no events: its
            availability cannot be observed), or an invalid window.
    """
    if len(events) == 0:
        raise ValueError("the events table is empty (run with events='summary' or 'full' to keep state events)")
    span = until_s - warmup_s
    eq = stations[stations["servers"].fillna(0).astype(int) > 0]
    iv = state_intervals(events, until_s, warmup_s)
    down = iv[iv["state"].isin(DOWN_STATE_NAMES)]
    downtime = (down["end_s"] - down["start_s"]).groupby(down["station"]).sum()
    fails = events[events["kind"] == "fail"]
    t = fails["time_s"].to_numpy(dtype=float)
    fails = fails[(t >= warmup_s) & (t < until_s)]
    fail_station = fails["entity"].astype(str).str.extract(_SERVER)["station"].dropna()
    n_fail = fail_station.value_counts()
    repairs = _repair_times(events, warmup_s, until_s)

    rows = []
    for name, servers in zip(eq.index, eq["servers"].astype(int), strict=True):
        key = str(name)
        total = servers * span
        d = float(downtime.get(key, 0.0))
        n = int(n_fail.get(key, 0))
        up = total - d
        rep = repairs.get(key, [])
        rows.append(
            (
                n,
                up,
                d,
                up / total if total > 0 else np.nan,
                up / n if n else np.nan,
                float(np.mean(rep)) if n and rep else np.nan,
            )
        )
    out = pd.DataFrame(rows, index=pd.Index(eq.index, name="station"), columns=list(AVAILABILITY_COLUMNS))
    out["failures"] = out["failures"].astype(int)
    return out

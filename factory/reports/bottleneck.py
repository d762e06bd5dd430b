"""Bottleneck detection by the active-period method, from the events table's state rows.

Roser, Nakano & Tanaka (2001, 2002): a station is *active* while it works, is
set up, repaired or maintained, and *inactive* while it waits for a part
(starved), for room downstream (blocked) or for its shift (off-shift). At every
instant the *momentary bottleneck* is the station whose ongoing active period is
the longest (the whole period's length, not the part of it elapsed so far): it
is the station that held the flow up longest without interruption. Where the
active period of one momentary bottleneck overlaps that of the next, the
bottleneck *shifts*: during the overlap both stations are shifting bottlenecks;
otherwise the momentary bottleneck is the sole bottleneck.

* :func:`state_intervals` turns the ``state`` events of the servers into one
  row per (server, state) interval, clipped to the observation window.
* :func:`active_periods` gives the uninterrupted active periods of each station.
* :func:`bottleneck_shares` gives, per station, the share of the window it was
  the sole or a shifting bottleneck; :func:`bottleneck` names the station with
  the largest total share.

Servers are the entities ``cells/<station>/<i>`` of the ``state`` rows (sources
log their own state as ``cells/<source>`` and are left out; sinks have no
state); ``<station>`` is the station's name, the index of the stations table. A
server is *starved* from t = 0 until its first state event (servers start
starved and log only changes), and in the state of its last event until
``until_s``. A server that never logs a state is not seen. Times are seconds.

**Several servers.** A station is active while *all* its servers are active: as
long as one server is starved, blocked or off shift the station has spare
capacity and does not hold the flow up. (A single-server station is active
exactly while its server is.) The servers counted are those seen in the state
rows.

The momentary bottleneck is decided on the whole run from t = 0, with the
active periods' full lengths (a period that begins in the warm-up keeps its
length); only the time accounted is restricted to ``[warmup_s, until_s]``. A
period still running at ``until_s`` is cut there. Ties between equally long
periods go to the one that began first, then to the station seen first.

>>> import pandas as pd
>>> ev = pd.DataFrame(
...     {
...         "time_s": [0.0, 0.0, 12.0, 8.0, 18.0],
...         "kind": ["state"] * 5,
...         "entity": ["cells/a/0", "cells/b/0", "cells/a/0", "cells/b/0", "cells/b/0"],
...         "part": [-1] * 5,
...         "info": ["productive", "starved", "starved", "productive", "starved"],
...     }
... ).sort_values("time_s", kind="stable")
>>> active_periods(ev, until_s=20.0)[["station", "start_s", "end_s"]].to_numpy().tolist()
[['a', 0.0, 12.0], ['b', 8.0, 18.0]]
>>> shares = bottleneck_shares(ev, until_s=20.0)  # a: sole [0, 8), both shifting [8, 12), b: sole [12, 18)
>>> list(shares.columns), shares.loc["a"].tolist(), shares.loc["b"].tolist()
(['sole_share', 'shifting_share', 'total_share'], [0.4, 0.2, 0.6], [0.3, 0.2, 0.5])
>>> bottleneck(ev, until_s=20.0)
'a'
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

__all__ = [
    "ACTIVE_STATES",
    "INTERVAL_COLUMNS",
    "active_periods",
    "bottleneck",
    "bottleneck_shares",
    "state_intervals",
]

#: States in which a station is active (Roser et al.): working, setup, down, maintained.
ACTIVE_STATES: tuple[str, ...] = (
    "productive",
    "setup",
    "down-waiting-repair",
    "down-in-repair",
    "scheduled-down",
)

#: Columns of :func:`state_intervals`.
INTERVAL_COLUMNS = ("station", "server", "state", "start_s", "end_s")

_SERVER = r"^cells/(?P<station>[^/]+)/(?P<index>\d+)$"

#: The state of a server before its first state event (servers start starved).
_INITIAL_STATE = "starved"


def _empty_intervals() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "station": pd.Series([], dtype=object),
            "server": pd.Series([], dtype=object),
            "state": pd.Series([], dtype=object),
            "start_s": pd.Series([], dtype=float),
            "end_s": pd.Series([], dtype=float),
        }
    )


def _timeline(events: pd.DataFrame, until_s: float) -> pd.DataFrame:
    """Every server's intervals over ``[0, until_s]``, in station order (first seen), server index, time."""
    st = events[events["kind"] == "state"]
    parts = st["entity"].astype(str).str.extract(_SERVER)
    ok = parts["station"].notna().to_numpy()
    if not ok.any():
        return _empty_intervals()
    st = st[ok]
    parts = parts[ok]
    times = st["time_s"].to_numpy(dtype=float)
    server = st["entity"].astype(str).to_numpy()
    station = parts["station"].to_numpy()
    index = parts["index"].astype(int).to_numpy()
    state = st["info"].astype(str).to_numpy()
    # station order = first appearance in the log; within a station by server index; then log order
    first_seen = pd.unique(station)
    rank = {name: i for i, name in enumerate(first_seen)}
    st_rank = np.array([rank[s] for s in station])
    order = np.lexsort((np.arange(len(times)), index, st_rank))
    times, server, station, index, state = times[order], server[order], station[order], index[order], state[order]
    rows_station: list[np.ndarray] = []
    rows_server: list[np.ndarray] = []
    rows_state: list[np.ndarray] = []
    rows_start: list[np.ndarray] = []
    rows_end: list[np.ndarray] = []
    bounds = np.flatnonzero(np.r_[True, server[1:] != server[:-1], True])
    for a, b in itertools.pairwise(bounds):
        t = times[a:b]
        starts = np.r_[0.0, t]
        ends = np.r_[t, until_s]
        states = np.r_[np.array([_INITIAL_STATE], dtype=object), state[a:b].astype(object)]
        ends = np.minimum(ends, until_s)
        keep = ends > starts
        n = int(keep.sum())
        rows_station.append(np.full(n, station[a], dtype=object))
        rows_server.append(np.full(n, server[a], dtype=object))
        rows_state.append(states[keep])
        rows_start.append(starts[keep])
        rows_end.append(ends[keep])
    return pd.DataFrame(
        {
            "station": np.concatenate(rows_station),
            "server": np.concatenate(rows_server),
            "state": np.concatenate(rows_state),
            "start_s": np.concatenate(rows_start).astype(float),
            "end_s": np.concatenate(rows_end).astype(float),
        }
    )


def _clip(df: pd.DataFrame, warmup_s: float, until_s: float) -> pd.DataFrame:
    start = np.maximum(df["start_s"].to_numpy(dtype=float), warmup_s)
    end = np.minimum(df["end_s"].to_numpy(dtype=float), until_s)
    keep = end > start
    out = df[keep].copy()
    out["start_s"] = start[keep]
    out["end_s"] = end[keep]
    return out.reset_index(drop=True)


def _check_window(until_s: float, warmup_s: float) -> None:
    if not 0.0 <= warmup_s < until_s:
        raise ValueError(f"expected 0 <= warmup_s < until_s, got warmup_s={warmup_s!r}, until_s={until_s!r}")


def _require_events(events: pd.DataFrame) -> None:
    if len(events) == 0:
        raise ValueError("the events table is empty (run with events='summary' or 'full' to keep state events)")


def state_intervals(events: pd.DataFrame, until_s: float, warmup_s: float = 0.0) -> pd.DataFrame:
    """One row per (server, state) interval within ``[warmup_s, until_s]``.

    Args:
        events: the events table (columns ``time_s``, ``kind``, ``entity``, ``info``);
            its ``state`` rows of servers ``cells/<station>/<i>`` are used.
        until_s: end of the window (the run's horizon), s.
        warmup_s: start of the window, s.

    Returns:
        Columns ``station`` (name), ``server`` (path), ``state``, ``start_s``,
        ``end_s`` (s, clipped to the window; empty intervals dropped), ordered by
        station (as first seen in the log), server index and time. Per server
        the lengths sum to ``until_s - warmup_s``.
    """
    _check_window(until_s, warmup_s)
    return _clip(_timeline(events, until_s), warmup_s, until_s)


def _runs(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge sorted, non-overlapping intervals that touch (end == next start)."""
    if len(starts) == 0:
        return starts, ends
    new = np.r_[True, starts[1:] > ends[:-1]]
    idx = np.flatnonzero(new)
    last = np.r_[idx[1:] - 1, len(starts) - 1]
    return starts[idx], ends[last]


def _station_periods(timeline: pd.DataFrame, active_states: Iterable[str]) -> pd.DataFrame:
    """Active periods over the full timeline: station, start_s, end_s (a station is active when all servers are)."""
    active = set(active_states)
    out_station: list[str] = []
    out_start: list[np.ndarray] = []
    out_end: list[np.ndarray] = []
    for name, g in timeline.groupby("station", sort=False):
        servers = pd.unique(g["server"])
        n = len(servers)
        deltas_t: list[np.ndarray] = []
        deltas_v: list[np.ndarray] = []
        for _, gs in g.groupby("server", sort=False):
            flag = gs["state"].isin(active).to_numpy()
            s, e = _runs(gs["start_s"].to_numpy(dtype=float)[flag], gs["end_s"].to_numpy(dtype=float)[flag])
            deltas_t += [s, e]
            deltas_v += [np.ones(len(s)), -np.ones(len(e))]
        t = np.concatenate(deltas_t)
        if len(t) == 0:
            continue
        v = np.concatenate(deltas_v)
        uniq, inv = np.unique(t, return_inverse=True)
        count = np.cumsum(np.bincount(inv, weights=v))
        full = np.flatnonzero(np.rint(count) == n)  # all n servers active on [uniq[k], uniq[k+1])
        full = full[full < len(uniq) - 1]
        s, e = _runs(uniq[full], uniq[full + 1])
        out_station.append(str(name))
        out_start.append(s)
        out_end.append(e)
    if not out_station:
        return pd.DataFrame(
            {
                "station": pd.Series([], dtype=object),
                "start_s": pd.Series([], dtype=float),
                "end_s": pd.Series([], dtype=float),
            }
        )
    return pd.DataFrame(
        {
            "station": np.concatenate(
                [np.full(len(s), n, dtype=object) for n, s in zip(out_station, out_start, strict=True)]
            ),
            "start_s": np.concatenate(out_start),
            "end_s": np.concatenate(out_end),
        }
    )


def active_periods(
    events: pd.DataFrame,
    until_s: float,
    warmup_s: float = 0.0,
    active_states: Sequence[str] = ACTIVE_STATES,
) -> pd.DataFrame:
    """The uninterrupted active periods of every station (Roser et al. 2001), s.

    A server is active in ``active_states`` (default :data:`ACTIVE_STATES`:
    productive, setup, down-waiting-repair, down-in-repair, scheduled-down;
    inactive when starved, blocked or off-shift); a station is active while all
    its servers are (see the module docstring).

    Returns:
        Columns ``station``, ``start_s``, ``end_s`` (clipped to ``[warmup_s,
        until_s]``) and ``length_s``: the whole period's length from the run's
        timeline (periods that began before ``warmup_s`` keep their full length;
        periods still running are cut at ``until_s``). Ordered by station (as
        first seen in the log), then time.
    """
    _check_window(until_s, warmup_s)
    periods = _station_periods(_timeline(events, until_s), active_states)
    periods["length_s"] = periods["end_s"] - periods["start_s"]
    return _clip(periods, warmup_s, until_s)


def _measure(intervals: list[tuple[float, float]], lo: float, hi: float) -> float:
    """Length of the union of ``intervals`` within ``[lo, hi]``."""
    total = 0.0
    cur_s = cur_e = -np.inf
    for s, e in sorted(intervals):
        s, e = max(s, lo), min(e, hi)
        if e <= s:
            continue
        if s > cur_e:
            if cur_e > cur_s:
                total += cur_e - cur_s
            cur_s, cur_e = s, e
        else:
            cur_e = max(cur_e, e)
    if cur_e > cur_s:
        total += cur_e - cur_s
    return total


def bottleneck_shares(events: pd.DataFrame, until_s: float, warmup_s: float = 0.0) -> pd.DataFrame:
    """Share of the window ``[warmup_s, until_s]`` each station was the sole or a shifting bottleneck.

    Returns:
        Index ``station`` (every station with servers in the state rows, as first
        seen in the log); columns ``sole_share`` (momentary bottleneck outside any
        overlap with the previous or next bottleneck's active period),
        ``shifting_share`` (inside such an overlap; the overlap counts for both
        stations, so shifting shares summed over stations count it twice) and
        ``total_share = sole_share + shifting_share``. The sole shares sum to at
        most 1 (less where no station is active).

    Raises:
        ValueError: an empty events table (the run kept no events).
    """
    _check_window(until_s, warmup_s)
    _require_events(events)
    timeline = _timeline(events, until_s)
    names = [str(s) for s in pd.unique(timeline["station"])]
    periods = _station_periods(timeline, ACTIVE_STATES)
    rank = {name: i for i, name in enumerate(names)}
    p_station = periods["station"].to_numpy()
    p_start = periods["start_s"].to_numpy(dtype=float)
    p_end = periods["end_s"].to_numpy(dtype=float)
    by_start = np.argsort(p_start, kind="stable")
    bounds = np.unique(np.r_[p_start, p_end])

    # sweep: the momentary bottleneck on each elementary interval [bounds[k], bounds[k+1])
    segments: list[tuple[int, float, float]] = []  # (period id, start, end)
    heap: list[tuple[float, float, int, int]] = []
    nxt = 0
    for k in range(len(bounds) - 1):
        t, t_next = float(bounds[k]), float(bounds[k + 1])
        while nxt < len(by_start) and p_start[by_start[nxt]] <= t:
            i = int(by_start[nxt])
            heapq.heappush(heap, (-(p_end[i] - p_start[i]), p_start[i], rank[p_station[i]], i))
            nxt += 1
        while heap and p_end[heap[0][3]] <= t:
            heapq.heappop(heap)
        if not heap:
            continue
        pid = heap[0][3]
        if segments and segments[-1][0] == pid and segments[-1][2] == t:
            segments[-1] = (pid, segments[-1][1], t_next)
        else:
            segments.append((pid, t, t_next))

    own: dict[str, list[tuple[float, float]]] = {n: [] for n in names}
    shifting: dict[str, list[tuple[float, float]]] = {n: [] for n in names}
    for pid, s, e in segments:
        own[str(p_station[pid])].append((s, e))
    for (p, _, _), (q, _, _) in itertools.pairwise(segments):
        i, j = int(p), int(q)
        lo, hi = max(p_start[i], p_start[j]), min(p_end[i], p_end[j])
        if hi > lo and p_station[i] != p_station[j]:
            shifting[str(p_station[i])].append((float(lo), float(hi)))
            shifting[str(p_station[j])].append((float(lo), float(hi)))

    span = until_s - warmup_s
    rows = []
    for name in names:
        total = _measure(own[name] + shifting[name], warmup_s, until_s)
        shift = _measure(shifting[name], warmup_s, until_s)
        rows.append((total - shift, shift, total))
    out = pd.DataFrame(
        np.array(rows, dtype=float).reshape(-1, 3) / span,
        index=pd.Index(names, name="station", dtype=object),
        columns=["sole_share", "shifting_share", "total_share"],
    )
    return out


def bottleneck(events: pd.DataFrame, until_s: float, warmup_s: float = 0.0) -> str:
    """The station with the largest total bottleneck share (ties: larger sole share, then first seen).

    Raises:
        ValueError: no station logged a state (or the run kept no events).
    """
    shares = bottleneck_shares(events, until_s, warmup_s)
    if shares.empty:
        raise ValueError("no station with servers in the events' state rows")
    order = np.lexsort((np.arange(len(shares)), -shares["sole_share"].to_numpy(), -shares["total_share"].to_numpy()))
    return str(shares.index[order[0]])

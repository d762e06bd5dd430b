"""Helpers shared by the validation tests: replications, theory checks, Little's law, CTMCs.

Statistical method: R independent replications with fixed seeds; SE = sample SD /
sqrt(R); a check asserts |mean - theory| < Z standard errors (Z = 4: under a
correct engine the standardised error is ~ t with R - 1 dof, so a single check
fails by chance with probability ~0.5 % for R = 6..8; the fixed seeds make the
outcome deterministic), and that its SE is below a stated share of the theory
value, so the band is tight enough to catch errors.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Hashable, Iterable, Sequence

import numpy as np
import pandas as pd
import pytest

import factory
from factory.reports import wip_integral_from_parts
from factory.sim.states import DOWN_STATES, STATE_NAMES

__all__ = [
    "URPP_PLACER_LINE",
    "Z",
    "assert_theory",
    "check_little",
    "down_intervals",
    "kpi",
    "replicate",
    "solve_ctmc",
    "station",
]

#: |sim - theory| must be below Z standard errors.
Z = 4.0

#: A placer: 2 s index, 3 A and 2 B placed at 1 s each from feeders of 100; boards at 0 s and 100 s.
PLACER_TWO_BOARDS = """
[[sources]]
name = "boards"
part = "board"
schedule = [{ at = "0s" }, { at = "100s" }]
to = "r1"
[[stations]]
name = "r1"
kind = "placer"
index = "2s"
cycle = "1s"
places = [{ part = "A", qty = 3 }, { part = "B", qty = 2 }]
feeders = [{ part = "A", capacity = 100 }, { part = "B", capacity = 100 }]
to = "out"
[[sinks]]
name = "out"
"""

#: A placer whose every operation's motion a 16-port URPP (3 versions, 5 ms deadline) computes when
#: ``controller = "urpp"``; a ``str.format`` template: ``{controller}`` and more ``[urpp]`` keys ``{urpp}``.
URPP_PLACER_LINE = """
[[sources]]
name = "boards"
part = "board"
interarrival = "30s"
to = "r1"
[[stations]]
name = "r1"
kind = "placer"
index = "2s"
cycle = "1s"
places = [{{ part = "A", qty = 3 }}]
feeders = [{{ part = "A", capacity = 1000000 }}]
controller = "{controller}"
safe_stop_recovery = "2m"
to = "out"
[[sinks]]
name = "out"
[urpp]
n_ports = 16
versions = 3
deadline = "5ms"
{urpp}
"""


def check_little(res: factory.RunResult) -> None:
    """Exact WIP identity and Little's law over [warmup, until].

    1. The recorder's time integral of WIP equals the part-seconds inside the
       window from per-part timestamps (``wip_integral_from_parts``), rel. 1e-9.
    2. L = lambda W for the parts that left in the window (out, scrap, consume):
       L*T - sum(W_i) consists of at most wip_start + wip_end boundary terms, each
       no longer than the longest stay, so |L - lambda W| <= (wip_start + wip_end)
       * max_stay / T (rigorous, shrinking as 1/T).
    3. If every departure is a finished part, the same for the KPIs:
       wip_mean ~ throughput_per_hour / 3600 * lead_time_mean_s.
    """
    k = res.kpis
    p = res.parts
    t0, t1 = res.warmup_s, res.until_s
    span = t1 - t0
    area = k["wip_mean"] * span
    exact = wip_integral_from_parts(p, t0, t1)
    assert exact == pytest.approx(area, rel=1e-9, abs=1e-9), (exact, area)

    entered = p["entered_s"].to_numpy(float)
    left = p["left_s"].to_numpy(float)
    fate = p["fate"].to_numpy()
    inside = ~np.isnan(entered)
    dep = inside & np.isin(fate, ("out", "scrap", "consume")) & (left >= t0)
    live = inside & ((fate == "wip") | (left >= t0))
    stay = np.where(np.isnan(left), t1, left) - entered
    max_stay = float(stay[live].max()) if live.any() else 0.0
    bound = (k["wip_start"] + k["wip_end"]) * max_stay / span + 1e-9
    n_dep = int(dep.sum())
    lam_w = (stay[dep].sum() / span) if n_dep else 0.0
    assert abs(k["wip_mean"] - lam_w) <= bound, (k["wip_mean"], lam_w, bound)
    if n_dep and n_dep == k["parts_out"]:
        little = k["throughput_per_hour"] / 3600.0 * k["lead_time_mean_s"]
        assert abs(k["wip_mean"] - little) <= bound, (k["wip_mean"], little, bound)


def replicate(scn: factory.Scenario, seeds: Iterable[int], until: str, warmup: str) -> list[factory.RunResult]:
    """Independent replications (one per seed); each is checked with Little's law."""
    out = []
    for seed in seeds:
        res = factory.run(scn, seed=seed, until=until, warmup=warmup, events="none")
        check_little(res)
        out.append(res)
    return out


def assert_theory(label: str, values: Sequence[float], theory: float, max_rel_se: float) -> None:
    """Replication mean within Z standard errors of ``theory``; SE below ``max_rel_se`` * |theory|."""
    x = np.asarray(values, dtype=float)
    assert len(x) >= 5 and np.isfinite(x).all(), (label, x)
    mean = float(x.mean())
    se = float(x.std(ddof=1) / math.sqrt(len(x)))
    print(f"{label}: sim {mean:.6g} +- {se:.3g} (SE, R={len(x)}), theory {theory:.6g}, z={(mean - theory) / se:+.2f}")
    assert se <= max_rel_se * abs(theory), f"{label}: SE {se:.3g} too large for a meaningful test"
    assert abs(mean - theory) < Z * se, f"{label}: sim {mean:.6g} +- {se:.3g}, theory {theory:.6g}"


def station(runs: Sequence[factory.RunResult], name: str, col: str) -> list[float]:
    return [float(r.stations.loc[name, col]) for r in runs]


def kpi(runs: Sequence[factory.RunResult], key: str) -> list[float]:
    return [float(r.kpis[key]) for r in runs]


def down_intervals(events: pd.DataFrame, server: str, until_s: float) -> list[tuple[float, float]]:
    """The intervals ``(start_s, end_s)`` in which ``server`` (``cells/<station>/<i>``) was in a down
    state (down-waiting-repair or down-in-repair), from the ``state`` events of the event log in log
    order; one still down at the end closes at ``until_s``."""
    down = {STATE_NAMES[s] for s in DOWN_STATES}
    states = events[(events["kind"] == "state") & (events["entity"] == server)]
    out: list[tuple[float, float]] = []
    since: float | None = None
    for t, info in zip(states["time_s"].tolist(), states["info"].tolist(), strict=True):
        if info in down and since is None:
            since = t
        elif info not in down and since is not None:
            out.append((since, t))
            since = None
    if since is not None:
        out.append((since, until_s))
    return out


def solve_ctmc(initial: Hashable, moves: Callable[[Hashable], list[tuple[Hashable, float]]]):
    """Stationary distribution of the (irreducible) CTMC reachable from ``initial``.

    ``moves(s)`` lists ``(next_state, rate)``; returns (states, pi) with pi Q = 0
    and sum(pi) = 1 (one balance equation replaced by the normalisation, solved
    with ``numpy.linalg.solve``).
    """
    index = {initial: 0}
    states = [initial]
    todo = deque([initial])
    edges = []
    while todo:
        s = todo.popleft()
        for t, rate in moves(s):
            if t not in index:
                index[t] = len(states)
                states.append(t)
                todo.append(t)
            edges.append((index[s], index[t], rate))
    n = len(states)
    q = np.zeros((n, n))
    for i, j, rate in edges:
        if i != j:
            q[i, j] += rate
            q[i, i] -= rate
    a = q.T.copy()
    a[-1, :] = 1.0
    b = np.zeros(n)
    b[-1] = 1.0
    pi = np.linalg.solve(a, b)
    assert np.abs(pi @ q).max() < 1e-12 and pi.min() > -1e-12
    return states, pi

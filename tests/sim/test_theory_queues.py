"""Single-station validation of the engine against queueing theory.

Every simulated quantity is compared with an exact result:

* M/M/1 (lambda = 1/60 s, mu = 1/48 s): utilisation rho, Wq = rho / (mu - lambda),
  W, L, Lq, throughput; lead time also by batch means within one long run.
* M/M/3 (lambda = 1/20 s, mean service 48 s): Erlang-C mean wait in queue.
* M/M/1 with breakdowns whose clock runs ``always`` (exponential ttf/ttr, policy
  resume): down share MTTR / (MTTF + MTTR), and L, W, Wq from a closed form
  derived below (cross-checked against a truncated CTMC solved with numpy).
* M/M/1 with breakdowns on the ``busy`` clock: an M/G/1 queue whose service is the
  completion time (service plus the repairs that interrupt it), so Wq follows
  from Pollaczek-Khinchine and the down share is rho * MTTR / MTTF.

Statistical method: R independent replications (fixed seeds 1..R, or a distinct
range per test) each give one estimate; the standard error is the sample standard
deviation over sqrt(R). Each assertion is ``|mean - theory| < 4 SE``. Under the
null hypothesis (engine correct) the replication means are ~ t with R - 1 degrees
of freedom, so with R = 8 one check fails by chance with probability ~0.5 %
(~6e-5 under normality); with fixed seeds the outcome is deterministic anyway.
To make sure a check has power, each one also asserts that its SE is below a
stated share of the theoretical value (so a 4 SE band is a tight band).

Every run also passes :func:`check_little`: the exact identity between the
recorder's time-weighted WIP and the part-seconds from per-part timestamps, and
Little's law L = lambda W within a bound that shrinks as 1 / run length.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import Z, assert_theory, check_little, kpi, replicate, solve_ctmc, station

import factory

# ---------------------------------------------------------------------------
# helpers (kept local to this file, so that it stands alone)
# ---------------------------------------------------------------------------


def batch_means(x: np.ndarray, n_batches: int = 20) -> tuple[float, float]:
    """Grand mean and its standard error from ``n_batches`` consecutive batches."""
    m = len(x) // n_batches
    b = x[: m * n_batches].reshape(n_batches, m).mean(axis=1)
    return float(x.mean()), float(b.std(ddof=1) / math.sqrt(n_batches))


def single_station(interarrival: float, service: float, servers: int = 1, failures: str = "") -> factory.Scenario:
    """Poisson source -> one exponential station (unbounded queue) -> sink.

    The time-series interval is long (1000 h): the series is not used here and
    hourly samples would dominate the run time of long runs."""
    fail = f"\nfailures = {failures}" if failures else ""
    return factory.loads_scenario(
        f"""
[scenario]
name = "single-station"
until = "100h"
[results]
interval = "1000h"
[[sources]]
name = "in"
part = "w"
interarrival = {{ dist = "exponential", mean = {interarrival!r} }}
to = "m1"
[[stations]]
name = "m1"
servers = {servers}
process = {{ dist = "exponential", mean = {service!r} }}{fail}
to = "out"
[[sinks]]
name = "out"
"""
    )


# ---------------------------------------------------------------------------
# theory
# ---------------------------------------------------------------------------
def erlang_c(c: int, a: float) -> float:
    """Probability of waiting in M/M/c with offered load a = lambda / mu < c."""
    terms = sum(a**k / math.factorial(k) for k in range(c))
    top = a**c / math.factorial(c) * c / (c - a)
    return top / (terms + top)


def mmc_wq(lam: float, mu: float, c: int) -> float:
    """Mean wait in queue of M/M/c: C(c, a) / (c mu - lambda)."""
    return erlang_c(c, lam / mu) / (c * mu - lam)


def mm1_breakdowns(lam: float, mu: float, xi: float, eta: float) -> dict[str, float]:
    """M/M/1 whose server fails at rate xi whatever it does (clock ``always``) and
    is repaired at rate eta; preemptive resume (with exponential service this is
    the same as restart). States (n, up/down).

    Balance equations with generating functions P_u(z), P_d(z):
      down:  (lambda + eta) p_d(n) = lambda p_d(n-1) + xi p_u(n)
             =>  P_d(z) = xi P_u(z) / D(z),  D(z) = lambda (1 - z) + eta
      up:    P_u(z) = mu p_u(0) / f(z),  f(z) = mu - lambda z - xi lambda z / D(z)
    With availability A = eta / (xi + eta): P_u(1) = A gives p_u(0) = A - rho, and
      L = P_u'(1) + P_d'(1)
        = lambda [1 + xi (eta + lambda) / eta^2] / (mu - lambda / A) + xi A lambda / eta^2.
    P(n = 0) = p_u(0) (1 + xi / (lambda + eta)); Lq = L - (1 - P(n = 0)).
    """
    a = eta / (xi + eta)
    assert lam < mu * a
    rho = lam / mu
    L = lam * (1 + xi * (eta + lam) / eta**2) / (mu - lam / a) + xi * a * lam / eta**2
    pu0 = a - rho
    p0 = pu0 * (1 + xi / (lam + eta))
    lq = L - (1 - p0)
    return {"L": L, "W": L / lam, "Lq": lq, "Wq": lq / lam, "down": 1 - a, "starved": pu0, "util": rho}


def mm1_breakdowns_ctmc(lam: float, mu: float, xi: float, eta: float, n_max: int) -> dict[str, float]:
    """The same model as :func:`mm1_breakdowns`, as a CTMC truncated at ``n_max``."""

    def moves(s):
        n, up = s
        out = [((n, 1 - up), xi if up else eta)]
        if n < n_max:
            out.append(((n + 1, up), lam))
        if up and n >= 1:
            out.append(((n - 1, up), mu))
        return out

    states, pi = solve_ctmc((0, 1), moves)
    n = np.array([s[0] for s in states])
    up = np.array([s[1] for s in states])
    tail = float(pi[n > n_max - 10].sum())
    L = float(pi @ n)
    lq = float(pi @ np.maximum(n - 1, 0))
    return {
        "L": L,
        "Lq": lq,
        "W": L / lam,
        "Wq": lq / lam,
        "down": float(pi[up == 0].sum()),
        "starved": float(pi[(up == 1) & (n == 0)].sum()),
        "util": float(pi[(up == 1) & (n >= 1)].sum()),
        "tail": tail,
    }


def mg1_busy_breakdowns(lam: float, es: float, mttf: float, mttr: float) -> dict[str, float]:
    """M/M/1 whose ttf clock runs only while working (exponential ttf, repairs R
    with E[R] = mttr, E[R^2] = 2 mttr^2), policy resume.

    A part's completion time C = S + sum of the N repairs during its service,
    N | S ~ Poisson(S / mttf); completion times are i.i.d. and independent of the
    arrivals (memoryless ttf, frozen while idle), so the queue is M/G/1 with
      E[C]   = E[S] (1 + mttr / mttf)
      Var[C] = Var[S] (1 + mttr / mttf)^2 + E[S] E[R^2] / mttf
      Wq     = lambda E[C^2] / (2 (1 - lambda E[C]))          (Pollaczek-Khinchine)
    Productive share = lambda E[S]; failures come at rate (productive share) / mttf,
    so the down share is lambda E[S] mttr / mttf.
    """
    ec = es * (1 + mttr / mttf)
    var_c = es**2 * (1 + mttr / mttf) ** 2 + es * 2 * mttr**2 / mttf
    ec2 = var_c + ec**2
    assert lam * ec < 1
    wq = lam * ec2 / (2 * (1 - lam * ec))
    return {
        "Wq": wq,
        "W": wq + ec,
        "L": lam * (wq + ec),
        "Lq": lam * wq,
        "down": lam * es * mttr / mttf,
        "util": lam * es,
    }


def test_theory_formulas_self_consistent() -> None:
    """The closed forms used below agree with independent calculations."""
    # Erlang C: c = 1 is M/M/1 (P(wait) = rho); a truncated birth-death CTMC gives C.
    assert erlang_c(1, 0.8) == pytest.approx(0.8)
    assert mmc_wq(1 / 60, 1 / 48, 1) == pytest.approx(192.0)
    lam, mu, c = 1 / 20, 1 / 48, 3

    def bd(n):
        out = [(n + 1, lam)] if n < 400 else []
        if n > 0:
            out.append((n - 1, min(n, c) * mu))
        return out

    states, pi = solve_ctmc(0, bd)
    n = np.array(states)
    assert float(pi[n >= c].sum()) == pytest.approx(erlang_c(c, lam / mu), rel=1e-9)
    assert float(pi @ np.maximum(n - c, 0)) / lam == pytest.approx(mmc_wq(lam, mu, c), rel=1e-9)
    # Breakdowns on the always clock: closed form == truncated CTMC.
    for args, n_max in [((1 / 60, 1 / 40, 1 / 1200, 1 / 120), 300), ((1 / 60, 1 / 40, 1 / 1800, 1 / 300), 600)]:
        cf = mm1_breakdowns(*args)
        ct = mm1_breakdowns_ctmc(*args, n_max=n_max)
        assert abs(ct["tail"]) < 1e-10
        for key in ("L", "Lq", "down", "starved", "util"):
            assert ct[key] == pytest.approx(cf[key], rel=1e-6), key
    # Without failures both reduce to M/M/1.
    assert mm1_breakdowns(1 / 60, 1 / 48, 1e-12, 1.0)["Wq"] == pytest.approx(192.0, rel=1e-6)
    assert mg1_busy_breakdowns(1 / 60, 48.0, 1e12, 1.0)["Wq"] == pytest.approx(192.0, rel=1e-6)


# ---------------------------------------------------------------------------
# M/M/1
# ---------------------------------------------------------------------------
def test_mm1_against_theory() -> None:
    """M/M/1, lambda = 1/60 s, mu = 1/48 s: rho = 0.8, Wq = rho / (mu - lambda) = 192 s,
    W = 240 s, L = 4, Lq = 3.2. 8 replications of 600 h (~35 000 parts each)."""
    lam, mu = 1 / 60, 1 / 48
    rho = lam / mu
    wq = rho / (mu - lam)
    w = 1 / (mu - lam)
    runs = replicate(single_station(60.0, 48.0), range(1, 9), until="600h", warmup="10h")
    assert_theory("M/M/1 utilisation", station(runs, "m1", "utilization"), rho, 0.01)
    assert_theory("M/M/1 starved share", station(runs, "m1", "starved_share"), 1 - rho, 0.02)
    assert_theory("M/M/1 Wq [s]", station(runs, "m1", "mean_wait_s"), wq, 0.03)
    assert_theory("M/M/1 Lq", station(runs, "m1", "mean_queue_len"), lam * wq, 0.03)
    assert_theory("M/M/1 W (lead time) [s]", kpi(runs, "lead_time_mean_s"), w, 0.03)
    assert_theory("M/M/1 L (wip_mean)", kpi(runs, "wip_mean"), lam * w, 0.03)
    assert_theory("M/M/1 throughput [1/h]", kpi(runs, "throughput_per_hour"), 3600 * lam, 0.01)


def test_mm1_lead_time_batch_means() -> None:
    """One long M/M/1 run (~100 000 parts): the mean sojourn time from the per-part
    table, with its SE from 20 batch means over consecutive departures (batches of
    ~5 000 parts, far longer than the ~1/(mu (1 - sqrt(rho))^2) ~ 1.2 h relaxation time,
    so the batch means are close to independent). |mean - 240 s| < 4 SE."""
    scn = single_station(60.0, 48.0)
    res = factory.run(scn, seed=101, until=100_000 * 60.0, warmup="10h", events="none")
    check_little(res)
    p = res.parts
    done = p[(p["fate"] == "out") & (p["left_s"] >= res.warmup_s)].sort_values("left_s")
    sojourn = (done["left_s"] - done["entered_s"]).to_numpy()
    mean, se = batch_means(sojourn)
    print(f"M/M/1 W by batch means: {mean:.2f} +- {se:.2f} s (theory 240)")
    assert len(sojourn) > 90_000
    assert mean == pytest.approx(res.kpis["lead_time_mean_s"], rel=1e-12)
    assert se < 0.04 * 240
    assert abs(mean - 240.0) < Z * se


@pytest.mark.parametrize("servers", [1, 3])
def test_station_statistics_match_the_event_log_exactly(servers: int) -> None:
    """The station table's queue and utilisation statistics are exact functionals
    of the event log (arrive at the queue, start of service, exit at the sink):
    mean_wait_s = mean(start - arrive) over parts that started in the window;
    mean_queue_len = part-seconds waiting inside the window / T; utilisation =
    part-seconds in service inside the window / (servers T). Relative tolerance
    1e-9. (The statistical tests above cannot see a bias of a few per cent in
    the bookkeeping alone; this one can.)"""
    ia = 60.0 if servers == 1 else 20.0
    res = factory.run(single_station(ia, 48.0, servers=servers), seed=7, until="60h", warmup="3h", events="full")
    check_little(res)
    t0, t1 = res.warmup_s, res.until_s
    ev = res.events
    arrive = ev[(ev["kind"] == "arrive") & (ev["entity"] == "cells/m1")].set_index("part")["time_s"]
    start = ev[(ev["kind"] == "start") & ev["entity"].str.startswith("cells/m1/")].set_index("part")["time_s"]
    leave = ev[(ev["kind"] == "exit")].set_index("part")["time_s"]
    assert arrive.index.is_unique and start.index.is_unique and leave.index.is_unique
    a = arrive.to_numpy()
    s = start.reindex(arrive.index).to_numpy()  # NaN: still waiting at the end
    e = leave.reindex(arrive.index).to_numpy()  # NaN: still in service or waiting

    def overlap(lo: np.ndarray, hi: np.ndarray) -> float:
        hi = np.where(np.isnan(hi), t1, hi)
        return float(np.clip(np.minimum(hi, t1) - np.maximum(lo, t0), 0, None).sum())

    row = res.stations.loc["m1"]
    started = ~np.isnan(s) & (s >= t0)
    assert row["mean_wait_s"] == pytest.approx(float((s - a)[started].mean()), rel=1e-9)
    assert row["mean_queue_len"] == pytest.approx(overlap(a, s) / (t1 - t0), rel=1e-9)
    in_service = ~np.isnan(s)
    busy = overlap(s[in_service], e[in_service])
    assert row["utilization"] == pytest.approx(busy / (servers * (t1 - t0)), rel=1e-9)


# ---------------------------------------------------------------------------
# M/M/c
# ---------------------------------------------------------------------------
def test_mmc_erlang_c() -> None:
    """M/M/3, lambda = 1/20 s, mean service 48 s: a = 2.4, rho = 0.8,
    C(3, 2.4) = 0.6472, Wq = C / (3 mu - lambda) = 51.78 s. 8 replications of 220 h."""
    lam, mu, c = 1 / 20, 1 / 48, 3
    wq = mmc_wq(lam, mu, c)
    assert wq == pytest.approx(51.78, abs=0.01)
    runs = replicate(single_station(20.0, 48.0, servers=c), range(11, 19), until="220h", warmup="10h")
    assert_theory("M/M/3 utilisation", station(runs, "m1", "utilization"), lam / (c * mu), 0.01)
    assert_theory("M/M/3 Wq [s]", station(runs, "m1", "mean_wait_s"), wq, 0.03)
    assert_theory("M/M/3 Lq", station(runs, "m1", "mean_queue_len"), lam * wq, 0.03)
    assert_theory("M/M/3 W (lead time) [s]", kpi(runs, "lead_time_mean_s"), wq + 1 / mu, 0.02)
    assert_theory("M/M/3 L (wip_mean)", kpi(runs, "wip_mean"), lam * (wq + 1 / mu), 0.02)


# ---------------------------------------------------------------------------
# breakdowns
# ---------------------------------------------------------------------------
def breakdown_station(clock: str) -> factory.Scenario:
    fail = (
        '{ ttf = { dist = "exponential", mean = 600 }, ttr = { dist = "exponential", mean = 60 }, '
        f'clock = "{clock}", policy = "resume" }}'
    )
    return single_station(60.0, 40.0, failures=fail)


def test_mm1_breakdowns_always_clock() -> None:
    """M/M/1 (lambda = 1/60 s, mean service 40 s) with exponential failures,
    MTTF = 10 min on the ``always`` clock, MTTR = 1 min, policy resume.
    Down share = MTTR / (MTTF + MTTR) = 1/11; productive share = rho = 2/3;
    starved share = A - rho = 0.2424; L, W, Wq from :func:`mm1_breakdowns`
    (L = 3.091, W = 185.5 s, Wq = 140.7 s). 10 replications of 300 h."""
    mttf, mttr = 600.0, 60.0
    th = mm1_breakdowns(1 / 60, 1 / 40, 1 / mttf, 1 / mttr)
    assert th["down"] == pytest.approx(mttr / (mttf + mttr))
    runs = replicate(breakdown_station("always"), range(21, 31), until="300h", warmup="10h")
    assert_theory("breakdowns/always down share", station(runs, "m1", "down_share"), th["down"], 0.02)
    assert_theory("breakdowns/always utilisation", station(runs, "m1", "utilization"), th["util"], 0.01)
    assert_theory("breakdowns/always starved share", station(runs, "m1", "starved_share"), th["starved"], 0.02)
    assert_theory("breakdowns/always Wq [s]", station(runs, "m1", "mean_wait_s"), th["Wq"], 0.035)
    assert_theory("breakdowns/always W [s]", kpi(runs, "lead_time_mean_s"), th["W"], 0.035)
    assert_theory("breakdowns/always L", kpi(runs, "wip_mean"), th["L"], 0.035)


def test_mm1_breakdowns_busy_clock() -> None:
    """The same station with the ttf clock running only while working: M/G/1 with
    completion times (Pollaczek-Khinchine, :func:`mg1_busy_breakdowns`): Wq = 136 s,
    W = 180 s, L = 3, down share = rho MTTR / MTTF = 1/15. 10 replications of 300 h."""
    th = mg1_busy_breakdowns(1 / 60, 40.0, 600.0, 60.0)
    runs = replicate(breakdown_station("busy"), range(31, 41), until="300h", warmup="10h")
    assert_theory("breakdowns/busy down share", station(runs, "m1", "down_share"), th["down"], 0.02)
    assert_theory("breakdowns/busy utilisation", station(runs, "m1", "utilization"), th["util"], 0.01)
    assert_theory("breakdowns/busy Wq [s]", station(runs, "m1", "mean_wait_s"), th["Wq"], 0.035)
    assert_theory("breakdowns/busy W [s]", kpi(runs, "lead_time_mean_s"), th["W"], 0.035)
    assert_theory("breakdowns/busy L", kpi(runs, "wip_mean"), th["L"], 0.035)


def test_down_share_long_run() -> None:
    """Down share alone, precisely: MTTF = 2 h, MTTR = 30 min (always clock) on a
    lightly loaded machine, 8 replications of 8 000 h (3 200 failures each).
    Theory MTTR / (MTTF + MTTR) = 0.2; the per-run SD is sqrt(2 a b / (a + b)^3 / T)
    for rates a = 1/MTTF, b = 1/MTTR (two-state Markov chain), ~0.004 here."""
    fail = (
        '{ ttf = { dist = "exponential", mean = "2h" }, ttr = { dist = "exponential", mean = "30m" }, '
        'clock = "always" }'
    )
    runs = replicate(single_station(3600.0, 60.0, failures=fail), range(41, 49), until="8000h", warmup="10h")
    assert_theory("long-run down share", station(runs, "m1", "down_share"), 0.2, 0.01)
    # down = waiting for repair + in repair; without a crew repair starts at once.
    for r in runs:
        row = r.stations.loc["m1"]
        assert row["down_waiting_share"] == 0.0
        assert row["down_repair_share"] == pytest.approx(row["down_share"], rel=1e-12)

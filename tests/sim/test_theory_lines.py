"""Validation of lines (several stations in series) against queueing theory.

* Tandem (Jackson) line of three exponential stations with unbounded buffers fed
  by a Poisson source: by Burke's theorem each station is an M/M/1 queue with
  the same arrival rate, so per-station Wq_i = rho_i / (mu_i - lambda) and the
  mean lead time is the sum of the M/M/1 sojourn times 1 / (mu_i - lambda).
* Two exponential machines with a finite buffer between them and blocking after
  service: throughput, WIP, blocked/starved shares, queue lengths and waits
  against the exact stationary distribution of a continuous-time Markov chain
  built and solved here with numpy, for a saturated first machine and for
  Poisson arrivals that are dropped when the first machine's queue is full.

Statistical method: R independent replications with fixed seeds; SE = sample
SD / sqrt(R); each check asserts |mean - theory| < 4 SE (under a correct engine
the standardised error is ~ t with R - 1 dof, so a single check fails by chance
with probability ~0.5 % for R = 6..8; the fixed seeds make the outcome
deterministic). Each check also asserts that its SE is below a stated share of
the theoretical value, so that the 4 SE band is tight enough to catch errors.
Every run passes :func:`check_little` (exact WIP identity and Little's law).
"""

from __future__ import annotations

import numpy as np
import pytest
from support import assert_theory, kpi, replicate, solve_ctmc, station

import factory

# ---------------------------------------------------------------------------
# helpers (kept local to this file, so that it stands alone)
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# the two-machine line as a CTMC
# ---------------------------------------------------------------------------
def two_machine_ctmc(mu1: float, mu2: float, b2: int, lam: float | None = None, b1: int = 0) -> dict[str, float]:
    """Exact performance of  source -> M1 -> [buffer b2] -> M2 -> sink  with
    exponential service (rates mu1, mu2), one server each, blocking after service.

    ``b2`` is M2's input queue capacity excluding the part in service (the
    scenario's ``buffer``). M1 either has a saturated supply (``lam is None``: a
    new part is in M1 the instant the previous one leaves) or Poisson arrivals at
    rate ``lam`` into an input queue of capacity ``b1``, an arrival that finds it
    full being lost (``on_full = "drop"``).

    State space ``(k1, k2, blk)``:

    * ``k1`` = parts at M1, queue plus the one in M1's server (working or
      blocked): 0..b1+1; with a saturated supply always 1.
    * ``k2`` = parts at M2, queue plus the one in service: 0..b2+1.
    * ``blk`` = 1 if M1 has finished its part and holds it because M2's queue is
      full (blocking after service); possible only with k1 >= 1 and k2 = b2+1.

    Transitions:

    * arrival (rate lam, Poisson case only): k1 -> k1+1 if k1 < b1+1, else lost;
    * M1 completes (rate mu1, if k1 >= 1 and blk = 0): if k2 < b2+1 the part
      moves on, (k1-1, k2+1, 0) (saturated: k1 stays 1); otherwise M1 blocks,
      (k1, k2, 1);
    * M2 completes (rate mu2, if k2 >= 1): the part leaves; if M1 was blocked its
      part takes the freed place at once, (k1-1, k2, 0) (saturated: (1, k2, 0)),
      else (k1, k2-1, 0).

    Returned: throughput (parts/s) = mu2 P(k2 >= 1); WIP = E[k1 + k2];
    M1 productive / blocked / starved shares; M2 utilisation and starved share;
    queue lengths Lq1 = E[max(k1-1, 0)], Lq2 = E[max(k2-1, 0)] (the part held
    by a blocked M1 is in neither queue); mean waits Wq = Lq / throughput (Little
    on each queue, every accepted part passes through both); loss probability
    P(k1 = b1+1) (PASTA).
    """
    saturated = lam is None
    cap2 = b2 + 1

    def moves(s):
        k1, k2, blk = s
        out = []
        if not saturated and k1 < b1 + 1:
            out.append(((k1 + 1, k2, blk), lam))
        if k1 >= 1 and not blk:
            if k2 < cap2:
                out.append(((k1 if saturated else k1 - 1, k2 + 1, 0), mu1))
            else:
                out.append(((k1, k2, 1), mu1))
        if k2 >= 1:
            if blk:
                out.append(((k1 if saturated else k1 - 1, k2, 0), mu2))
            else:
                out.append(((k1, k2 - 1, 0), mu2))
        return out

    states, pi = solve_ctmc((1, 0, 0) if saturated else (0, 0, 0), moves)
    k1 = np.array([s[0] for s in states])
    k2 = np.array([s[1] for s in states])
    blk = np.array([s[2] for s in states])
    assert not (blk & ((k1 < 1) | (k2 != cap2))).any()
    th = mu2 * float(pi[k2 >= 1].sum())
    lq1 = float(pi @ np.maximum(k1 - 1, 0))
    lq2 = float(pi @ np.maximum(k2 - 1, 0))
    return {
        "states": len(states),
        "throughput": th,
        "wip": float(pi @ (k1 + k2)),
        "m1_util": float(pi[(k1 >= 1) & (blk == 0)].sum()),
        "m1_blocked": float(pi[blk == 1].sum()),
        "m1_starved": float(pi[k1 == 0].sum()),
        "m2_util": float(pi[k2 >= 1].sum()),
        "m2_starved": float(pi[k2 == 0].sum()),
        "lq1": lq1,
        "lq2": lq2,
        "wq1": lq1 / th,
        "wq2": lq2 / th,
        "loss": float(pi[k1 == b1 + 1].sum()) if not saturated else 0.0,
    }


def test_two_machine_ctmc_self_consistent() -> None:
    """The CTMC against closed forms and flow balance."""
    # Saturated: n = k2 + blk is birth-death on 0..b2+2 with birth mu1, death mu2,
    # so pi_n ~ (mu1/mu2)^n and throughput = mu2 (1 - pi_0).
    for mu1, mu2, b2 in [(1 / 45, 1 / 50, 2), (1 / 50, 1 / 45, 0), (1 / 40, 1 / 40, 3)]:
        r = mu1 / mu2
        w = np.array([r**n for n in range(b2 + 3)])
        w /= w.sum()
        th = two_machine_ctmc(mu1, mu2, b2)
        assert th["states"] == b2 + 3
        assert th["throughput"] == pytest.approx(mu2 * (1 - w[0]), rel=1e-12)
        assert th["m1_blocked"] == pytest.approx(w[-1], rel=1e-12)
        # Flow balance: what M1 finishes, M2 finishes.
        assert th["throughput"] == pytest.approx(mu1 * th["m1_util"], rel=1e-12)
    # Equal rates, b2 = 2: throughput = mu N / (N + 1) with N = b2 + 2 = 4.
    assert two_machine_ctmc(1 / 50, 1 / 50, 2)["throughput"] == pytest.approx(0.8 / 50, rel=1e-12)
    # Poisson arrivals with losses: accepted rate = throughput = mu1 * productive share.
    th = two_machine_ctmc(1 / 45, 1 / 45, 1, lam=1 / 50, b1=2)
    assert th["states"] == 4 * 3 + 3  # (k1, k2) in 0..3 x 0..2, plus blk = 1 for k1 = 1..3
    assert th["throughput"] == pytest.approx((1 - th["loss"]) / 50, rel=1e-12)
    assert th["throughput"] == pytest.approx(th["m1_util"] / 45, rel=1e-12)
    # A huge buffer makes the machines independent M/M/1/K queues: M1 alone is M/M/1/3.
    big = two_machine_ctmc(1 / 45, 1 / 10, 60, lam=1 / 50, b1=2)
    rho = 45 / 50
    p = np.array([rho**n for n in range(4)])
    p /= p.sum()
    assert big["loss"] == pytest.approx(p[-1], rel=1e-9)
    assert big["m1_blocked"] < 1e-12


def two_machine_scenario(mean1: float, mean2: float, b2: int, ia: float | None = None, b1: int = 0) -> factory.Scenario:
    """M1 -> M2 with exponential process times; saturated supply if ``ia`` is None
    (a fixed 1e-6 s interarrival with on_full = "block" and no waiting room at M1:
    the source holds the next part until M1 takes it), else Poisson arrivals with
    mean ``ia`` dropped when M1's queue (capacity ``b1``) is full."""
    if ia is None:
        src = 'interarrival = { dist = "fixed", value = 1e-6 }\non_full = "block"'
        b1 = 0
    else:
        src = f'interarrival = {{ dist = "exponential", mean = {ia!r} }}\non_full = "drop"'
    return factory.loads_scenario(
        f"""
[scenario]
name = "two-machines"
until = "100h"
[results]
interval = "1000h"
[[sources]]
name = "in"
part = "w"
{src}
to = "m1"
[[stations]]
name = "m1"
buffer = {b1}
process = {{ dist = "exponential", mean = {mean1!r} }}
to = "m2"
[[stations]]
name = "m2"
buffer = {b2}
process = {{ dist = "exponential", mean = {mean2!r} }}
to = "out"
[[sinks]]
name = "out"
"""
    )


@pytest.mark.parametrize(
    ("mean1", "mean2", "b2", "seeds"),
    [(45.0, 50.0, 2, range(1, 7)), (50.0, 45.0, 0, range(11, 17))],
    ids=["M1-faster-buffer2", "M2-faster-no-buffer"],
)
def test_two_machine_saturated_vs_ctmc(mean1: float, mean2: float, b2: int, seeds: range) -> None:
    """Saturated M1, finite buffer b2 before M2, blocking after service.
    (45 s, 50 s, b2 = 2): throughput 60.46/h, WIP 2.966, M1 blocked 0.244;
    (50 s, 45 s, b2 = 0): throughput 50.48/h, WIP 1.631, M1 blocked 0.299.
    6 replications of 150 h each."""
    th = two_machine_ctmc(1 / mean1, 1 / mean2, b2)
    runs = replicate(two_machine_scenario(mean1, mean2, b2), seeds, until="150h", warmup="5h")
    assert_theory("saturated throughput [1/h]", kpi(runs, "throughput_per_hour"), 3600 * th["throughput"], 0.01)
    # WIP = the part in M1 (always one) + parts at M2.
    assert_theory("saturated WIP", kpi(runs, "wip_mean"), th["wip"], 0.01)
    assert_theory("saturated lead time [s]", kpi(runs, "lead_time_mean_s"), th["wip"] / th["throughput"], 0.01)
    assert_theory("saturated M1 productive", station(runs, "m1", "utilization"), th["m1_util"], 0.01)
    assert_theory("saturated M1 blocked", station(runs, "m1", "blocked_share"), th["m1_blocked"], 0.03)
    assert_theory("saturated M2 utilisation", station(runs, "m2", "utilization"), th["m2_util"], 0.01)
    assert_theory("saturated M2 starved", station(runs, "m2", "starved_share"), th["m2_starved"], 0.03)
    if b2 > 0:
        assert_theory("saturated M2 Lq", station(runs, "m2", "mean_queue_len"), th["lq2"], 0.03)
        assert_theory("saturated M2 Wq [s]", station(runs, "m2", "mean_wait_s"), th["wq2"], 0.03)
    for r in runs:
        # The supply never lets M1 starve, and is itself blocked all the time.
        assert r.stations.loc["m1", "starved_share"] < 1e-6
        assert r.stations.loc["in", "blocked_share"] > 1 - 1e-6
        assert r.kpis["parts_lost"] == 0


def test_two_machine_poisson_drop_vs_ctmc() -> None:
    """Poisson arrivals (mean 50 s) into M1 (45 s, buffer 2), buffer 1 before M2
    (45 s); arrivals that find M1's queue full are dropped. The 15-state CTMC gives
    loss 0.2814, throughput 51.74/h, WIP 2.662, M1 blocked 0.157.
    6 replications of 200 h each."""
    th = two_machine_ctmc(1 / 45, 1 / 45, 1, lam=1 / 50, b1=2)
    runs = replicate(two_machine_scenario(45.0, 45.0, 1, ia=50.0, b1=2), range(21, 27), until="200h", warmup="5h")
    loss = [r.kpis["parts_lost"] / (r.kpis["parts_lost"] + r.kpis["parts_in"]) for r in runs]
    assert_theory("drop loss probability", loss, th["loss"], 0.02)
    assert_theory("drop throughput [1/h]", kpi(runs, "throughput_per_hour"), 3600 * th["throughput"], 0.01)
    assert_theory("drop WIP", kpi(runs, "wip_mean"), th["wip"], 0.01)
    assert_theory("drop lead time [s]", kpi(runs, "lead_time_mean_s"), th["wip"] / th["throughput"], 0.01)
    assert_theory("drop M1 productive", station(runs, "m1", "utilization"), th["m1_util"], 0.01)
    assert_theory("drop M1 blocked", station(runs, "m1", "blocked_share"), th["m1_blocked"], 0.03)
    assert_theory("drop M1 starved", station(runs, "m1", "starved_share"), th["m1_starved"], 0.03)
    assert_theory("drop M2 utilisation", station(runs, "m2", "utilization"), th["m2_util"], 0.01)
    assert_theory("drop M1 Lq", station(runs, "m1", "mean_queue_len"), th["lq1"], 0.02)
    assert_theory("drop M2 Lq", station(runs, "m2", "mean_queue_len"), th["lq2"], 0.03)
    assert_theory("drop M1 Wq [s]", station(runs, "m1", "mean_wait_s"), th["wq1"], 0.02)
    assert_theory("drop M2 Wq [s]", station(runs, "m2", "mean_wait_s"), th["wq2"], 0.03)
    for r in runs:
        assert r.stations.loc["in", "parts_lost"] == r.kpis["parts_lost"] > 0


# ---------------------------------------------------------------------------
# Jackson tandem
# ---------------------------------------------------------------------------
def test_jackson_tandem_three_stations() -> None:
    """Poisson(1/60 s) -> M1 (36 s) -> M2 (40 s) -> M3 (45 s), unbounded buffers.
    rho = 0.6, 0.667, 0.75; Wq_i = rho_i / (mu_i - lambda) = 54, 80, 135 s;
    sojourns 1 / (mu_i - lambda) = 90, 120, 180 s; lead time 390 s, L = 6.5.
    8 replications of 250 h (~15 000 parts each)."""
    lam = 1 / 60
    means = (36.0, 40.0, 45.0)
    names = ("m1", "m2", "m3")
    stations = "\n".join(
        f"""[[stations]]
name = "{n}"
process = {{ dist = "exponential", mean = {m!r} }}
to = "{nxt}"
"""
        for n, m, nxt in zip(names, means, (*names[1:], "out"), strict=True)
    )
    scn = factory.loads_scenario(
        f"""
[scenario]
name = "tandem"
until = "100h"
[results]
interval = "1000h"
[[sources]]
name = "in"
part = "w"
interarrival = {{ dist = "exponential", mean = 60 }}
to = "m1"
{stations}
[[sinks]]
name = "out"
"""
    )
    runs = replicate(scn, range(31, 39), until="250h", warmup="10h")
    total = 0.0
    for n, m in zip(names, means, strict=True):
        mu = 1 / m
        rho = lam / mu
        wq = rho / (mu - lam)
        total += 1 / (mu - lam)
        assert_theory(f"tandem {n} utilisation", station(runs, n, "utilization"), rho, 0.01)
        assert_theory(f"tandem {n} Wq [s]", station(runs, n, "mean_wait_s"), wq, 0.04)
        assert_theory(f"tandem {n} Lq", station(runs, n, "mean_queue_len"), lam * wq, 0.04)
        # Unbounded buffers: nobody is ever blocked.
        assert all(b == 0.0 for b in station(runs, n, "blocked_share"))
    assert total == pytest.approx(390.0)
    assert_theory("tandem lead time [s]", kpi(runs, "lead_time_mean_s"), total, 0.02)
    assert_theory("tandem WIP", kpi(runs, "wip_mean"), lam * total, 0.02)
    assert_theory("tandem throughput [1/h]", kpi(runs, "throughput_per_hour"), 3600 * lam, 0.01)

"""The Bandit 8 h shift against a bare-SimPy reference line, in one process: the ratio of issue 15.

The reference line calibrates the machine's speed, so the ratio means the same
on any machine: ten ``simpy.Resource`` stations (capacity 1) in series,
exponential service of mean 40 s, Poisson arrivals every 50 s on average,
unlimited queues, 600 simulated hours, one seeded ``numpy.random.default_rng``
for every draw, nothing recorded but the parts out. Every part is a SimPy
process that requests, holds and releases each station in turn (the textbook
SimPy model).

The Bandit run is ``factory.run("scenarios/bandit.toml", seed=1, until="8h",
events="summary")`` with the local bus (what ``factory run`` does). The two take
turns (the order swaps every repetition, each after a ``gc.collect()``).
Printed: both times (best and median), the ratio Bandit / reference of the best
times (target <= 0.75, never asserted), the same ratio of CPU times
(``time.process_time``, the least disturbed by other load), and the parts out of the reference line
against the arrivals expected (600 h * 3600 / 50 = 43,200).

Run from the repository root::

    python benchmarks/bandit_vs_simpy.py              # best of 3
    python benchmarks/bandit_vs_simpy.py --reps 5
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import time
from collections.abc import Generator
from pathlib import Path
from typing import Any

import numpy as np
import simpy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts

__all__ = [
    "ARRIVAL_MEAN_S",
    "HOURS",
    "SERVICE_MEAN_S",
    "STATIONS",
    "TARGET_RATIO",
    "bandit_shift",
    "expected_parts",
    "main",
    "reference_line",
]

ROOT = Path(__file__).resolve().parents[1]
BANDIT = ROOT / "scenarios" / "bandit.toml"
#: Stations of the reference line, in series.
STATIONS = 10
#: Mean service time of every station, seconds (exponential).
SERVICE_MEAN_S = 40.0
#: Mean time between arrivals, seconds (Poisson arrivals).
ARRIVAL_MEAN_S = 50.0
#: Horizon of the reference line, simulated hours.
HOURS = 600.0
#: Target of the ratio Bandit 8 h shift / reference line (issue 15; printed, never asserted).
TARGET_RATIO = 0.75


def expected_parts(hours: float) -> float:
    """Arrivals expected in ``hours`` (the mean of the Poisson count): ``hours * 3600 / ARRIVAL_MEAN_S``."""
    return hours * 3600.0 / ARRIVAL_MEAN_S


def reference_line(hours: float = HOURS, seed: int = 1) -> tuple[float, int]:
    """Run the reference line for ``hours``; return (wall seconds, parts out).

    The wall time covers building the environment and ``env.run``.
    """
    t0 = time.perf_counter()
    env = simpy.Environment()
    rng = np.random.default_rng(seed)
    stations = [simpy.Resource(env, capacity=1) for _ in range(STATIONS)]
    done = [0]

    def part() -> Generator[simpy.Event, Any, None]:
        for station in stations:
            with station.request() as req:
                yield req
                yield env.timeout(rng.exponential(SERVICE_MEAN_S))
        done[0] += 1

    def source() -> Generator[simpy.Event, Any, None]:
        while True:
            yield env.timeout(rng.exponential(ARRIVAL_MEAN_S))
            env.process(part())

    env.process(source())
    env.run(until=hours * 3600.0)
    return time.perf_counter() - t0, done[0]


def bandit_shift(until: str = "8h", events: str = "summary") -> tuple[float, Any]:
    """One Bandit shift, local bus; return (wall seconds of the whole ``factory.run``, result)."""
    import factory

    t0 = time.perf_counter()
    res = factory.run(BANDIT, seed=1, until=until, events=events, bus="local")
    return time.perf_counter() - t0, res


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--reps", type=int, default=3, help="repetitions of each (default 3)")
    parser.add_argument("--hours", type=float, default=HOURS, help=f"reference line horizon, h (default {HOURS:g})")
    parser.add_argument("--until", default="8h", help="Bandit horizon (default 8h; the target is for 8h)")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    if args.reps < 1 or not args.hours > 0:
        parser.error("--reps must be >= 1 and --hours > 0")
    print("\n".join(machine_facts()))
    print(
        f"reference: {STATIONS} simpy.Resource stations in series, exp({SERVICE_MEAN_S:g} s) service,"
        f" Poisson arrivals every {ARRIVAL_MEAN_S:g} s, unlimited queues, {args.hours:g} h, one numpy rng"
    )
    print(f"Bandit:    {BANDIT.relative_to(ROOT)}, seed 1, until {args.until}, events summary, local bus\n")
    times: dict[str, list[float]] = {"bandit": [], "reference": []}
    cpus: dict[str, list[float]] = {"bandit": [], "reference": []}
    parts = 0
    res: Any = None
    for rep in range(args.reps):
        order = ("bandit", "reference") if rep % 2 == 0 else ("reference", "bandit")
        for which in order:
            gc.collect()
            c0 = time.process_time()
            if which == "bandit":
                wall, res = bandit_shift(args.until)
            else:
                wall, parts = reference_line(args.hours, seed=1)
            cpus[which].append(time.process_time() - c0)
            times[which].append(wall)
        print(
            f"rep {rep + 1}/{args.reps}: bandit {times['bandit'][-1]:6.2f} s,"
            f" reference {times['reference'][-1]:6.2f} s",
            flush=True,
        )
    bandit, ref = min(times["bandit"]), min(times["reference"])
    ratio = bandit / ref
    ratio_cpu = min(cpus["bandit"]) / min(cpus["reference"])
    print()
    print(f"{'':22} {'best s':>8} {'median s':>9} {'best CPU s':>11}")
    for name, label in (("bandit", f"Bandit {args.until} shift"), ("reference", f"reference {args.hours:g} h")):
        print(f"{label:22} {min(times[name]):8.2f} {statistics.median(times[name]):9.2f} {min(cpus[name]):11.2f}")
    verdict = "meets" if ratio <= TARGET_RATIO else "misses"
    print(f"\nratio Bandit / reference (best wall times): {ratio:.2f} ({verdict} target <= {TARGET_RATIO:g})")
    print(
        f"ratio Bandit / reference (best CPU times):  {ratio_cpu:.2f} (time.process_time: the least disturbed by load)"
    )
    stolen = max(w / c for k in times for w, c in zip(times[k], cpus[k], strict=True) if c > 0)
    if stolen > 1.05:
        print(f"note: a run took {stolen - 1:.0%} more wall than CPU time: the machine was busy, compare the CPU ratio")
    expected = expected_parts(args.hours)
    gap = (parts - expected) / expected
    print(
        f"reference parts out {parts:,} against {expected:,.0f} arrivals expected: gap {gap:+.2%}"
        " (a few dozen parts are still in the line at the end)"
    )
    if res is not None:
        print(f"Bandit: {res.events_processed:,} kernel events, pagers/h {res.kpis['pagers_per_hour']:.1f}")
    emit(
        [
            Result("bandit_vs_simpy", f"Bandit {args.until} / reference {args.hours:g} h", ratio, "x", TARGET_RATIO),
            Result("bandit_vs_simpy", f"Bandit {args.until} / reference, CPU time", ratio_cpu, "x", TARGET_RATIO),
            Result("bandit_vs_simpy", "Bandit shift, best", bandit, "s"),
            Result("bandit_vs_simpy", "reference line, best", ref, "s"),
        ],
        args.json,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

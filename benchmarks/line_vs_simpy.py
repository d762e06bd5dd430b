"""Overhead of ``factory`` over a hand-written bare-SimPy model of the same line.

The line: a source with exponential interarrival times (mean 60 s), ten
single-server machines in series with exponential process times (means
``MEANS_S``, 40-50 s), an input buffer of 10 parts in front of every machine,
blocking after service (a machine that has finished holds its part until the
next buffer has room), and a sink. No failures. Nothing saturates: the source
is blocked well under 1 % of the time. (With means up to 55-58 s, blocking
reaches back to the source and 2-6 % of the arrivals are lost to it, which also
changes the event mix.)

Both implementations run in this one process, alternately, ``--reps`` times:

* ``factory``: the scenario below, ``factory.run(scn, seed=1, events="none")``.
  The whole call (build + run + result tables) is timed with
  ``time.perf_counter``; ``res.wall_s`` (the simulation loop only) is reported
  as well.
* ``bare SimPy``: one ``simpy.Store(capacity=10)`` per buffer, one process per
  machine (``part = yield store_in.get(); yield env.timeout(t);
  yield store_out.put(part)``), no statistics. Random numbers come from one
  ``random.Random`` per stream (source and each machine), drawn with
  ``expovariate``: the fastest natural choice (about 0.2 us per draw here,
  against about 0.4 us for a scalar ``numpy.random.Generator.exponential``).

The random structure is the same (one exponential stream per entity), not the
same numbers, so the parts completed agree statistically, not exactly; the
script prints both counts as a sanity check that the two model the same line.

Run from the repository root::

    python benchmarks/line_vs_simpy.py            # best of 3, 1000 h
    python benchmarks/line_vs_simpy.py --reps 5 --hours 200
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import itertools
import math
import os
import platform
import pstats
import random
import statistics
import sys
import time
from collections.abc import Callable, Generator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import simpy
from bench_result import Result, add_json_arg, emit

import factory

#: Mean interarrival time of the source, seconds.
INTERARRIVAL_S = 60.0
#: Mean process time of machines m01..m10, seconds (different per station, all
#: below the interarrival mean, and low enough that blocking does not saturate the line).
MEANS_S: tuple[float, ...] = (40.0, 41.0, 42.0, 43.0, 44.0, 46.0, 47.0, 48.0, 49.0, 50.0)
#: Input buffer capacity of every machine, parts (excluding the part in service).
BUFFER = 10
#: Root seed of both implementations.
SEED = 1
#: Target of the ratio factory / bare SimPy (printed, not asserted).
TARGET_RATIO = 2.0


def station_name(i: int) -> str:
    """Name of machine ``i`` (0-based): ``m01`` .. ``m10``."""
    return f"m{i + 1:02d}"


def scenario_toml(hours: float) -> str:
    """The factory scenario of the line (also saved as ``benchmarks/line10.toml``)."""
    lines = [
        "[scenario]",
        'name = "line10"',
        f'until = "{hours:g}h"',
        "",
        "[[sources]]",
        'name = "in"',
        'part = "p"',
        f'interarrival = {{ dist = "exponential", mean = "{INTERARRIVAL_S:g}s" }}',
        f'to = "{station_name(0)}"',
    ]
    n = len(MEANS_S)
    for i, mean in enumerate(MEANS_S):
        nxt = station_name(i + 1) if i + 1 < n else "out"
        lines += [
            "",
            "[[stations]]",
            f'name = "{station_name(i)}"',
            f'process = {{ dist = "exponential", mean = "{mean:g}s" }}',
            f"buffer = {BUFFER}",
            f'to = "{nxt}"',
        ]
    lines += ["", "[[sinks]]", 'name = "out"', ""]
    return "\n".join(lines)


@dataclass
class Sample:
    """One timed run of one implementation."""

    total_s: float  # wall time of the whole call, build included
    loop_s: float  # wall time of the simulation loop only
    parts_out: int
    events: int
    cpu_s: float = float("nan")  # CPU time of the whole call (process_time)
    source_blocked: float = float("nan")  # share of the time the source was blocked (factory)


# -- factory -------------------------------------------------------------------
def run_factory(scn: factory.Scenario) -> Sample:
    """One ``factory.run`` of the scenario, timed as a whole."""
    c0 = time.process_time()
    t0 = time.perf_counter()
    res = factory.run(scn, seed=SEED, events="none")
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    st = res.stations
    has = "blocked_share" in st.columns and "in" in st.index
    blocked = float(st["blocked_share"].get("in", math.nan)) if has else math.nan
    return Sample(total, res.wall_s, int(res.kpis["parts_out"]), res.events_processed, cpu, blocked)


# -- bare SimPy ----------------------------------------------------------------
def _events_processed(env: simpy.Environment) -> int:
    """Kernel events processed (the same count ``factory`` reports), or -1."""
    counter = getattr(env, "_eid", None)
    queue = getattr(env, "_queue", None)
    if counter is None or queue is None:  # pragma: no cover - other SimPy versions
        return -1
    return int(next(counter)) - len(queue)


def run_bare(until_s: float, seed: int = SEED) -> Sample:
    """The line hand-written in SimPy, no statistics except the parts completed."""
    c0 = time.process_time()
    t0 = time.perf_counter()
    env = simpy.Environment()
    # One independent stream per entity; str seeds are hashed deterministically.
    src_rng = random.Random(f"{seed}/in/interarrival")
    rngs = [random.Random(f"{seed}/{station_name(i)}/process") for i in range(len(MEANS_S))]
    stores = [simpy.Store(env, capacity=BUFFER) for _ in MEANS_S]
    done = [0]

    def source(out: simpy.Store, rng: random.Random, rate: float) -> Generator[simpy.Event, Any, None]:
        for part in itertools.count():
            yield env.timeout(rng.expovariate(rate))
            yield out.put(part)  # blocks while the first buffer is full

    def machine(
        inp: simpy.Store, out: simpy.Store, rng: random.Random, rate: float
    ) -> Generator[simpy.Event, Any, None]:
        while True:
            part = yield inp.get()
            yield env.timeout(rng.expovariate(rate))
            yield out.put(part)  # blocking after service

    def last_machine(inp: simpy.Store, rng: random.Random, rate: float) -> Generator[simpy.Event, Any, None]:
        while True:
            yield inp.get()
            yield env.timeout(rng.expovariate(rate))
            done[0] += 1  # the sink takes every part at once

    env.process(source(stores[0], src_rng, 1.0 / INTERARRIVAL_S))
    for i, mean in enumerate(MEANS_S[:-1]):
        env.process(machine(stores[i], stores[i + 1], rngs[i], 1.0 / mean))
    env.process(last_machine(stores[-1], rngs[-1], 1.0 / MEANS_S[-1]))
    t1 = time.perf_counter()
    env.run(until=until_s)
    t2 = time.perf_counter()
    cpu = time.process_time() - c0
    return Sample(t2 - t0, t2 - t1, done[0], _events_processed(env), cpu)


# -- reporting -----------------------------------------------------------------
def cpu_model() -> str:
    """The CPU model name (``/proc/cpuinfo`` on Linux), or ``platform.processor()``."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


def machine_facts() -> list[str]:
    """Python, platform and CPU facts, for the header."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    try:
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - not available on this platform
        load = "?"
    return [
        f"python   {platform.python_version()} ({platform.python_implementation()}) {sys.executable}",
        f"platform {platform.platform()} ({platform.machine()})",
        f"cpu      {cpu_model()}",
        f"cpus     {os.cpu_count()} (usable: {usable}); load average {load}",
        f"versions factory {factory.__version__}, simpy {simpy.__version__}",
    ]


def timed(fn: Callable[[], Sample]) -> Sample:
    """``fn()`` after a full garbage collection (outside the timing)."""
    gc.collect()
    return fn()


def row(name: str, times: list[float], parts: int, events: int) -> str:
    """One line of the table; events/s uses the best time."""
    best = min(times)
    med = statistics.median(times)
    rate = f"{events / best:>12,.0f}" if events >= 0 and best > 0 else f"{'?':>12}"
    return f"{name:<28} {best:>9.3f} {med:>9.3f} {parts:>10,} {events:>12,} {rate}"


def profile(which: str, scn: factory.Scenario, until_s: float, top: int) -> None:
    """Run one implementation once under cProfile; print the top functions by tottime."""
    fn: Callable[[], Sample] = (lambda: run_factory(scn)) if which == "factory" else (lambda: run_bare(until_s))
    prof = cProfile.Profile()
    gc.collect()
    prof.enable()
    sample = fn()
    prof.disable()
    print(f"profiled {which}: {sample.total_s:.3f} s under cProfile, {sample.parts_out:,} parts out")
    pstats.Stats(prof).sort_stats("tottime").print_stats(top)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--reps", type=int, default=3, help="repetitions of each implementation (default 3)")
    parser.add_argument("--hours", type=float, default=1000.0, help="simulated hours (default 1000)")
    parser.add_argument(
        "--profile",
        choices=("factory", "bare"),
        help="instead of the comparison, run this implementation once under cProfile",
    )
    parser.add_argument("--top", type=int, default=25, help="functions listed by --profile (default 25)")
    parser.add_argument(
        "--write-toml",
        action="store_true",
        help="(re)write benchmarks/line10.toml for --hours and exit",
    )
    add_json_arg(parser)
    args = parser.parse_args(argv)
    if args.reps < 1 or not args.hours > 0:
        parser.error("--reps must be >= 1 and --hours > 0")
    if args.write_toml:
        out = Path(__file__).with_name("line10.toml")
        out.write_text(scenario_toml(args.hours), encoding="utf-8")
        print(f"wrote {out}")
        return 0

    for line in machine_facts():
        print(line)
    until_s = args.hours * 3600.0
    print(
        f"line     source exp({INTERARRIVAL_S:g} s) -> {len(MEANS_S)} machines"
        f" exp({', '.join(f'{m:g}' for m in MEANS_S)} s), buffers {BUFFER},"
        f" blocking after service -> sink; {args.hours:g} h, seed {SEED}, best of {args.reps}"
    )
    print()

    t0 = time.perf_counter()
    scn = factory.loads_scenario(scenario_toml(args.hours), path="line10.toml")
    parse_s = time.perf_counter() - t0
    if args.profile:
        profile(args.profile, scn, until_s, args.top)
        return 0

    fac: list[Sample] = []
    bare: list[Sample] = []
    for rep in range(args.reps):
        # Alternate which goes first, so neither always runs on a warm (or cold) heap.
        order = ("factory", "bare") if rep % 2 == 0 else ("bare", "factory")
        for which in order:
            if which == "factory":
                fac.append(timed(lambda: run_factory(scn)))
            else:
                bare.append(timed(lambda: run_bare(until_s)))
        print(
            f"rep {rep + 1}/{args.reps}: factory {fac[-1].total_s:.3f} s"
            f" (loop {fac[-1].loop_s:.3f} s), bare SimPy {bare[-1].total_s:.3f} s",
            flush=True,
        )
    print()

    f_total = [s.total_s for s in fac]
    f_loop = [s.loop_s for s in fac]
    b_total = [s.total_s for s in bare]
    b_loop = [s.loop_s for s in bare]
    cols = ("best s", 9), ("median s", 9), ("parts out", 10), ("events", 12), ("events/s", 12)
    header = f"{'implementation':<28}" + "".join(f" {name:>{width}}" for name, width in cols)
    print(header)
    print("-" * len(header))
    print(row("factory: run() total", f_total, fac[0].parts_out, fac[0].events))
    print(row("factory: loop (res.wall_s)", f_loop, fac[0].parts_out, fac[0].events))
    print(row("bare SimPy: total", b_total, bare[0].parts_out, bare[0].events))
    print(row("bare SimPy: loop (env.run)", b_loop, bare[0].parts_out, bare[0].events))
    print(f"(events: SimPy kernel events processed; scenario parse, once, not timed above: {parse_s:.3f} s)")
    print()

    ratio_total = min(f_total) / min(b_total)
    ratio_loop = min(f_loop) / min(b_loop)
    ratio_cpu = min(s.cpu_s for s in fac) / min(s.cpu_s for s in bare)
    verdict = "meets" if ratio_total <= TARGET_RATIO else "misses"
    print(f"ratio factory / bare SimPy, total:     {ratio_total:5.2f}  ({verdict} target <= {TARGET_RATIO:g})")
    print(f"ratio factory / bare SimPy, loop only: {ratio_loop:5.2f}")
    print(f"ratio factory / bare SimPy, CPU time:  {ratio_cpu:5.2f}  (total, time.process_time)")
    if bare[0].events > 0 and fac[0].events >= 0:
        print(f"kernel events factory / bare SimPy:    {fac[0].events / bare[0].events:5.2f}")
    # Wall time well above CPU time means other processes competed for the CPU.
    stolen = max(s.total_s / s.cpu_s for s in (*fac, *bare) if s.cpu_s > 0)
    if stolen > 1.05:
        print(
            f"note: a run took {stolen - 1:.0%} more wall than CPU time: the machine was busy,"
            " the wall times are noisy (compare the CPU ratio, or rerun with more --reps)"
        )
    print()

    pf, pb = fac[0].parts_out, bare[0].parts_out
    diff = abs(pf - pb) / max(pb, 1)
    expected = until_s / INTERARRIVAL_S
    sanity = "ok" if diff <= 0.03 else "CHECK: more than 3 % apart"
    print(
        f"parts out: factory {pf:,}, bare SimPy {pb:,} (expected about {expected:,.0f});"
        f" difference {diff:.2%} -> {sanity}"
    )
    print(f"factory source blocked {fac[0].source_blocked:.1%} of the time (about 1 %: the line is not saturated)")
    bench = "line_vs_simpy"
    emit(
        [
            Result(bench, "factory / bare SimPy, total", ratio_total, "x", TARGET_RATIO),
            Result(bench, "factory / bare SimPy, CPU", ratio_cpu, "x"),
        ],
        args.json,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

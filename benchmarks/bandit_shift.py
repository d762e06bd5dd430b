"""One 8-hour shift of the Bandit line: wall time, simulated hours per wall second,
and the cost per kernel event against the core benchmark's bare SimPy line.

The Bandit run is ``factory.run(scenarios/bandit.toml, seed=1, until="8h")``
with the scenario's own settings (65 stations, 42 computers, every message over
the simulated plant network, the MES writing SQLite) and ``events`` as given
(default ``summary``, what ``factory run`` does). In the same process, taking
turns, it runs the bare-SimPy 10-station line of ``line_vs_simpy.py`` (no
statistics), and prints

* the Bandit shift's wall time (best and median; target: under 5 s on one core),
  split into the simulation loop and the rest (building the model, the result
  tables), and simulated hours per wall second;
* kernel events per second of both, and their ratio (bare SimPy event rate /
  Bandit event rate): how much more a kernel event of the Bandit model costs
  than one of a hand-written SimPy model; the rest of the work the model does
  per event (messages encoded and decoded, the event log, SQLite) is in it.

Run from the repository root::

    python benchmarks/bandit_shift.py              # best of 3
    python benchmarks/bandit_shift.py --reps 5 --events none
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import time
from pathlib import Path

import factory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts, run_bare

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "bandit.toml"
SHIFT_S = 8 * 3600.0


def run_bandit(scn: factory.Scenario, events: str) -> tuple[float, float, int, factory.RunResult]:
    """(total wall s, loop wall s, kernel events, result) of one shift."""
    gc.collect()
    t0 = time.perf_counter()
    res = factory.run(scn, seed=1, until=SHIFT_S, events=events)
    return time.perf_counter() - t0, res.wall_s, res.events_processed, res


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--reps", type=int, default=3, help="repetitions (default 3)")
    parser.add_argument("--events", choices=("none", "summary", "full"), default="summary")
    parser.add_argument("--bare-hours", type=float, default=300.0, help="horizon of the bare SimPy line (h)")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    scn = factory.load_scenario(SCENARIO)
    print("\n".join(machine_facts()))
    print(f"scenario {SCENARIO.relative_to(ROOT)}, 8 h shift, seed 1, events={args.events}\n")
    totals, loops, bare_rates, rates = [], [], [], []
    res = None
    for rep in range(args.reps):
        order = ("bandit", "bare") if rep % 2 == 0 else ("bare", "bandit")
        for which in order:
            if which == "bandit":
                total, loop, events, res = run_bandit(scn, args.events)
                totals.append(total)
                loops.append(loop)
                rates.append(events / loop)
                print(f"rep {rep + 1}: bandit shift {total:6.3f} s (loop {loop:6.3f} s, {events:,} events)")
            else:
                gc.collect()
                sample = run_bare(args.bare_hours * 3600.0)
                bare_rates.append(sample.events / sample.loop_s)
                print(f"rep {rep + 1}: bare SimPy    {sample.loop_s:6.3f} s loop ({sample.events:,} events)")
    assert res is not None
    best, med = min(totals), statistics.median(totals)
    loop_best = min(loops)
    rate, bare = max(rates), max(bare_rates)
    k = res.kpis
    print()
    print(f"Bandit 8 h shift: best {best:.2f} s, median {med:.2f} s (target < 5 s on one core)")
    print(f"  simulation loop {loop_best:.2f} s, build and result tables {best - loop_best:.2f} s")
    print(f"  simulated hours per wall second: {8.0 / best:.2f} (loop only {8.0 / loop_best:.2f})")
    print(f"  kernel events {res.events_processed:,}: {rate:,.0f}/s; messages {k['messages_sent']:,} in the window")
    print(f"  pagers shipped/h {k['pagers_per_hour']:.1f}, digest {res.digest()[:16]}")
    print(f"bare SimPy 10-station line: {bare:,.0f} kernel events/s")
    print(f"ratio bare SimPy event rate / Bandit event rate: {bare / rate:.2f}")
    emit(
        [
            Result("bandit_shift", "8 h shift, best", best, "s", 5.0),
            Result("bandit_shift", "bare SimPy / Bandit event rate", bare / rate, "x"),
        ],
        args.json,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

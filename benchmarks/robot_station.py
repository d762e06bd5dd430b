"""Wall time of robot stations with a surrogate robot model against the same stations without one.

Runs a pick-and-place robot and a placer (4 placements per board) for ``--until`` simulated seconds, once
without ``robot_model`` and once with ``robot_model = { fidelity = "surrogate" }`` (the tables are built
into a temporary cache first and not timed). The two variants take turns (plain first, then surrogate
first, ...), each run after a ``gc.collect()``; the best of ``--repeat`` runs of each is taken, in wall
time (``time.perf_counter``) and in CPU time (``time.process_time``, the least disturbed by other load).
Prints the times and their ratios (target: at most 1.10). Printed, never asserted.

Run from the repository root::

    python benchmarks/robot_station.py
    python benchmarks/robot_station.py --until 2e6 --repeat 9
"""

from __future__ import annotations

import argparse
import gc
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts

import factory

STATIONS = {
    "robot": """
[[stations]]
name = "R07"
kind = "robot"
cycle = "5s"
{model}
to = "out"
""",
    "placer": """
[[stations]]
name = "R07"
kind = "placer"
cycle = "1s"
places = [{{ part = "A", qty = 4 }}]
feeders = [{{ part = "A", capacity = 100000000 }}]
{model}
to = "out"
""",
}


def scenario(kind: str, model: str, until: float) -> factory.Scenario:
    head = f'[scenario]\nname = "bench"\nuntil = {until}\n'
    src = '[[sources]]\nname = "src"\npart = "p"\ninterarrival = "10s"\nto = "R07"\n'
    return factory.loads_scenario(head + src + STATIONS[kind].format(model=model) + '[[sinks]]\nname = "out"\n')


def timed(scn: factory.Scenario) -> tuple[float, float]:
    """Wall and CPU seconds of one ``factory.run`` (after a full garbage collection, not timed)."""
    gc.collect()
    w0, c0 = time.perf_counter(), time.process_time()
    factory.run(scn, seed=1)
    return time.perf_counter() - w0, time.process_time() - c0


def best(plain: factory.Scenario, surr: factory.Scenario, repeat: int) -> tuple[tuple[float, float], ...]:
    """Best (wall s, CPU s) of ``repeat`` runs of each variant, the two taking turns."""
    runs: dict[str, list[tuple[float, float]]] = {"plain": [], "surr": []}
    for k in range(repeat):
        order = [("plain", plain), ("surr", surr)]
        for name, scn in order if k % 2 == 0 else order[::-1]:
            runs[name].append(timed(scn))
    return tuple((min(w for w, _ in r), min(c for _, c in r)) for r in runs.values())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--until", type=float, default=1e6, help="simulated seconds per run (default 1e6)")
    parser.add_argument("--repeat", type=int, default=5, help="runs per variant, best taken (default 5)")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    for line in machine_facts():
        print(line)
    print()
    results: list[Result] = []
    with tempfile.TemporaryDirectory() as cache:
        model = f'robot_model = {{ fidelity = "surrogate", cache_dir = "{Path(cache).as_posix()}" }}'
        print(f"best of {args.repeat}, wall (CPU) seconds")
        print(f"{'station':8} {'operations':>11} {'plain s':>15} {'surrogate s':>15} {'ratio':>13}")
        for kind in STATIONS:
            plain = scenario(kind, "", args.until)
            surr = scenario(kind, model, args.until)
            t0 = time.perf_counter()
            res = factory.run(surr, seed=1)  # builds the tables (not timed)
            build = time.perf_counter() - t0
            factory.run(plain, seed=1)  # warm-up (not timed)
            ops = int(res.stations["robot_ops"].loc["R07"])
            (wp, cp), (ws, cs) = best(plain, surr, args.repeat)
            print(
                f"{kind:8} {ops:11d} {wp:7.3f} ({cp:5.3f}) {ws:7.3f} ({cs:5.3f}) {ws / wp:6.3f} ({cs / cp:5.3f})"
                f"   (first run {build:.1f} s)"
            )
            results.append(Result("robot_station", f"{kind}: surrogate / plain, wall", ws / wp, "x", 1.10))
    emit(results, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

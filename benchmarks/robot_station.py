"""Wall time of robot stations with a surrogate robot model against the same stations without one.

Runs a pick-and-place robot and a placer (4 placements per board) for ``--until`` simulated seconds, once
without ``robot_model`` and once with ``robot_model = { fidelity = "surrogate" }`` (the tables are built
into a temporary cache first and not timed), best of ``--repeat`` runs, and prints the wall times and their
ratio (target: at most 1.10). Printed, never asserted.

Run from the repository root::

    python benchmarks/robot_station.py
    python benchmarks/robot_station.py --until 2e6 --repeat 5
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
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


def best(scn: factory.Scenario, repeat: int) -> float:
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        factory.run(scn, seed=1)
        walls.append(time.perf_counter() - t0)
    return min(walls)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--until", type=float, default=1e6, help="simulated seconds per run (default 1e6)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per variant, best taken (default 3)")
    args = parser.parse_args(argv)
    for line in machine_facts():
        print(line)
    print()
    with tempfile.TemporaryDirectory() as cache:
        model = f'robot_model = {{ fidelity = "surrogate", cache_dir = "{Path(cache).as_posix()}" }}'
        print(f"{'station':8} {'operations':>11} {'plain s':>9} {'surrogate s':>12} {'ratio':>7}")
        for kind in STATIONS:
            plain = scenario(kind, "", args.until)
            surr = scenario(kind, model, args.until)
            t0 = time.perf_counter()
            res = factory.run(surr, seed=1)  # builds the tables (not timed)
            build = time.perf_counter() - t0
            ops = int(res.stations.loc["R07", "robot_ops"])
            t_plain, t_surr = best(plain, args.repeat), best(surr, args.repeat)
            ratio = t_surr / t_plain
            print(f"{kind:8} {ops:11d} {t_plain:9.3f} {t_surr:12.3f} {ratio:7.3f}   (first run {build:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Grasp episodes per second: the default pymunk grasp trial of ``factory.robots.gripping``.

Runs ``grip_trial()`` (0.1 kg part, mu 0.5, 1.2 N, passive: close, lift 0.1 m, transfer 0.2 m, lower, release;
about 2300 steps of 1 ms) and the two active modes, and prints episodes per wall second and simulated seconds per
wall second. Printed, never asserted.

Run from the repository root::

    python benchmarks/grasp_episodes.py            # 20 episodes per mode
    python benchmarks/grasp_episodes.py --episodes 50
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts

from factory.robots import gripping


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="episodes per mode (default 20)")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    for line in machine_facts():
        print(line)
    print(f"pymunk   {gripping.pymunk.version}")
    print()
    print(f"{'mode':8} {'episodes/s':>11} {'sim s / wall s':>15} {'outcome':>8} {'slip mm':>9} {'final N':>8}")
    results: list[Result] = []
    for mode in ("passive", "slip", "shear"):
        gripping.grip_trial(mode=mode)  # warm-up
        t0 = time.perf_counter()
        for _ in range(args.episodes):
            out = gripping.grip_trial(mode=mode)
        wall = time.perf_counter() - t0
        rate = args.episodes / wall
        print(
            f"{mode:8} {rate:11.1f} {rate * out.duration_s:15.1f} {out.outcome:>8} {out.slip_mm:9.5f}"
            f" {out.final_force_n:8.3f}"
        )
        results.append(Result("grasp_episodes", f"{mode} episodes per wall second", rate, "1/s", better="higher"))
    emit(results, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Start-up: wall time of short ``factory`` commands as whole processes, against a bare ``python -c pass``.

Each command is run ``--reps`` times as a fresh subprocess (output discarded),
the commands taking turns (the order rotates every repetition):

* ``python -c pass``: the interpreter's own start-up, the yardstick;
* ``python -c "import factory"``;
* ``factory --help`` (target < 0.3 s, issue 15);
* ``factory validate scenarios/bandit.toml``;
* ``factory run benchmarks/one_station.toml``: a source, one machine and a sink
  for 1 simulated hour, the whole process (target < 1.0 s).

Printed: best and median wall time of each, and each best over the best of
``python -c pass`` (what the command costs in units of a bare start-up on this
machine). Printed, never asserted.

Run from the repository root::

    python benchmarks/startup.py              # best of 5
    python benchmarks/startup.py --reps 10
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts
from memory_horizon import factory_command

__all__ = ["TARGETS_S", "commands", "main", "wall"]

ROOT = Path(__file__).resolve().parents[1]
#: Targets of issue 15, seconds (printed, never asserted).
TARGETS_S = {"factory --help": 0.3, "factory run one_station.toml": 1.0}


def commands() -> dict[str, list[str]]:
    """The commands timed, by label (``python -c pass`` first)."""
    fac = factory_command()
    return {
        "python -c pass": [sys.executable, "-c", "pass"],
        "python -c 'import factory'": [sys.executable, "-c", "import factory"],
        "factory --help": [*fac, "--help"],
        "factory validate bandit.toml": [*fac, "validate", "scenarios/bandit.toml"],
        "factory run one_station.toml": [*fac, "run", "benchmarks/one_station.toml", "--progress", "never"],
    }


def wall(argv: list[str]) -> float:
    """Wall seconds of one run of ``argv`` from the repository root (it must succeed)."""
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--reps", type=int, default=5, help="runs of each command (default 5)")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    if args.reps < 1:
        parser.error("--reps must be >= 1")
    print("\n".join(machine_facts()))
    print(f"each command {args.reps} times as a fresh process, taking turns\n")
    cmds = commands()
    labels = list(cmds)
    times: dict[str, list[float]] = {k: [] for k in labels}
    for rep in range(args.reps):
        k = rep % len(labels)
        for label in labels[k:] + labels[:k]:
            times[label].append(wall(cmds[label]))
    bare = min(times["python -c pass"])
    print(f"{'command':30} {'best s':>8} {'median s':>9} {'/ bare':>8} {'target':>8}")
    results: list[Result] = []
    for label in labels:
        best = min(times[label])
        target = TARGETS_S.get(label)
        shown = f"< {target:g} s" if target is not None else ""
        print(f"{label:30} {best:8.3f} {statistics.median(times[label]):9.3f} {best / bare:8.1f} {shown:>8}")
        if target is not None:
            results.append(Result("startup", label, best, "s", target))
        if label != "python -c pass":
            results.append(Result("startup", f"{label} / python -c pass", best / bare, "x"))
    emit(results, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

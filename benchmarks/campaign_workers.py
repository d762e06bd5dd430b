"""Replications per minute of the Bandit shift with 1 and 2 local workers, and the speed-up.

A campaign of ``--replications`` 8-hour Bandit shifts (``scenarios/bandit.toml``,
one design point, seeds 1, 2, ...) is run twice in this process, taking turns:
serially in-process (``workers=1``) and on a local pool of spawned worker
processes (``workers=2``), each time into a fresh result folder. Printed: wall
time and replications per minute of each, and the speed-up (serial wall time /
pool wall time); the target is >= 1.8 on 2 cores. The rows of the two runs must
be equal (digests and KPIs), which the script checks.

The pool's time includes starting the worker processes (each imports factory
and its dependencies) and writing one Parquet file per replication.

Run from the repository root::

    python benchmarks/campaign_workers.py                  # 10 replications
    python benchmarks/campaign_workers.py --replications 10 --until 4h
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

import factory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts

ROOT = Path(__file__).resolve().parents[1]

CAMPAIGN = """
[campaign]
name = "bandit-shifts"
scenario = "{scenario}"
replications = {replications}
until = "{until}"
seed = 1
"""


def timed(path: Path, workers: int, out: Path) -> tuple[float, pd.DataFrame]:
    t0 = time.perf_counter()
    df = factory.run_campaign(path, workers=workers, out=out)
    return time.perf_counter() - t0, df


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--replications", type=int, default=10, help="replications (default 10)")
    parser.add_argument("--until", default="8h", help="horizon of each replication (default 8h)")
    parser.add_argument("--workers", type=int, default=2, help="workers of the pool (default 2)")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    print("\n".join(machine_facts()))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "shifts.toml"
        scenario = (ROOT / "scenarios" / "bandit.toml").as_posix()
        path.write_text(CAMPAIGN.format(scenario=scenario, replications=args.replications, until=args.until))
        print(f"campaign: {args.replications} Bandit replications of {args.until}, seeds 1..{args.replications}\n")
        serial_s, serial = timed(path, 1, Path(tmp) / "serial")
        pool_s, pool = timed(path, args.workers, Path(tmp) / "pool")
    volatile = ["wall_s", "attempts"]
    pd.testing.assert_frame_equal(serial.drop(columns=volatile), pool.drop(columns=volatile))
    n = args.replications
    print(f"1 worker (serial):  {serial_s:7.2f} s  {60 * n / serial_s:6.2f} replications/min")
    print(f"{args.workers} workers (spawn): {pool_s:7.2f} s  {60 * n / pool_s:6.2f} replications/min")
    print(f"speed-up {serial_s / pool_s:.2f}x (target >= 1.8x on 2 cores); rows equal: yes")
    emit(
        [
            Result(
                "campaign_workers",
                f"speed-up {args.workers} workers / 1, {n} replications",
                serial_s / pool_s,
                "x",
                1.8,
                better="higher",
            )
        ],
        args.json,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

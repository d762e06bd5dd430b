"""The Bandit shift with its messages over Eclipse Zenoh against the local bus, in one run.

``factory.run(scenarios/bandit.toml, seed=1, until="8h", events="none")`` with
``bus="local"`` (the simulated plant network only) and ``bus="zenoh"`` (the same
timing, every message's bytes published over zenoh between client sessions of
the areas to the hub on a private unix socket, admitted only once received),
taking turns. Prints the wall times (best of ``--reps``), the ratio zenoh /
local (target <= 1.2), the same ratio of the main thread's CPU time (less
sensitive to other work on the machine, but it counts the polling while waiting),
the messages moved and the zenoh puts that carried them, how often and how long
(wall seconds) the simulation had to wait for zenoh, and checks that both runs
have the same digest.

Run from the repository root::

    python benchmarks/zenoh_bus.py            # best of 3
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import factory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--until", default="8h")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    print("\n".join(machine_facts()))
    scn = factory.load_scenario(ROOT / "scenarios" / "bandit.toml")
    times: dict[str, list[float]] = {"local": [], "zenoh": []}
    digests: dict[str, str] = {}
    cpu: dict[str, list[float]] = {"local": [], "zenoh": []}
    waits: list[tuple[int, float, int, int]] = []

    def keep(model: Any) -> None:
        keep.bus = model.bus  # type: ignore[attr-defined]

    for rep in range(args.reps):
        for bus in ("local", "zenoh") if rep % 2 == 0 else ("zenoh", "local"):
            t0, c0 = time.perf_counter(), time.thread_time()
            res = factory.run(scn, seed=1, until=args.until, events="none", bus=bus, on_model=keep)
            times[bus].append(time.perf_counter() - t0)
            cpu[bus].append(time.thread_time() - c0)
            digests[bus] = res.digest()
            note = ""
            if bus == "zenoh":
                zb = keep.bus  # type: ignore[attr-defined]
                waits.append((zb.n_waits, zb.waited_s, zb.n_published, zb.n_puts))
                note = f"  ({zb.n_waits:,} waits, {zb.waited_s:.2f} s)"
            print(f"rep {rep + 1}: {bus:5s} {times[bus][-1]:6.2f} s (cpu {cpu[bus][-1]:6.2f} s){note}")
    assert digests["local"] == digests["zenoh"], "zenoh and local digests differ"
    local, zen = min(times["local"]), min(times["zenoh"])
    print(f"\nBandit {args.until}: local {local:.2f} s, zenoh {zen:.2f} s, ratio zenoh/local {zen / local:.2f}")
    print(
        f"  main-thread cpu: local {min(cpu['local']):.2f} s, zenoh {min(cpu['zenoh']):.2f} s, ratio"
        f" {min(cpu['zenoh']) / min(cpu['local']):.2f}"
    )
    n_waits, wait_s, published, puts = min(waits)
    print(
        f"  messages {res.kpis['messages_sent']:,} in the window, {published:,} over zenoh in {puts:,} puts;"
        f" waits for zenoh per run {n_waits:,} ({wait_s:.2f} s; fewest of {len(waits)})"
    )
    print(f"  digests equal: {digests['zenoh'][:16]}")
    emit([Result("zenoh_bus", f"zenoh / local, Bandit {args.until}", zen / local, "x", 1.2)], args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

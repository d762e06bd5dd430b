"""The Bandit shift with its 27 placement robots controlled by a URPP, against the same shift
without (each robot its own controller), in one run.

The URPP run is ``scenarios/bandit.toml`` with ``controller = "urpp"`` in the robot
template and a ``[urpp]`` table (N = 16, TMR, the robot controller pipeline, a 5 ms
deadline, no faults): every operation of every robot on a pallet is one n-version control
cycle on the URPP's simulated network. Prints both wall times, the ratio, the
control cycles and their latency, and the pagers per hour of both (equal
throughput: a fault-free URPP answers in about 1 ms).

Run from the repository root::

    python benchmarks/urpp_bandit.py --until 8h
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import factory

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts

ROOT = Path(__file__).resolve().parents[1]
URPP_TABLE = """
[urpp]
n_ports = 16
versions = 3
deadline = "5ms"
"""


def urpp_bandit() -> factory.Scenario:
    """scenarios/bandit.toml with its robots controlled by a URPP."""
    path = ROOT / "scenarios" / "bandit.toml"
    text = path.read_text()
    text = text.replace(
        '[templates.robot]\nkind = "placer"\n', '[templates.robot]\nkind = "placer"\ncontroller = "urpp"\n'
    )
    assert 'controller = "urpp"' in text, "the robot template of bandit.toml changed"
    return factory.loads_scenario(text + URPP_TABLE, str(path))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--until", default="8h")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    print("\n".join(machine_facts()))
    plain = factory.load_scenario(ROOT / "scenarios" / "bandit.toml")
    with_urpp = urpp_bandit()
    t0 = time.perf_counter()
    a = factory.run(plain, seed=1, until=args.until, events="none")
    ta = time.perf_counter() - t0
    t0 = time.perf_counter()
    b = factory.run(with_urpp, seed=1, until=args.until, events="none")
    tb = time.perf_counter() - t0
    k = b.kpis
    print(f"\nBandit {args.until}: robots' own controllers {ta:.2f} s, URPP-controlled {tb:.2f} s, ratio {tb / ta:.2f}")
    print(
        f"  URPP cycles {k['urpp_cycles']:,} (agreed-correct {k['urpp_agreed_correct']:,}), "
        f"latency p50 {k['urpp_latency_p50_s'] * 1e3:.3f} ms, p99 {k['urpp_latency_p99_s'] * 1e3:.3f} ms"
    )
    print(f"  pagers/h {a.kpis['pagers_per_hour']:.1f} without, {k['pagers_per_hour']:.1f} with the URPP")
    emit([Result("urpp_bandit", f"URPP / own controllers, Bandit {args.until}", tb / ta, "x")], args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

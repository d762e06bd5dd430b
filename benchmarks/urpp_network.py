"""URPP network simulation speed: message-hops simulated per wall second.

Runs uniform random traffic on the 64-port extra-stage delta network
(``factory.urpp.run_uniform_traffic``: Poisson messages of 1024 bits at
30 % of a processor link's capacity, every message multicast over both paths,
virtual cut-through, buffers of 2 messages) and prints, best of ``--reps``:

* switch hops simulated per wall second (one hop = one message copy passing one
  switch), and link traversals per wall second;
* SimPy kernel events per second and per hop;
* the run's figures (accepted throughput, mean latency, share of hops cut through),
  so a faster run can be seen to be the same run.

Printed, not asserted. Run from the repository root::

    python benchmarks/urpp_network.py
    python benchmarks/urpp_network.py --ports 64 --load 0.3 --slots 2000 --reps 3
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import time
from pathlib import Path

from factory.urpp import SwitchingConfig, run_uniform_traffic

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--ports", type=int, default=64, help="processors (a power of two, default 64)")
    parser.add_argument("--load", type=float, default=0.3, help="offered load per processor (default 0.3)")
    parser.add_argument("--slots", type=float, default=1500.0, help="horizon in message times L/B (default 1500)")
    parser.add_argument("--switching", choices=("vct", "saf"), default="vct")
    parser.add_argument("--reps", type=int, default=3, help="repetitions (default 3)")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    cfg = SwitchingConfig(switching=args.switching)
    print("\n".join(machine_facts()))
    print(
        f"URPP network: {args.ports} ports, load {args.load:.0%}, {args.slots:g} message times, "
        f"{args.switching}, multicast, H={cfg.header_bits} bit, B={cfg.bandwidth_bps:g} bit/s, "
        f"t_route={cfg.route_delay_s:g} s, buffers {cfg.buffer_messages} messages, L=1024 bit\n"
    )
    walls, rates = [], []
    net = None
    for rep in range(args.reps):
        gc.collect()
        t0 = time.perf_counter()
        sim, net = run_uniform_traffic(
            args.ports, args.load, config=cfg, duration_slots=args.slots, warmup_slots=0.0, seed=1
        )
        wall = time.perf_counter() - t0
        hops = net.stats.hops
        walls.append(wall)
        rates.append(hops / wall)
        events = sim.events_processed()
        print(f"rep {rep + 1}: {wall:6.3f} s, {hops:,} hops, {events:,} kernel events")
    assert net is not None
    st = net.stats
    best = min(walls)
    links = st.hops + sum(r.copies for r in net.records if r.delivered)  # a copy crosses one link more than switches
    print()
    print(f"message-hops per wall second: {max(rates):,.0f} (median {statistics.median(rates):,.0f})")
    print(f"link traversals per wall second: ~{links / best:,.0f}")
    events = sim.events_processed()
    print(f"kernel events per second: {events / best:,.0f}, per hop {events / st.hops:.2f}")
    t_msg = 1024 / cfg.bandwidth_bps
    accepted = st.delivered * t_msg / (args.ports * sim.now)
    print(
        f"run: {st.sent:,} messages sent, {st.delivered:,} delivered, {st.duplicates:,} duplicates, "
        f"accepted {accepted:.3f} per node per L/B, mean latency {st.latency_mean_s * 1e6:.2f} us, "
        f"cut through {st.cut_through_fraction:.1%}"
    )
    emit([Result("urpp_network", "message-hops per wall second", max(rates), "1/s", better="higher")], args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

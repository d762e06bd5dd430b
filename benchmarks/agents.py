"""The Bandit shift with cell controllers in agent processes, against one process, in one run.

``factory.run(scenarios/bandit.toml, seed=1, until="8h", events="none")`` three
ways, taking turns: ``bus="local"``; ``bus="zenoh"``; and
``bus=ZenohTransport(listen=..., agents=...)`` with every cell controller of the
line run by ``--agents`` agent processes
(``factory agent``, started here, connected to the run's hub on a private unix
socket). All of it twice: as the scenario is (instantaneous local I/O: the
agents run in lock-step), and with a fieldbus latency on every cell controller
(``--io-latency``, 1 ms: the agents run in windows). Prints the wall time of
the simulation itself (``RunResult.wall_s``, best of ``--reps``; the agents'
start-up, about 2 s, is printed apart), the ratios, how many requests the kernel
sent the agents (and in how many windows), and checks that the three digests of
each mode are equal.

Run from the repository root::

    python benchmarks/agents.py              # best of 3, two agents
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import factory
import factory.agents
from factory.network.zenoh_bus import ZenohTransport, private_endpoint

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_result import Result, add_json_arg, emit
from line_vs_simpy import machine_facts

ROOT = Path(__file__).resolve().parents[1]
BANDIT = ROOT / "scenarios" / "bandit.toml"


def _cells() -> list[str]:
    scn = factory.load_scenario(BANDIT)
    return sorted(c.name for c in scn.computers if getattr(c, "kind", "") == "cell")


def _with_agents(n: int, until: str, overrides: list[str]) -> tuple[Any, float]:
    cells = _cells()
    plan = {f"a{i + 1}": cells[i::n] for i in range(n)}
    endpoint = private_endpoint()
    t0 = time.perf_counter()
    procs = [
        subprocess.Popen([sys.executable, "-m", "factory", "agent", "--connect", endpoint, "--name", name], cwd=ROOT)
        for name in plan
    ]
    try:
        res = factory.run(
            BANDIT,
            seed=1,
            until=until,
            events="none",
            bus=ZenohTransport(listen=endpoint, agents=plan),
            overrides=overrides,
        )
    finally:
        for p in procs:
            p.wait(timeout=60)
    return res, time.perf_counter() - t0 - res.wall_s


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--until", default="8h")
    parser.add_argument("--agents", type=int, default=2)
    parser.add_argument("--io-latency", default="1ms", help="the cells' fieldbus latency of the windowed runs")
    add_json_arg(parser)
    args = parser.parse_args(argv)
    print("\n".join(machine_facts()))
    fieldbus = [f"computers.{c}.io_latency={args.io_latency}" for c in _cells()]
    modes = [("lock-step (io_latency = 0)", []), (f"windows (io_latency = {args.io_latency})", fieldbus)]
    results: list[Result] = []
    for mode, overrides in modes:
        times: dict[str, list[float]] = {"local": [], "zenoh": [], "agents": []}
        digests: dict[str, str] = {}
        kpis: dict[str, Any] = {}
        startup: list[float] = []
        for rep in range(args.reps):
            order = ["local", "zenoh", "agents"]
            for way in order[rep % 3 :] + order[: rep % 3]:
                if way == "agents":
                    res, extra = _with_agents(args.agents, args.until, overrides)
                    startup.append(extra)
                    kpis = res.kpis
                else:
                    res = factory.run(BANDIT, seed=1, until=args.until, events="none", bus=way, overrides=overrides)
                times[way].append(res.wall_s)
                digests[way] = res.digest()
                print(f"{mode}, rep {rep + 1}: {way:6s} {res.wall_s:6.2f} s")
        assert len(set(digests.values())) == 1, f"digests differ: {digests}"
        local, zen, ag = (min(times[k]) for k in ("local", "zenoh", "agents"))
        requests = int(kpis["agent_requests"])
        print(f"\nBandit {args.until}, {args.agents} agents running all cell controllers, {mode}:")
        print(f"  local {local:.2f} s, zenoh {zen:.2f} s, agents {ag:.2f} s (+ {min(startup):.1f} s agent start-up)")
        print(f"  ratio agents/local {ag / local:.2f}, agents/zenoh {ag / zen:.2f}")
        print(f"  requests to the agents per run {requests:,} ({ag / requests * 1e6:.0f} us each, all in)")
        if kpis["agent_window_s"] > 0:
            print(f"  windows of {kpis['agent_window_s'] * 1e3:g} ms in which agents ran: {kpis['agent_windows']:,}")
        print(f"  digests equal: {digests['agents'][:16]}\n")
        results.append(Result("agents", f"agents / local, {mode.split()[0]}", ag / local, "x"))
    emit(results, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

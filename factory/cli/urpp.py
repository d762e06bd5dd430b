"""``factory urpp``: experiments on the URPP model from the command line.

::

    factory urpp latency --ports 16 --switching vct --load 0.05:0.6:0.05 [--json]
    factory urpp reliability SCENARIO [--missions N] [--mission T] [--workers N] [--json]

``latency`` prints, per offered load (messages per processor per message time
L/B), the mean latency, the accepted throughput and the share of switch hops cut
through (BookSim style), from uniform random traffic on the extra-stage delta
network (:func:`factory.urpp.offered_load_sweep`).

``reliability`` runs Monte Carlo missions of a scenario with a ``[urpp]`` table
through the campaign runner (one replication per mission, seeds 0..N-1): the
URPP model itself decides every control cycle. A mission succeeds when every
cycle in it was agreed and correct. It prints the mission reliability with its
exact (Clopper–Pearson) 95 % interval (with no failure, the rule-of-three bound
as well) beside the analytic value from the version fault model, ``R_cycle ^
cycles`` with ``R_cycle`` the chance that no stage of the pipeline loses its
majority (n-modular redundancy, independent or Eckhardt–Lee), and the Markov
MTTF with repair of one replica group under the node fault rates.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict
from typing import Any

from .arguments import UsageError

__all__ = ["MISSION_FAILURES", "add_parser", "main", "parse_range"]


def parse_range(text: str) -> list[float]:
    """``"0.05:0.6:0.05"`` -> [0.05, 0.1, ..., 0.6]; ``"0.1,0.3"`` -> [0.1, 0.3]; ``"0.2"`` -> [0.2].

    >>> parse_range("0.1:0.3:0.1")
    [0.1, 0.2, 0.3]
    """
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            if not step > 0 or stop < start:
                raise UsageError(f"--load: got {text!r} (expected START:STOP:STEP with STEP > 0, STOP >= START)")
            n = math.floor((stop - start) / step + 1e-9)
            return [round(start + i * step, 12) for i in range(n + 1)]
        values = [float(x) for x in text.split(",")]
    except ValueError as exc:
        if isinstance(exc, UsageError):
            raise
        raise UsageError(f"--load: got {text!r} (expected START:STOP:STEP or a list such as 0.1,0.3)") from None
    return values


def add_parser(subparsers: Any) -> None:
    """Add ``urpp`` and its sub-commands to the ``factory`` command's sub-parsers."""
    u = subparsers.add_parser("urpp", help="experiments on the URPP model (latency, mission reliability)")
    sub = u.add_subparsers(dest="urpp_command", metavar="COMMAND", parser_class=type(u))
    sub.required = True
    lat = sub.add_parser("latency", help="offered load against latency, throughput and cut-through share")
    lat.add_argument("--ports", type=int, default=16, help="processors N (a power of 2, default 16)")
    lat.add_argument("--switching", choices=("vct", "saf"), default="vct", help="switching (default vct)")
    lat.add_argument("--load", default="0.05:0.6:0.05", help="offered loads: START:STOP:STEP or a list")
    lat.add_argument("--length-bits", type=int, default=1024, help="message length L, bits (default 1024)")
    lat.add_argument("--single-path", action="store_true", help="one path per message instead of both")
    lat.add_argument("--slots", type=float, default=500.0, help="run length in message times L/B (default 500)")
    lat.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    lat.add_argument("--json", action="store_true", help="print the rows as JSON")
    rel = sub.add_parser("reliability", help="Monte Carlo mission reliability against the analytic values")
    rel.add_argument("scenario", metavar="SCENARIO", help="a scenario with a [urpp] table")
    rel.add_argument("--missions", type=int, default=50, help="missions (replications, default 50)")
    rel.add_argument("--mission", default=None, metavar="T", help="mission time (default: the scenario's until)")
    rel.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    rel.add_argument("--json", action="store_true", help="print the result as JSON")
    u.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Run ``factory urpp ...``; returns the exit code (raises :class:`UsageError` on bad input)."""
    if args.urpp_command == "reliability":
        return _reliability(args)
    return _latency(args)


#: What a mission must not see (KPIs of a run with a URPP).
MISSION_FAILURES = ("urpp_agreed_wrong", "urpp_no_majority", "urpp_deadline_miss")


def _reliability(args: argparse.Namespace) -> int:
    import tempfile
    from pathlib import Path

    from ..campaign import run_campaign
    from ..reports.campaign import clopper_pearson
    from ..scenario.loader import load
    from ..sim.timeparse import DurationError, parse_duration
    from ..urpp import coincident_failure_probability, nmr_mttf, rule_of_three

    if args.missions < 1:
        raise UsageError(f"--missions: got {args.missions} (expected a whole number >= 1)")
    scn = load(args.scenario)
    cfg = scn.urpp
    if cfg is None:
        raise UsageError(f"{args.scenario}: no [urpp] table (expected a scenario whose robots a URPP controls)")
    try:
        mission_s = parse_duration(args.mission) if args.mission is not None else scn.meta.until
    except DurationError as exc:
        raise UsageError(f"--mission: {exc}") from None
    if not mission_s > scn.meta.warmup:
        raise UsageError(f"--mission: must be after the warm-up ({scn.meta.warmup:g} s)")
    require = ", ".join(f'{{ kpi = "{k}", max = 0 }}' for k in MISSION_FAILURES)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "missions.toml"
        path.write_text(
            f'[campaign]\nname = "urpp-missions"\nscenario = "{Path(args.scenario).resolve().as_posix()}"\n'
            f"replications = {args.missions}\nuntil = {mission_s!r}\nseed = 0\n[mission]\nrequire = [{require}]\n"
        )
        rows = run_campaign(path, workers=args.workers)
    ok = rows[rows["status"] == "ok"]
    n = len(ok)
    successes = int(ok["mission"].fillna(False).astype(bool).sum())
    low, high = clopper_pearson(successes, n) if n else (math.nan, math.nan)
    cycles = float(ok["urpp_cycles"].mean()) if n else math.nan
    stage_fail = coincident_failure_probability(
        cfg.versions, cfg.design_fault_probability, cfg.difficulty, cfg.difficulty_concentration
    )
    r_cycle = (1.0 - stage_fail) ** len(cfg.tasks)
    analytic = r_cycle**cycles if math.isfinite(cycles) else math.nan
    lam = cfg.node.permanent_rate_per_s
    mttf_h = nmr_mttf(cfg.versions, lam, 1.0 / cfg.node.repair_mean_s) / 3600.0 if lam > 0 else math.inf
    out: dict[str, Any] = {
        "missions": n,
        "failed_runs": int(len(rows) - n),
        "mission_s": mission_s,
        "successes": successes,
        "reliability": successes / n if n else math.nan,
        "reliability_low95": low,
        "reliability_high95": high,
        "cycles_per_mission": cycles,
        "analytic_reliability": analytic,
        "analytic_cycle_reliability": r_cycle,
        "group_mttf_h": mttf_h,
        "failure_upper95_rule_of_three": rule_of_three(n) if n and successes == n else None,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"URPP missions of {args.scenario}: {n} missions of {mission_s:g} s ({cycles:.0f} control cycles each)")
    print(f"  mission reliability {out['reliability']:.4f}  (95 % Clopper-Pearson {low:.4f} .. {high:.4f})")
    if out["failure_upper95_rule_of_three"] is not None:
        print(
            f"  no failure seen: failure probability below {out['failure_upper95_rule_of_three']:.4f} (rule of three)"
        )
    print(f"  analytic (n-version, {cfg.difficulty} faults): {analytic:.4f}  (per cycle {r_cycle:.6f})")
    print(f"  MTTF of a replica group of {cfg.versions} with repair: {mttf_h:.4g} h")
    return 0


def _latency(args: argparse.Namespace) -> int:
    from ..urpp import SwitchingConfig, offered_load_sweep

    loads = parse_range(args.load)
    if args.ports < 2 or args.ports & (args.ports - 1):
        raise UsageError(f"--ports: got {args.ports} (expected a power of 2 >= 4)")
    if not all(0 < x <= 1 for x in loads):
        raise UsageError(f"--load: got {args.load!r} (expected loads in (0, 1])")
    if args.length_bits <= 32:
        raise UsageError(f"--length-bits: got {args.length_bits} (expected more than the 32-bit header)")
    rows = offered_load_sweep(
        args.ports,
        loads,
        config=SwitchingConfig(switching=args.switching),
        length_bits=args.length_bits,
        multicast=not args.single_path,
        duration_slots=args.slots,
        warmup_slots=args.slots / 5,
        seed=args.seed,
    )
    if args.json:
        print(json.dumps([asdict(r) for r in rows], indent=2))
        return 0
    paths = "single path" if args.single_path else "both paths (multicast)"
    print(f"URPP N={args.ports}, {args.switching}, L={args.length_bits} bits, {paths}, seed {args.seed}")
    print(f"{'offered':>8} {'accepted':>9} {'latency_us':>11} {'net_us':>8} {'cut-through':>12} {'lost':>5}")
    for r in rows:
        print(
            f"{r.offered_load:8.3f} {r.accepted_throughput:9.3f} {r.latency_mean_s * 1e6:11.2f}"
            f" {r.network_latency_mean_s * 1e6:8.2f} {r.cut_through_fraction:12.3f} {r.lost:5d}"
        )
    return 0

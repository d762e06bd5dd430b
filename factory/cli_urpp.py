"""``factory urpp``: experiments on the URPP model from the command line.

::

    factory urpp latency --ports 16 --switching vct --load 0.05:0.6:0.05 [--json]

prints, per offered load (messages per processor per message time L/B), the mean
latency, the accepted throughput and the share of switch hops cut through
(BookSim style), from uniform random traffic on the extra-stage delta network
(:func:`factory.urpp.offered_load_sweep`).
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict
from typing import Any

__all__ = ["UsageError", "add_parser", "main", "parse_range"]


class UsageError(ValueError):
    """A bad command-line value (one line; exit code 2)."""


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
    u = subparsers.add_parser("urpp", help="experiments on the URPP model (latency against load)")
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


def main(args: argparse.Namespace) -> int:
    """Run ``factory urpp ...``; returns the exit code (raises :class:`UsageError` on bad input)."""
    from .urpp import SwitchingConfig, offered_load_sweep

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

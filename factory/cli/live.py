"""``factory watch`` and ``factory inject``: talk to a running zenoh simulation from outside
(:mod:`factory.network.zenoh_tools`).

::

    factory watch --connect ENDPOINT [KEYEXPR] [--count N] [--timeout S]
    factory inject --connect ENDPOINT [--run RUN] FAULT
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from .arguments import UsageError, first_line

__all__ = ["add_parsers", "inject", "watch"]


def add_parsers(subparsers: Any) -> None:
    """Add ``watch`` and ``inject`` to the sub-commands of ``factory``."""
    w = subparsers.add_parser("watch", help="print the messages of a running zenoh simulation as JSON lines")
    w.add_argument("--connect", required=True, metavar="ENDPOINT", help="the simulation's zenoh endpoint")
    w.add_argument("keyexpr", nargs="?", default="factory/**", metavar="KEYEXPR", help="only messages on these keys")
    w.add_argument("--count", type=int, default=None, metavar="N", help="stop after N lines")
    w.add_argument("--timeout", type=float, default=None, metavar="S", help="stop after S seconds without a line")
    w.set_defaults(handler=watch)

    inj = subparsers.add_parser("inject", help="inject a fault into a running zenoh simulation (--allow-inject)")
    inj.add_argument("--connect", required=True, metavar="ENDPOINT", help="the simulation's zenoh endpoint")
    inj.add_argument("--run", default=None, metavar="RUN", help="the run's key (default: whichever run the hub serves)")
    inj.add_argument(
        "fault",
        metavar="FAULT",
        help='a fault as JSON, e.g. \'{"kind": "station-breakdown", "target": "cells/R01", "duration": "10m"}\'',
    )
    inj.set_defaults(handler=inject)


def watch(args: argparse.Namespace) -> int:
    """``factory watch``: JSON lines of the deliveries on stdout until ``--count`` or ``--timeout``."""
    from ..network.zenoh_tools import watch as watch_run

    try:
        stats = watch_run(args.connect, args.keyexpr, sys.stdout, count=args.count, timeout_s=args.timeout)
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # zenoh.ZError: no simulation at that endpoint
        raise UsageError(f"--connect: cannot connect to {args.connect} ({first_line(exc)})") from None
    if stats.missed:
        sys.stderr.write(f"watch: {stats.missed} lines missed (the watcher was slower than the run)\n")
    return 0


def inject(args: argparse.Namespace) -> int:
    """``factory inject``: publish one fault table on the run's injection key."""
    from ..network.zenoh_tools import inject as inject_fault

    try:
        fault = json.loads(args.fault)
    except json.JSONDecodeError as exc:
        raise UsageError(f"FAULT: not JSON ({exc.msg} at column {exc.colno})") from None
    if not isinstance(fault, dict):
        raise UsageError("FAULT: expected a JSON object with kind, target and duration")
    try:
        inject_fault(args.connect, fault, args.run)
    except Exception as exc:  # zenoh.ZError: no simulation at that endpoint
        raise UsageError(f"--connect: cannot connect to {args.connect} ({first_line(exc)})") from None
    return 0

"""``factory validate SCENARIO [--set key.path=value ...]``: check a scenario file and exit."""

from __future__ import annotations

import argparse
from typing import Any

from ..sim.timeparse import format_duration

__all__ = ["add_parser", "main"]


def add_parser(subparsers: Any) -> None:
    """Add ``validate`` to the sub-commands of ``factory``."""
    v = subparsers.add_parser("validate", help="check a scenario file and exit")
    v.add_argument("scenario", metavar="SCENARIO")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    v.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Load the scenario (errors are raised: one line, exit 2) and print what it holds."""
    from ..scenario.loader import load

    scn = load(args.scenario, args.overrides)
    kinds: dict[str, int] = {}
    for _, _, cfg in scn.nodes():
        k = cfg.kind
        kinds[k] = kinds.get(k, 0) + 1
    parts = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    print(f"ok: {args.scenario}: {scn.name} ({parts}; until {format_duration(scn.meta.until)})")
    return 0

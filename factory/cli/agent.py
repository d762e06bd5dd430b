"""``factory agent --connect ENDPOINT --name NAME [--scenario FILE] [--wait S]``: run cell
controllers of a zenoh simulation in this process (:func:`factory.agents.serve`)."""

from __future__ import annotations

import argparse
import re
import sys
from typing import Any

from ..scenario.errors import ScenarioError
from .arguments import UsageError, first_line

__all__ = ["add_parser", "main"]


def add_parser(subparsers: Any) -> None:
    """Add ``agent`` to the sub-commands of ``factory``."""
    ag = subparsers.add_parser("agent", help="run cell controllers of a zenoh simulation in this process")
    ag.add_argument("--connect", required=True, metavar="ENDPOINT", help="the simulation's zenoh endpoint")
    ag.add_argument(
        "--name", required=True, metavar="NAME", help="this agent's name (as in the run's --agent NAME=...)"
    )
    ag.add_argument(
        "--scenario", default=None, metavar="FILE", help="the scenario file (default: the path the simulation names)"
    )
    ag.add_argument(
        "--wait", type=float, default=30.0, metavar="S", help="seconds to keep trying to connect (default 30)"
    )
    ag.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Serve the run until it ends (0) or the kernel vanishes (1)."""
    from ..agents import serve

    if not re.match(r"^[A-Za-z0-9_-]+$", args.name):
        raise UsageError(f"--name: {args.name!r} (use letters, digits, _ and - only)")
    try:

        def ready(run_key: str, computers: list[str]) -> None:
            sys.stderr.write(f"agent {args.name}: running {', '.join(computers)} for run {run_key}\n")
            sys.stderr.flush()

        code = serve(args.connect, args.name, scenario=args.scenario, connect_s=args.wait, on_ready=ready)
        sys.stderr.write(f"agent {args.name}: {'run over' if code == 0 else 'the simulation is gone'}\n")
        return code
    except KeyboardInterrupt:
        return 130
    except ScenarioError:
        raise
    except Exception as exc:  # zenoh.ZError: no simulation at that endpoint
        if "zenoh" in type(exc).__module__.lower() or type(exc).__name__ == "ZError":
            raise UsageError(f"--connect: cannot connect to {args.connect} ({first_line(exc)})") from None
        raise

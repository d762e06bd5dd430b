"""The parser of the ``factory`` command, its sub-commands and its exit codes (see :mod:`factory.cli`)."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from .._version import __version__
from ..cells.core.queues import ModelError
from ..reports.report import ReportError
from ..scenario.errors import ScenarioError
from . import agent, campaign, live, report, run, urpp, validate
from .arguments import Parser, UsageError

__all__ = ["main", "parser"]

log = logging.getLogger("factory")


def parser() -> argparse.ArgumentParser:
    """The parser of ``factory`` with every sub-command (each module's ``add_parser``)."""
    p = Parser(prog="factory", description="Discrete-event simulation of automated factories.")
    p.add_argument("--version", action="version", version=f"factory {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    run.add_parser(sub)
    validate.add_parser(sub)
    campaign.add_parser(sub)
    urpp.add_parser(sub)
    live.add_parsers(sub)
    agent.add_parser(sub)
    report.add_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``factory`` command; returns the exit code."""
    args = parser().parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    try:
        code: int = args.handler(args)
        return code
    except (ScenarioError, UsageError, ReportError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except ModelError as exc:
        sys.stderr.write(f"error: {args.scenario}: the model cannot go on: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("\ninterrupted: nothing was written\n")
        return 130
    except Exception as exc:  # pragma: no cover - reported, not expected
        log.debug("unexpected failure", exc_info=True)
        sys.stderr.write(f"error: unexpected {type(exc).__name__}: {exc} (run with -vv for details)\n")
        return 1

"""The parser of the ``factory`` command, its sub-commands and its exit codes (see :mod:`factory.cli`)."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from .._version import __version__
from . import agent, campaign, live, report, run, urpp, validate
from .arguments import Parser, UsageError

__all__ = ["main", "parser"]

log = logging.getLogger("factory")

#: The commands whose options come from the registered transports (which need their
#: modules): listed by their help line unless named (see :func:`parser`).
_TRANSPORT_COMMANDS = {"run": run, "campaign": campaign}


def parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of ``factory`` with every sub-command (each module's ``add_parser``).

    ``command``: the sub-command the arguments name, if known (:func:`main`). ``run`` and
    ``campaign`` then get their options only if named, else they are listed with their help
    line: ``factory --help`` and ``factory validate`` import no transport.
    """
    p = Parser(prog="factory", description="Discrete-event simulation of automated factories.")
    p.add_argument("--version", action="version", version=f"factory {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for name, module in _TRANSPORT_COMMANDS.items():
        if command is None or command == name:
            module.add_parser(sub)
        else:
            sub.add_parser(name, help=module.HELP)
        if name == "run":
            validate.add_parser(sub)
    urpp.add_parser(sub)
    live.add_parsers(sub)
    agent.add_parser(sub)
    report.add_parser(sub)
    return p


def _command_of(argv: Sequence[str]) -> str:
    """The sub-command ``argv`` names: its first word that is not an option ("" if none)."""
    return next((a for a in argv if not a.startswith("-")), "")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``factory`` command; returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser(_command_of(argv)).parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    try:
        code: int = args.handler(args)
        return code
    except KeyboardInterrupt:
        sys.stderr.write("\ninterrupted: nothing was written\n")
        return 130
    except Exception as exc:
        return _failure(exc, args)


def _failure(exc: Exception, args: argparse.Namespace) -> int:
    """Report ``exc`` on one line; the exit code (2: invalid input, 1: unexpected). The error
    classes are imported here, when a command failed: a command pays only for its own modules."""
    from ..cells.core.queues import ModelError
    from ..reports.report import ReportError
    from ..scenario.errors import ScenarioError

    if isinstance(exc, ScenarioError | UsageError | ReportError):
        sys.stderr.write(f"error: {exc}\n")
        return 2
    if isinstance(exc, ModelError):
        sys.stderr.write(f"error: {args.scenario}: the model cannot go on: {exc}\n")
        return 2
    log.debug("unexpected failure", exc_info=exc)  # pragma: no cover - reported, not expected
    sys.stderr.write(f"error: unexpected {type(exc).__name__}: {exc} (run with -vv for details)\n")
    return 1

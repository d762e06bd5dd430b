"""The ``factory`` command: one module per command (or idea).

::

    factory run SCENARIO [--seed N] [--until T] [--warmup T] [--out DIR] [--json]
                         [--set key.path=value ...] [--events none|summary|full]
                         [--bus local|zenoh] [--replay JOURNAL] [--pace X]
                         [--progress auto|always|never]
    factory run ... --bus zenoh [--zenoh-listen ENDPOINT] [--zenoh-config FILE] [--allow-inject]
    factory run ... --bus zenoh --zenoh-listen ENDPOINT --agent NAME=CELL[,CELL...] [--agent-wait S]
    factory watch --connect ENDPOINT [KEYEXPR] [--count N] [--timeout S]
    factory inject --connect ENDPOINT [--run RUN] FAULT
    factory agent --connect ENDPOINT --name NAME [--scenario FILE]
    factory validate SCENARIO [--set key.path=value ...]
    factory campaign FILE [--workers N] [--scheduler tcp://HOST:PORT] [--out DIR]
                          [--replications N] [--until T] [--only POINT:REP] [--bus local|zenoh]
    factory report RESULTS_DIR [--html FILE] [--csv DIR] [--quiet]
    factory urpp latency [--ports N] [--switching vct|saf] [--load START:STOP:STEP] [--json]
    factory urpp reliability SCENARIO [--missions N] [--mission T] [--workers N] [--json]

Exit codes: 0 success, 2 invalid input (one line ``error: FILE:LINE: field: message``),
1 unexpected failure, 130 interrupted.

The modules: :mod:`~factory.cli.app` (the parser and the exit codes),
:mod:`~factory.cli.arguments` (what the commands share), :mod:`~factory.cli.run`,
:mod:`~factory.cli.tables` (the terminal tables of a run), :mod:`~factory.cli.validate`,
:mod:`~factory.cli.report`, :mod:`~factory.cli.campaign`, :mod:`~factory.cli.urpp`,
:mod:`~factory.cli.live` (``watch``, ``inject``), :mod:`~factory.cli.agent` and
:mod:`~factory.cli.progress` (the one progress bar). A transport's options of
``factory run`` come from the transport itself
(:meth:`factory.network.transport.Transport.add_arguments`).
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``factory`` command (:func:`factory.cli.app.main`); returns the exit code.

    The commands are imported when it is called, not with the package: ``python -m
    factory.cli.campaign`` runs its module once.
    """
    from .app import main as app_main

    return app_main(argv)

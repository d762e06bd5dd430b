"""``factory run SCENARIO ...``: run a scenario and report its results.

The transport options (``--bus NAME`` and what each registered transport adds, such
as ``--zenoh-listen``) come from the transports themselves
(:meth:`~factory.network.transport.Transport.add_arguments`,
:meth:`~factory.network.transport.Transport.from_args`); this command has no code
of its own for any of them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import TYPE_CHECKING, Any

from ..sim.timeparse import format_duration
from .arguments import UsageError, duration_arg
from .progress import ProgressBar, add_progress_argument

if TYPE_CHECKING:
    from ..network.transport import Transport, TransportError

#: The help line of ``run`` (``factory --help`` lists it without building the options).
HELP = "run a scenario and report its results"

__all__ = ["HELP", "add_parser", "main", "transport_from_args"]


def add_parser(subparsers: Any) -> None:
    """Add ``run`` to the sub-commands of ``factory``, with every registered transport's options."""
    from ..network.transport import transports

    r = subparsers.add_parser("run", help=HELP)
    r.add_argument("scenario", metavar="SCENARIO", help="scenario file (.toml)")
    r.add_argument("--seed", type=int, default=None, help="root seed (default: the scenario's)")
    r.add_argument("--until", default=None, metavar="T", help="horizon: 90s, 5m, 2h, 1d or seconds")
    r.add_argument("--warmup", default=None, metavar="T", help="end of the warm-up (statistics reset)")
    r.add_argument("--out", default=None, metavar="DIR", help="write results into DIR")
    r.add_argument("--json", action="store_true", help="print the summary as JSON")
    r.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value, e.g. stations.m1.servers=2 (repeatable)",
    )
    r.add_argument(
        "--events",
        choices=("none", "summary", "full"),
        default=None,
        help="events kept in the results",
    )
    add_bus_argument(r)
    for cls in transports().values():
        cls.add_arguments(r)
    r.add_argument("--replay", metavar="JOURNAL", default=None, help="apply the faults of an injections.jsonl")
    r.add_argument(
        "--pace", type=float, default=None, metavar="X", help="hold the run to X simulated seconds per wall second"
    )
    add_progress_argument(r, "progress bar on stderr (auto: on a terminal, for runs over 2 s)")
    r.set_defaults(handler=main)


def add_bus_argument(parser: argparse.ArgumentParser) -> None:
    """``--bus NAME``: one of the registered transports (default ``local``)."""
    from ..network.transport import transports

    kinds = ", ".join(f"{name} ({cls.description})" for name, cls in transports().items())
    parser.add_argument(
        "--bus",
        choices=tuple(transports()),
        default="local",
        help=f"message bus of the controllers: {kinds}",
    )


def transport_from_args(args: argparse.Namespace) -> Transport:
    """The transport ``--bus`` names, with its options; the options of every other transport
    refused. Raises :class:`UsageError` (one line naming the flag)."""
    from ..network.transport import TransportError, transports

    chosen = transports()[args.bus]
    try:
        for cls in transports().values():
            if cls is not chosen:
                cls.refuse_args(args)
        return chosen.from_args(args)
    except TransportError as exc:
        raise UsageError(_message(chosen, exc)) from None


def _message(cls: type[Transport], exc: TransportError) -> str:
    if exc.option is None:
        return exc.message
    return f"{cls.flag(exc.option)}: {exc.message}"


def main(args: argparse.Namespace) -> int:
    """Run the scenario; print its tables (or ``--json``) and save ``--out``."""
    from ..api import run
    from ..faults.live import JournalError, LiveFaultOptions
    from ..network.transport import TransportError
    from ..scenario.loader import load
    from .tables import run_table

    until = duration_arg("--until", args.until)
    warmup = duration_arg("--warmup", args.warmup)
    if until is not None and until <= 0:
        raise UsageError(f"--until: got {args.until!r} (expected a duration > 0)")
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed: got {args.seed} (expected a whole number >= 0)")
    scn = load(args.scenario, args.overrides)
    horizon = until if until is not None else scn.meta.until
    start = warmup if warmup is not None else scn.meta.warmup
    if not start < horizon:
        raise UsageError(
            f"--warmup: {format_duration(start)} is not before until {format_duration(horizon)}"
            " (expected warmup < until)"
        )
    transport = transport_from_args(args)
    if args.pace is not None and not args.pace > 0:
        raise UsageError(f"--pace: got {args.pace} (expected simulated seconds per wall second > 0)")
    if args.replay is not None and not os.path.isfile(args.replay):
        raise UsageError(f"--replay: no such file {args.replay!r} (expected an injections.jsonl)")
    live = LiveFaultOptions(replay=args.replay, pace=args.pace)
    # agents build the scenario from its file and the overrides
    from_file = transport.agents() is not None

    def announce(model: Any) -> None:
        where = model.bus.listening_on() if model.bus is not None else None
        if where is not None:
            sys.stderr.write(f"{args.bus}: run {model.bus.run} listening on {where}\n")
            sys.stderr.flush()

    bar = ProgressBar.for_run(args.progress)
    try:
        res = run(
            args.scenario if from_file else scn,
            overrides=args.overrides if from_file else (),
            seed=args.seed,
            until=until,
            warmup=warmup,
            bus=transport,
            events=args.events,
            progress=bar.update if bar.enabled else None,
            on_model=announce,
            live=live,
        )
    except JournalError as exc:
        raise UsageError(f"--replay: {exc}") from None
    except TransportError as exc:  # what the transport cannot do with this scenario (agents)
        raise UsageError(_message(type(transport), exc)) from None
    except TimeoutError as exc:  # agents that never connected
        sys.stderr.write(f"error: {exc}\n")
        return 1
    finally:
        bar.close()
    with res:  # the temporary folder goes when the command is done, not at interpreter exit
        if args.out is not None:
            res.save(args.out)
        if args.json:
            doc = res.summary()
            doc["stations"] = json.loads(res.stations.reset_index().to_json(orient="records"))
            print(json.dumps(doc, indent=2))
        else:
            print(run_table(res))
            if args.out is not None:
                print(f"\nresults written to {args.out}")
    return 0

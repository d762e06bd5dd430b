"""The ``factory`` command.

::

    factory run SCENARIO [--seed N] [--until T] [--warmup T] [--out DIR] [--json]
                         [--set key.path=value ...] [--events none|summary|full]
                         [--bus local] [--progress auto|always|never]
    factory run ... --bus zenoh [--zenoh-listen ENDPOINT] [--zenoh-config FILE]
                    [--allow-inject] [--replay JOURNAL] [--pace X]
    factory watch --connect ENDPOINT [KEYEXPR] [--count N] [--timeout S]
    factory inject --connect ENDPOINT [--run RUN] FAULT
    factory run ... --bus zenoh --zenoh-listen ENDPOINT --agent NAME=CELL[,CELL...] [--agent-wait S]
    factory agent --connect ENDPOINT --name NAME [--scenario FILE]
    factory validate SCENARIO [--set key.path=value ...]
    factory campaign FILE [--workers N] [--scheduler tcp://HOST:PORT] [--out DIR]
                          [--replications N] [--until T] [--only POINT:REP]
    factory report RESULTS_DIR [--html FILE] [--csv DIR] [--quiet]
    factory urpp latency [--ports N] [--switching vct|saf] [--load START:STOP:STEP] [--json]

Exit codes: 0 success, 2 invalid input (one line ``error: FILE:LINE: field: message``),
1 unexpected failure, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import re
import sys
import time
from collections.abc import Sequence
from typing import Any, NoReturn, TextIO

from . import cli_urpp
from ._version import __version__
from .api import RunResult, run
from .campaign import command as campaign_command
from .cells.core.queues import ModelError
from .faults.live import JournalError
from .reports.kpis import message_summary
from .reports.report import ReportError, format_tables, load_report, report_tables, write_csv, write_html
from .scenario.errors import ScenarioError
from .scenario.loader import load
from .sim.timeparse import DurationError, format_duration, parse_duration

__all__ = ["main"]

log = logging.getLogger("factory")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


class _BadArgument(Exception):
    pass


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="factory", description="Discrete-event simulation of automated factories.")
    p.add_argument("--version", action="version", version=f"factory {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    r = sub.add_parser("run", help="run a scenario and report its results")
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
    r.add_argument(
        "--bus",
        choices=("local", "zenoh"),
        default="local",
        help="message bus of the controllers: local, or zenoh (the bytes over Eclipse Zenoh; same digest)",
    )
    r.add_argument(
        "--zenoh-listen",
        metavar="ENDPOINT",
        default=None,
        help="endpoint the zenoh hub listens on (default: a private unix socket), e.g. tcp/127.0.0.1:7447",
    )
    r.add_argument("--zenoh-config", metavar="FILE", default=None, help="a zenoh configuration file for the hub")
    r.add_argument("--allow-inject", action="store_true", help="apply faults published with `factory inject`")
    r.add_argument("--replay", metavar="JOURNAL", default=None, help="apply the faults of an injections.jsonl")
    r.add_argument(
        "--pace", type=float, default=None, metavar="X", help="hold the run to X simulated seconds per wall second"
    )
    r.add_argument(
        "--agent",
        dest="agents",
        action="append",
        default=[],
        metavar="NAME=CELL[,CELL...]",
        help="cell controllers run by the agent process NAME (`factory agent`; needs --bus zenoh and --zenoh-listen)",
    )
    r.add_argument(
        "--agent-wait", type=float, default=60.0, metavar="S", help="seconds to wait for the agents to connect"
    )
    r.add_argument(
        "--progress",
        choices=("auto", "always", "never"),
        default="auto",
        help="progress bar on stderr (auto: on a terminal, for runs over 2 s)",
    )

    v = sub.add_parser("validate", help="check a scenario file and exit")
    v.add_argument("scenario", metavar="SCENARIO")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    campaign_command.add_parser(sub)
    cli_urpp.add_parser(sub)

    w = sub.add_parser("watch", help="print the messages of a running zenoh simulation as JSON lines")
    w.add_argument("--connect", required=True, metavar="ENDPOINT", help="the simulation's zenoh endpoint")
    w.add_argument("keyexpr", nargs="?", default="factory/**", metavar="KEYEXPR", help="only messages on these keys")
    w.add_argument("--count", type=int, default=None, metavar="N", help="stop after N lines")
    w.add_argument("--timeout", type=float, default=None, metavar="S", help="stop after S seconds without a line")

    inj = sub.add_parser("inject", help="inject a fault into a running zenoh simulation (--allow-inject)")
    inj.add_argument("--connect", required=True, metavar="ENDPOINT", help="the simulation's zenoh endpoint")
    inj.add_argument("--run", default=None, metavar="RUN", help="the run's key (default: whichever run the hub serves)")
    inj.add_argument(
        "fault",
        metavar="FAULT",
        help='a fault as JSON, e.g. \'{"kind": "station-breakdown", "target": "cells/R01", "duration": "10m"}\'',
    )

    ag = sub.add_parser("agent", help="run cell controllers of a zenoh simulation in this process")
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

    rep = sub.add_parser("report", help="tables, CSV files and an HTML page of a run or campaign folder")
    rep.add_argument("results_dir", metavar="RESULTS_DIR", help="a run folder (summary.json) or a campaign folder")
    rep.add_argument("--html", metavar="FILE", help="write a self-contained HTML report to FILE")
    rep.add_argument("--csv", metavar="DIR", help="write every table to DIR/<table>.csv")
    rep.add_argument("--quiet", action="store_true", help="do not print the tables")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``factory`` command; returns the exit code."""
    args = _parser().parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "validate":
            return _validate(args)
        if args.command == "report":
            return _report(args)
        if args.command == "campaign":
            return campaign_command.main(args)
        if args.command == "urpp":
            return cli_urpp.main(args)
        if args.command == "watch":
            return _watch(args)
        if args.command == "inject":
            return _inject(args)
        if args.command == "agent":
            return _agent(args)
    except (ScenarioError, _BadArgument, ReportError, cli_urpp.UsageError) as exc:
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
    return 2  # pragma: no cover


def _duration_arg(flag: str, value: str | None) -> float | None:
    if value is None:
        return None
    try:
        s = parse_duration(value)
    except DurationError as exc:
        raise _BadArgument(f"{flag}: {exc}") from None
    if s < 0:
        raise _BadArgument(f"{flag}: got {value!r} (expected a duration >= 0)")
    return s


def _watch(args: argparse.Namespace) -> int:
    from .network.zenoh_tools import watch

    try:
        stats = watch(args.connect, args.keyexpr, sys.stdout, count=args.count, timeout_s=args.timeout)
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # zenoh.ZError: no simulation at that endpoint
        raise _BadArgument(f"--connect: cannot connect to {args.connect} ({_first_line(exc)})") from None
    if stats.missed:
        sys.stderr.write(f"watch: {stats.missed} lines missed (the watcher was slower than the run)\n")
    return 0


def _inject(args: argparse.Namespace) -> int:
    from .network.zenoh_tools import inject

    try:
        fault = json.loads(args.fault)
    except json.JSONDecodeError as exc:
        raise _BadArgument(f"FAULT: not JSON ({exc.msg} at column {exc.colno})") from None
    if not isinstance(fault, dict):
        raise _BadArgument("FAULT: expected a JSON object with kind, target and duration")
    try:
        inject(args.connect, fault, args.run)
    except Exception as exc:  # zenoh.ZError: no simulation at that endpoint
        raise _BadArgument(f"--connect: cannot connect to {args.connect} ({_first_line(exc)})") from None
    return 0


def _agent(args: argparse.Namespace) -> int:
    from .agents import serve

    if not re.match(r"^[A-Za-z0-9_-]+$", args.name):
        raise _BadArgument(f"--name: {args.name!r} (use letters, digits, _ and - only)")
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
            raise _BadArgument(f"--connect: cannot connect to {args.connect} ({_first_line(exc)})") from None
        raise


def _agents_arg(values: list[str]) -> dict[str, list[str]]:
    agents: dict[str, list[str]] = {}
    for value in values:
        name, sep, cells = value.partition("=")
        names = [c.strip() for c in cells.split(",") if c.strip()]
        if not sep or not name or not names:
            raise _BadArgument(f"--agent: got {value!r} (expected NAME=CELL[,CELL...])")
        if name in agents:
            raise _BadArgument(f"--agent: agent {name!r} is given twice")
        agents[name] = names
    return agents


def _first_line(exc: BaseException) -> str:
    text = str(exc).split(" at /")[0].strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _report(args: argparse.Namespace) -> int:
    report = load_report(args.results_dir)
    tables = report_tables(report)
    if not args.quiet:
        sys.stdout.write(format_tables(tables))
    for note in report.notes:
        sys.stderr.write(f"note: {note}\n")
    if args.csv:
        write_csv(tables, args.csv)
        sys.stdout.write(f"tables written to {args.csv}\n")
    if args.html:
        write_html(report, args.html)
        sys.stdout.write(f"report written to {args.html}\n")
    return 0


def _validate(args: argparse.Namespace) -> int:
    scn = load(args.scenario, args.overrides)
    kinds: dict[str, int] = {}
    for _, _, cfg in scn.nodes():
        k = cfg.kind
        kinds[k] = kinds.get(k, 0) + 1
    parts = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    print(f"ok: {args.scenario}: {scn.name} ({parts}; until {format_duration(scn.meta.until)})")
    return 0


def _run(args: argparse.Namespace) -> int:
    until = _duration_arg("--until", args.until)
    warmup = _duration_arg("--warmup", args.warmup)
    if until is not None and until <= 0:
        raise _BadArgument(f"--until: got {args.until!r} (expected a duration > 0)")
    if args.seed is not None and args.seed < 0:
        raise _BadArgument(f"--seed: got {args.seed} (expected a whole number >= 0)")
    scn = load(args.scenario, args.overrides)
    horizon = until if until is not None else scn.meta.until
    start = warmup if warmup is not None else scn.meta.warmup
    if not start < horizon:
        raise _BadArgument(
            f"--warmup: {format_duration(start)} is not before until {format_duration(horizon)}"
            " (expected warmup < until)"
        )
    zenoh_options = None
    if args.bus == "zenoh":
        from .network.zenoh_bus import ZenohOptions

        zenoh_options = ZenohOptions(
            listen=args.zenoh_listen, config_file=args.zenoh_config, allow_inject=args.allow_inject
        )
        if args.zenoh_listen is not None and not re.match(r"^[A-Za-z0-9_-]+/\S+$", args.zenoh_listen):
            raise _BadArgument(
                f"--zenoh-listen: {args.zenoh_listen!r} is not a zenoh endpoint (expected <protocol>/<address>,"
                " e.g. tcp/127.0.0.1:7447 or unixsock-stream//tmp/f.sock)"
            )
    elif args.zenoh_listen or args.zenoh_config or args.allow_inject:
        raise _BadArgument("--zenoh-listen, --zenoh-config and --allow-inject need --bus zenoh")
    if args.pace is not None and not args.pace > 0:
        raise _BadArgument(f"--pace: got {args.pace} (expected simulated seconds per wall second > 0)")
    agents = _agents_arg(args.agents)
    if agents and (args.bus != "zenoh" or not args.zenoh_listen):
        raise _BadArgument("--agent needs --bus zenoh and --zenoh-listen ENDPOINT (the agents connect there)")
    if agents:
        from .agents import check_agent_faults, check_agents, window_of

        try:
            checked = check_agents(scn, agents)
        except ValueError as exc:
            raise _BadArgument(f"--agent: {exc}") from None
        if window_of(scn, checked) > 0:
            try:
                check_agent_faults(scn.faults, checked, f"{scn.path}: faults")
            except ValueError as exc:
                raise _BadArgument(str(exc)) from None
    if args.replay is not None and not os.path.isfile(args.replay):
        raise _BadArgument(f"--replay: no such file {args.replay!r} (expected an injections.jsonl)")

    def announce(model: Any) -> None:
        endpoint = getattr(model.bus, "endpoint", None)
        if endpoint is not None:
            sys.stderr.write(f"zenoh: run {model.bus.run} listening on {endpoint}\n")
            sys.stderr.flush()

    bar = _Progress(sys.stderr, args.progress)
    try:
        res = run(
            args.scenario if agents else scn,  # agents build from the file and the overrides
            overrides=args.overrides if agents else (),
            seed=args.seed,
            until=until,
            warmup=warmup,
            bus=args.bus,
            events=args.events,
            progress=bar.update if bar.enabled else None,
            zenoh=zenoh_options,
            on_model=announce,
            allow_inject=args.allow_inject,
            replay=args.replay,
            pace=args.pace,
            agents=agents or None,
            agent_connect_s=args.agent_wait,
        )
    except JournalError as exc:
        raise _BadArgument(f"--replay: {exc}") from None
    except TimeoutError as exc:  # agents that never connected
        sys.stderr.write(f"error: {exc}\n")
        return 1
    finally:
        bar.close()
    if args.out is not None:
        res.save(args.out)
    if args.json:
        doc = res.summary()
        doc["stations"] = json.loads(res.stations.reset_index().to_json(orient="records"))
        print(json.dumps(doc, indent=2))
    else:
        print(_table(res))
        if args.out is not None:
            print(f"\nresults written to {args.out}")
    return 0


class _Progress:
    """A one-line progress bar with rate and ETA, shown after 2 s of wall time."""

    def __init__(self, stream: TextIO, mode: str) -> None:
        self.stream = stream
        isatty = getattr(stream, "isatty", lambda: False)()
        self.enabled = mode == "always" or (mode == "auto" and isatty and os.environ.get("TERM") != "dumb")
        self.delay = 0.0 if mode == "always" else 2.0
        self.t0 = time.perf_counter()
        self.shown = False
        self.last = -math.inf

    def update(self, now: float, until: float) -> None:
        wall = time.perf_counter()
        elapsed = wall - self.t0
        if now < until and (elapsed < self.delay or wall - self.last < 0.25):
            return
        self.last = wall
        frac = min(1.0, now / until) if until > 0 else 1.0
        width = 30
        filled = round(frac * width)
        rate = now / elapsed if elapsed > 0 else math.inf
        eta = (until - now) / rate if rate > 0 and math.isfinite(rate) else 0.0
        line = (
            f"\r[{'#' * filled}{'-' * (width - filled)}] {frac * 100:5.1f}%  "
            f"{format_duration(now)}/{format_duration(until)} simulated  "
            f"{rate / 3600:.3g} sim-h/s  {elapsed:.1f} s elapsed  ETA {eta:.1f} s"
        )
        self.stream.write(line)
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


def _fmt(v: Any, spec: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, int):
        return str(v)
    return format(v, spec)


def _table(res: RunResult) -> str:
    k = res.kpis
    lines = [
        f"scenario {res.scenario}  seed {res.seed}  until {format_duration(res.until_s)}"
        f"  warm-up {format_duration(res.warmup_s)}",
        f"digest {res.digest()}",
        f"{res.events_processed} kernel events in {res.wall_s:.2f} s wall",
        "",
        f"  throughput      {_fmt(k['throughput_per_hour'], '.4g')} parts/h",
        f"  parts in / out  {k['parts_in']} / {k['parts_out']}"
        f"  (scrapped {k['parts_scrapped']}, consumed {k['parts_consumed']}, lost {k['parts_lost']})",
        f"  WIP             mean {_fmt(k['wip_mean'], '.4g')}  (start {k['wip_start']}, end {k['wip_end']})",
        f"  lead time       mean {_fmt(k['lead_time_mean_s'], '.4g')} s  p95 {_fmt(k['lead_time_p95_s'], '.4g')} s",
        *_order_lines(res),
        "",
        *_message_lines(res),
        *_computer_lines(res),
    ]
    cols = [
        ("station", 14, None),
        ("kind", 11, None),
        ("servers", 7, None),
        ("util", 6, "utilization"),
        ("starved", 7, "starved_share"),
        ("blocked", 7, "blocked_share"),
        ("down", 6, "down_share"),
        ("wait_s", 9, "mean_wait_s"),
        ("queue", 7, "mean_queue_len"),
        ("out", 8, "parts_out"),
    ]
    header = " ".join(name.rjust(w) if i > 1 else name.ljust(w) for i, (name, w, _) in enumerate(cols))
    lines.append(header)
    lines.append("-" * len(header))
    for name, row in res.stations.iterrows():
        cells = [
            str(name)[:14].ljust(14),
            str(row["kind"])[:11].ljust(11),
            _fmt(int(row["servers"])).rjust(7),
        ]
        for label, w, col in cols[3:]:
            assert col is not None
            v = row[col]
            if label in ("util", "starved", "blocked", "down"):
                cells.append(("-" if v != v else f"{v * 100:.1f}%").rjust(w))
            elif label == "out":
                cells.append(str(int(v)).rjust(w))
            else:
                cells.append(_fmt(v, ".4g").rjust(w))
        lines.append(" ".join(cells))
    return "\n".join(lines)


def _minutes(v: Any) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v / 60:.1f} min"


def _order_lines(res: RunResult) -> list[str]:
    """Orders, capacity and quality, when the scenario has them."""
    k = res.kpis
    lines: list[str] = []
    if "line_capacity_per_hour" in k:
        unit = next((key[: -len("s_per_hour")] for key in k if key.endswith("s_per_hour")), "unit")
        lines.append(
            f"  {unit + 's/h':<15} {_fmt(k['throughput_per_hour'], '.4g')}"
            f"  (capacity {_fmt(k['line_capacity_per_hour'], '.4g')}/h, bottleneck {k['bottleneck']})"
        )
    if "orders_placed" in k:
        lines += [
            f"  orders          placed {k['orders_placed']}  shipped {k['orders_shipped']}  open {k['orders_open']}",
            f"  order-to-ship   p50 {_minutes(k['order_to_ship_p50_s'])}  p95 {_minutes(k['order_to_ship_p95_s'])}"
            f"  max {_minutes(k['order_to_ship_max_s'])}",
            f"  late orders     {k['orders_late']}  (shipped late {k['orders_shipped_late']},"
            f" open past due {k['orders_open_late']})",
        ]
        ts = res.timeseries
        book = ts[(ts["entity"] == "orders") & (ts["metric"] == "open")] if len(ts) else ts
        if len(book) >= 2:
            first, last = book.iloc[0], book.iloc[-1]
            lines.append(
                f"  order backlog   {int(first['value'])} open at {format_duration(first['time_s'])}"
                f" -> {int(last['value'])} at {format_duration(last['time_s'])}"
            )
    if k.get("opportunities_shipped"):
        out = (
            f"DPMO {_fmt(k['dpmo'], '.3g')}, sigma {_fmt(k['sigma_level'], '.2f')}"
            if k["defects_shipped"]
            else f"no defect shipped (DPMO < {_fmt(k['dpmo_upper95'], '.3g')}, sigma > "
            f"{_fmt(k['sigma_level_lower95'], '.2f')}, 95 %)"
        )
        lines.append(f"  quality         outgoing {out}")
        lines.append(
            f"                  first pass DPMO {_fmt(k['dpmo_first_pass'], '.3g')},"
            f" sigma {_fmt(k['sigma_level_first_pass'], '.2f')} (1.5 sigma shift)"
        )
    return lines


def _message_lines(res: RunResult) -> list[str]:
    """Message counts and latency per type."""
    if res.messages.empty:
        return []
    table = message_summary(res.messages, res.warmup_s, res.until_s)
    header = f"{'message type':<22} {'sent':>7} {'delivered':>9} {'dropped':>7} {'mean ms':>8} {'p95 ms':>8}"
    lines = [header, "-" * len(header)]
    for mtype, row in table.iterrows():
        lines.append(
            f"{str(mtype)[:22]:<22} {int(row['sent']):>7} {int(row['delivered']):>9} {int(row['dropped']):>7}"
            f" {_fmt(row['latency_mean_s'] * 1e3, '.3g'):>8} {_fmt(row['latency_p95_s'] * 1e3, '.3g'):>8}"
        )
    return [*lines, ""]


def _computer_lines(res: RunResult) -> list[str]:
    """The control system: computers per kind, and the ones that crashed or gave up on messages."""
    comp = res.computers
    if comp.empty:
        return []
    kinds = comp["kind"].value_counts().sort_index()
    lines = [f"control system: {len(comp)} computers (" + ", ".join(f"{n} {k}" for k, n in kinds.items()) + ")"]
    troubled = comp[(comp["crashes"] > 0) | (comp["given_up"] > 0)]
    for _, row in troubled.iterrows():
        lines.append(
            f"  {row['computer']:<14} crashes {int(row['crashes'])}  down {format_duration(float(row['down_s']))}"
            f"  retries {int(row['retries'])}  gave up {int(row['given_up'])}"
        )
    return [*lines, ""]


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

"""The ``factory campaign`` command.

::

    factory campaign FILE [--workers N] [--scheduler tcp://HOST:PORT] [--out DIR]
                          [--replications N] [--until T] [--only POINT:REP]
                          [--bus local|zenoh] [--progress auto|always|never]

Runs the campaign, prints a summary per design point (mean ± 95 % half width over
the replications of throughput_per_hour, parts_out, down_minutes and mission)
and the paired differences against the baseline point, and with ``--out`` keeps
the results in DIR (resumable; ``DIR/summary.csv`` holds the summary).

Exit codes: 0 success (also when some replications failed: see their rows),
2 invalid input (one line ``error: FILE:LINE: field: message``), 1 unexpected
failure, 130 interrupted (the finished replications are kept in DIR).

``--bus`` names the transport of every replication's messages, with its default options
(see :func:`factory.campaign.run_campaign` for which a campaign may use).

``python -m factory.cli.campaign FILE ...`` runs it without the ``factory`` front end.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .arguments import Parser
from .progress import ProgressBar, add_progress_argument
from .run import add_bus_argument

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["HELP", "SUMMARY_METRICS", "add_arguments", "add_parser", "main", "summary_table"]

log = logging.getLogger(__name__)

#: The help line of ``campaign`` (``factory --help`` lists it without building the options).
HELP = "run replications of design points (local pool or Dask)"

#: KPIs summarised per design point (those present in the results).
SUMMARY_METRICS = ("throughput_per_hour", "parts_out", "down_minutes", "mission", "roi_percent", "payback_years")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``factory campaign`` to ``p``."""
    p.add_argument("campaign", metavar="FILE", help="campaign file (.toml)")
    p.add_argument("--workers", type=int, default=1, metavar="N", help="local worker processes (default 1: serial)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler, e.g. tcp://HOST:PORT")
    p.add_argument("--out", default=None, metavar="DIR", help="result folder (re-run into it to resume)")
    p.add_argument("--replications", type=int, default=None, metavar="N", help="replications per design point")
    p.add_argument("--until", default=None, metavar="T", help="horizon: 90s, 5m, 2h, 1d or seconds")
    p.add_argument("--only", default=None, metavar="POINT:REP", help="run one pair (POINT by name or index)")
    add_bus_argument(p)
    add_progress_argument(p, "progress bar on stderr (auto: on a terminal, for campaigns over 2 s)")


def add_parser(subparsers: Any) -> None:
    """Register ``campaign`` on the sub-commands of the ``factory`` parser."""
    p = subparsers.add_parser("campaign", help=HELP)
    add_arguments(p)
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Run ``factory campaign`` with parsed ``args``; returns the exit code."""
    from ..campaign.runner import run_campaign
    from ..campaign.store import ResultStore
    from ..scenario.errors import ScenarioError

    bar = ProgressBar.for_campaign(args.progress)
    try:
        try:
            df = run_campaign(
                args.campaign,
                workers=args.workers,
                scheduler=args.scheduler,
                out=args.out,
                replications=args.replications,
                until=args.until,
                only=args.only,
                bus=args.bus,
                progress=bar.update,
            )
        finally:
            bar.close()
        summary, paired = summary_table(df, str(df.attrs.get("baseline", "")))
        if args.out is not None:
            ResultStore(Path(args.out), {}).write_summary(summary)
        print(_render(df, summary, paired, str(df.attrs.get("campaign", "")), args.out))
        return 0
    except ScenarioError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        kept = f"{int(bar.done)} replications kept in {args.out} (run again to resume)" if args.out else "nothing kept"
        sys.stderr.write(f"\ninterrupted: {kept}\n")
        return 130
    except Exception as exc:  # pragma: no cover - reported, not expected
        log.debug("unexpected failure", exc_info=True)
        sys.stderr.write(f"error: unexpected {type(exc).__name__}: {exc} (run with -vv for details)\n")
        return 1


# -- summary -------------------------------------------------------------------
def summary_table(df: pd.DataFrame, baseline: str, confidence: float = 0.95) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per design point, mean ± half width of :data:`SUMMARY_METRICS` over the ok
    replications (tidy: point_index, point, metric, mean, half_width, low, high, n, std),
    and the paired differences ``point - baseline`` (same metrics)."""
    import pandas as pd

    from ..reports.statistics import paired_comparison, summarize

    metrics = [m for m in SUMMARY_METRICS if m in df.columns]
    ok = df[df["status"] == "ok"].copy()
    if "mission" in ok:
        ok["mission"] = ok["mission"].astype("Float64").astype(float)
    metrics = [m for m in metrics if m != "mission" or ok["mission"].notna().any()]
    summary = summarize(ok, ["point_index", "point"], metrics, confidence)
    paired = pd.DataFrame()
    if ok["point"].nunique() > 1 and baseline in set(ok["point"]):
        paired = paired_comparison(ok, baseline=baseline, metrics=metrics, confidence=confidence)
    return summary, paired


def _cell(mean: float, hw: float) -> str:
    if mean != mean:
        return "-"
    if hw != hw:
        return f"{mean:.4g}"
    return f"{mean:.4g} ± {hw:.2g}"


def _render(df: pd.DataFrame, summary: pd.DataFrame, paired: pd.DataFrame, name: str, out: str | None) -> str:
    points = df.drop_duplicates("point_index")[["point_index", "point"]]
    ok = int((df["status"] == "ok").sum())
    failed = len(df) - ok
    lines = [
        f"campaign {name}: {len(points)} design points, {len(df)} replications ({ok} ok, {failed} failed)",
        "",
    ]
    metrics = list(dict.fromkeys(summary["metric"])) if len(summary) else []
    width = max([len("point"), *(len(str(p)) for p in points["point"])])
    cols = [f"{'point':<{width}}", f"{'n':>4}", *(f"{m:>22}" for m in metrics)]
    lines += ["  ".join(cols), "-" * len("  ".join(cols))]
    for _, p in points.iterrows():
        sub = summary[summary["point_index"] == p["point_index"]] if len(summary) else summary
        n = int((df[df["point_index"] == p["point_index"]]["status"] == "ok").sum())
        cells = [f"{p['point']:<{width}}", f"{n:>4}"]
        for m in metrics:
            r = sub[sub["metric"] == m]
            cells.append(f"{(_cell(float(r['mean'].iloc[0]), float(r['half_width'].iloc[0])) if len(r) else '-'):>22}")
        lines.append("  ".join(cells))
    if len(paired):
        base = str(paired["baseline"].iloc[0])
        lines += ["", f"paired differences against {base} (mean ± 95 % half width; * excludes 0)"]
        for _, r in paired.iterrows():
            star = " *" if bool(r["significant"]) else ""
            diff = _cell(float(r["mean_diff"]), float(r["half_width"]))
            lines.append(f"  {r['point']!s:<{width}}  {r['metric']!s:<20} {diff}{star}")
    for _, r in df[df["status"] != "ok"].head(5).iterrows():
        lines.append(f"failed: {r['point']}:{r['replication']}: {r['error']}")
    if failed > 5:
        lines.append(f"failed: ... and {failed - 5} more")
    if out is not None:
        lines += ["", f"results in {out} (summary.csv, replications/)"]
    return "\n".join(lines)


def _standalone(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog="factory campaign", description="Run a campaign of replications.")
    p.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    add_arguments(p)
    args = p.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    return main(args)


if __name__ == "__main__":
    raise SystemExit(_standalone())

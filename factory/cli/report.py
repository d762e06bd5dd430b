"""``factory report RESULTS_DIR [--html FILE] [--csv DIR] [--quiet]``: the tables, CSV files
and HTML page of a run or campaign folder (:mod:`factory.reports.report`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

__all__ = ["add_parser", "main"]


def add_parser(subparsers: Any) -> None:
    """Add ``report`` to the sub-commands of ``factory``."""
    rep = subparsers.add_parser("report", help="tables, CSV files and an HTML page of a run or campaign folder")
    rep.add_argument("results_dir", metavar="RESULTS_DIR", help="a run folder (summary.json) or a campaign folder")
    rep.add_argument("--html", metavar="FILE", help="write a self-contained HTML report to FILE")
    rep.add_argument("--csv", metavar="DIR", help="write every table to DIR/<table>.csv")
    rep.add_argument("--quiet", action="store_true", help="do not print the tables")
    rep.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Print (and write) the report of ``args.results_dir``."""
    from ..reports.report import format_tables, load_report, report_tables, write_csv, write_html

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

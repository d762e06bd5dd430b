"""Reports of a results folder: tables for the terminal, CSV files and an HTML page.

:func:`load_report` reads a results folder and computes everything the report shows:

* a **run folder** (one with ``summary.json``, written by ``RunResult.save`` or
  ``factory run --out``, see docs/results.md) gives a :class:`RunReport`: line KPIs,
  station state shares, throughput over time, lead times, state intervals,
  bottleneck shares, availability (MTBF/MTTR) and OEE;
* a **campaign folder** (one with ``campaign.json`` and ``replications/*.parquet``)
  gives a :class:`CampaignReport`: KPI means with confidence intervals per design
  point, paired differences against the baseline, the throughput lost to each fault
  set, mission reliability with exact (Clopper–Pearson) intervals and ROI.

:func:`report_tables` turns a report into named tables, :func:`format_tables` into
terminal text, :func:`write_csv` into CSV files and :func:`write_html` into one
self-contained HTML file (:mod:`factory.reports.html`). Every file is written to a
temporary file beside the target and renamed into place.

The parts of the report: reading a folder's files (:mod:`~factory.reports.folder`),
the report of a run (:mod:`~factory.reports.run_report`) and of a campaign
(:mod:`~factory.reports.campaign_report`), the tables as text and CSV
(:mod:`~factory.reports.tables`) and the HTML page (:mod:`~factory.reports.html`);
this module holds the entry points and re-exports their public names.

Times are in seconds, rates per hour, shares are fractions (0..1) unless a column
name says otherwise (``_percent``, ``_minutes``, ``_years``).

The command is ``factory report RESULTS_DIR [--html F] [--csv DIR]`` (:mod:`factory.cli`).
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from .campaign import FAULT_FREE_NAMES, clopper_pearson
from .campaign_report import CAMPAIGN_META_COLUMNS, ECONOMICS_COLUMNS, KPI_COLUMNS, CampaignReport, load_campaign_folder
from .folder import ReportError
from .run_report import RunReport, load_run_folder
from .tables import (
    MAX_TEXT_ROWS,
    STATE_COLUMNS,
    STATES,
    format_tables,
    is_share,
    label,
    unit_of,
    write_atomic,
    write_csv,
)

__all__ = [
    "CAMPAIGN_META_COLUMNS",
    "ECONOMICS_COLUMNS",
    "FAULT_FREE_NAMES",
    "KPI_COLUMNS",
    "MAX_TEXT_ROWS",
    "STATES",
    "STATE_COLUMNS",
    "CampaignReport",
    "ReportError",
    "RunReport",
    "clopper_pearson",
    "format_tables",
    "is_share",
    "label",
    "load_report",
    "report_tables",
    "unit_of",
    "write_csv",
    "write_html",
]


def load_report(results_dir: str | os.PathLike[str], confidence: float = 0.95) -> RunReport | CampaignReport:
    """Read a run folder (with summary.json) or a campaign folder (with campaign.json).

    Raises:
        ReportError: the folder is missing, holds neither, or a file is missing or garbled
            (the message is one line naming the folder or file).
    """
    folder = Path(results_dir)
    if not folder.exists():
        raise ReportError(f"{folder}: no such folder")
    if not folder.is_dir():
        raise ReportError(f"{folder}: not a folder")
    if (folder / "campaign.json").exists():
        return load_campaign_folder(folder, confidence)
    if (folder / "summary.json").exists():
        return load_run_folder(folder)
    raise ReportError(f"{folder}: not a results folder (no summary.json of a run, no campaign.json of a campaign)")


def report_tables(report: RunReport | CampaignReport) -> dict[str, pd.DataFrame]:
    """The report's tables by name, each with plain columns (no index); units as in :func:`unit_of`."""
    if isinstance(report, RunReport):
        line = report.line.reset_index()
        keep = [c for c in ("time_s", "interval_s", "throughput_per_hour", "wip_mean", "parts_out") if c in line]
        return {
            "kpis": report.kpis.copy(),
            "station_states": report.states.reset_index(),
            "availability": report.availability.reset_index(),
            "oee": report.oee.reset_index(),
            "bottleneck": report.bottleneck.reset_index(),
            "throughput": line[keep],
            "warmup": report.warmup.copy(),
        }
    points = []
    for p in report.manifest.get("points") or []:
        if isinstance(p, dict):
            points.append(
                {
                    "point": p.get("name"),
                    "index": p.get("index"),
                    "fault_set": p.get("fault_set"),
                    **(p.get("factors") or {}),
                }
            )
    tables = {
        "points": pd.DataFrame(points).merge(report.status, on="point", how="left") if points else report.status.copy(),
        "kpi_means": report.kpi_means.copy(),
        "paired_differences": report.paired.copy(),
        "fault_loss": report.fault_loss.copy(),
        "fault_costs": report.fault_costs.copy(),
        "fault_detection": report.detection.copy(),
        "mission": report.mission.copy(),
    }
    if not report.roi.empty:
        tables["roi"] = report.roi.copy()
    return tables


def write_html(report: RunReport | CampaignReport, path: str | os.PathLike[str]) -> Path:
    """Write the report as one self-contained HTML file (atomically); return its path."""
    from .html import campaign_report_html, run_report_html

    text = run_report_html(report) if isinstance(report, RunReport) else campaign_report_html(report)
    target = Path(path)

    def write(p: Path) -> None:
        p.write_text(text, encoding="utf-8")

    write_atomic(target, write)
    return target

"""One self-contained HTML page of a run or a campaign report: its sections.

The page needs nothing but itself: no external URL, no script, plots as inline SVG
drawn by matplotlib (the object-oriented ``matplotlib.figure.Figure``, so neither
pyplot's global state nor the interactive backend is touched; ``matplotlib.use("Agg")``
before or after is harmless), a small inline style sheet. Every plot is a
``<figure class="plot" id="...">`` with a caption; every table has the units in its
headers (shares in percent). The SVG output is deterministic (the ids inside each
SVG are salted with the figure id, no date), so the same results give the same page.

Run report figures: ``throughput``, ``lead-time``, ``station-states``, ``state-timeline``,
``bottleneck``, ``oee-waterfall`` (:data:`RUN_FIGURES`). Campaign
report figures: ``kpi-means``, ``paired-differences``, ``fault-loss``, ``mission``,
``roi`` (:data:`CAMPAIGN_FIGURES`). A figure whose data is absent (no events kept,
no fault-free point, ...) is left out and a note says why.

This module puts the sections together; the layout (page, tables, figures, SVG) is
:mod:`~factory.reports.html_page`, the plots :mod:`~factory.reports.html_plots`.

>>> "throughput" in RUN_FIGURES and "mission" in CAMPAIGN_FIGURES
True
>>> escape_text("<a & b>")
'&lt;a &amp; b&gt;'
"""

from __future__ import annotations

import math

import pandas as pd

from .campaign_report import CampaignReport
from .html_page import escape_text, meta_html, notes_html, page_html, safe_plot, svg_of, table_html
from .html_plots import (
    MAX_TIMELINE_INTERVALS,
    MAX_TIMELINE_SERVERS,
    MAX_TIMELINE_STATIONS,
    STATE_COLOURS,
    plot_bottleneck,
    plot_ci_panels,
    plot_fault_loss,
    plot_lead_time,
    plot_mission,
    plot_station_states,
    plot_throughput,
    plot_timeline,
    plot_waterfall,
)
from .report import report_tables
from .run_report import RunReport

__all__ = [
    "CAMPAIGN_FIGURES",
    "MAX_TIMELINE_INTERVALS",
    "MAX_TIMELINE_SERVERS",
    "MAX_TIMELINE_STATIONS",
    "RUN_FIGURES",
    "STATE_COLOURS",
    "campaign_report_html",
    "escape_text",
    "run_report_html",
    "svg_of",
]

#: Figure ids of the run report, in page order.
RUN_FIGURES = ("throughput", "lead-time", "station-states", "state-timeline", "bottleneck", "oee-waterfall")
#: Figure ids of the campaign report, in page order.
CAMPAIGN_FIGURES = ("kpi-means", "paired-differences", "fault-loss", "mission", "roi")


def run_report_html(data: RunReport) -> str:
    """The HTML page of a run report (one self-contained document)."""
    tables = report_tables(data)
    s = data.summary
    kpis = s.get("kpis") or {}
    notes: list[str] = []
    has_iv = not data.intervals.empty
    has_shares = not data.bottleneck.empty and float(data.bottleneck["total_share"].astype(float).max()) > 0

    overview = meta_html(
        [
            ("scenario", s.get("scenario")),
            ("scenario file", s.get("scenario_path")),
            ("seed", s.get("seed")),
            ("horizon", f"{data.until_s:g} s ({data.until_s / 3600:.4g} h)"),
            ("warm-up", f"{data.warmup_s:g} s ({data.warmup_s / 3600:.4g} h)"),
            ("throughput", f"{float(kpis.get('throughput_per_hour') or math.nan):.4g} parts/h"),
            ("bottleneck (capacity)", kpis.get("bottleneck")),
            ("line OEE", f"{100 * float(data.line_oee.get('oee', math.nan)):.1f} % ({data.waterfall_station})"),
            ("events kept", s.get("events_kept")),
            ("digest", s.get("digest")),
            ("results folder", str(data.path)),
        ]
    )
    sections: list[tuple[str, str, str]] = [("overview", "Overview", overview + notes_html(data.notes))]
    sections.append(("kpis", "Line KPIs", table_html(tables["kpis"], "table-kpis")))
    flow = safe_plot(lambda: plot_throughput(data), "throughput", notes)
    if not data.lead_times.empty:
        flow += safe_plot(lambda: plot_lead_time(data), "lead-time", notes)
    if not data.warmup.empty:
        flow += (
            "<p>Warm-up suggested by MSER-5 (White 1997) on the line series from t = 0, next to the "
            "warm-up used; <i>at_limit</i> means the run is too short to trust it.</p>"
            + table_html(tables["warmup"], "table-warmup")
        )
    sections.append(("flow", "Throughput and lead time", flow))
    states = ""
    if not data.states.empty:
        states += safe_plot(lambda: plot_station_states(data), "station-states", notes)
    if has_iv:
        states += safe_plot(lambda: plot_timeline(data), "state-timeline", notes)
    states += table_html(tables["station_states"], "table-station-states")
    sections.append(("states", "Station states", states))
    neck = safe_plot(lambda: plot_bottleneck(data), "bottleneck", notes) if has_shares else ""
    neck += table_html(tables["bottleneck"], "table-bottleneck")
    sections.append(("bottleneck-section", "Bottleneck", neck))
    sections.append(
        ("availability", "Availability, MTBF and MTTR", table_html(tables["availability"], "table-availability"))
    )
    oee = safe_plot(lambda: plot_waterfall(data), "oee-waterfall", notes) if not data.waterfall.empty else ""
    oee += table_html(tables["oee"], "table-oee")
    sections.append(("oee", "OEE and the six big losses", oee))
    if notes:
        sections[0] = (sections[0][0], sections[0][1], sections[0][2] + notes_html(notes))
    version = (s.get("provenance") or {}).get("versions", {}).get("factory", "")
    return page_html(
        f"Run report: {data.name}",
        f"seed {s.get('seed')}, {data.until_s / 3600:.4g} h, warm-up {data.warmup_s / 3600:.4g} h — {data.path}",
        sections,
        f"factory {version} — results schema {s.get('results_schema')} — shares in % of server or planned time",
    )


def campaign_report_html(data: CampaignReport) -> str:
    """The HTML page of a campaign report (one self-contained document)."""
    tables = report_tables(data)
    m = data.manifest
    notes: list[str] = []
    points = data.points
    conf = f"{data.confidence:.0%}"
    reps = data.replications
    overview = meta_html(
        [
            ("campaign", data.name),
            ("campaign sha256", m.get("campaign_sha256")),
            ("design points", len(points)),
            ("replications per point", m.get("replications")),
            (
                "replications found",
                f"{len(reps)} ({int(data.status['ok'].sum())} ok, {int(data.status['failed'].sum())} failed)",
            ),
            ("baseline", data.baseline),
            ("factors", ", ".join(data.factors)),
            ("campaign folder", str(data.path)),
        ]
    )
    sections: list[tuple[str, str, str]] = [
        ("overview", "Overview", overview + notes_html(data.notes) + table_html(tables["points"], "table-points"))
    ]
    means = safe_plot(
        lambda: plot_ci_panels(
            "kpi-means",
            data.kpi_means,
            data.metrics,
            points,
            "mean",
            lambda r: str(r.name) == data.baseline,
            False,
            f"KPI means per design point with {conf} confidence intervals (Student t over replications); "
            f"the baseline <b>{escape_text(data.baseline)}</b> in red.",
        ),
        "kpi-means",
        notes,
    )
    sections.append(("means", "KPIs per design point", means + table_html(tables["kpi_means"], "table-kpi-means")))
    paired = ""
    if not data.paired.empty:
        paired = safe_plot(
            lambda: plot_ci_panels(
                "paired-differences",
                data.paired,
                data.metrics,
                points,
                "mean_diff",
                lambda r: bool(r["significant"]),
                True,
                f"Paired differences point − baseline ({escape_text(data.baseline)}) over common replications, "
                f"with {conf} confidence intervals; significant differences (interval excludes 0) in red.",
            ),
            "paired-differences",
            notes,
        )
    sections.append(
        (
            "paired",
            "Differences against the baseline",
            paired + table_html(tables["paired_differences"], "table-paired"),
        )
    )
    if not data.fault_loss.empty:
        loss = safe_plot(lambda: plot_fault_loss(data), "fault-loss", notes)
        sections.append(
            ("faults", "Throughput lost to faults", loss + table_html(tables["fault_loss"], "table-fault-loss"))
        )
    if not data.fault_costs.empty or not data.detection.empty:
        body = ""
        if not data.fault_costs.empty:
            body += (
                "<p>Extra station downtime (and its cost, with an economics table) of each fault set "
                f"against its fault-free twin, paired over replications, {conf} intervals.</p>"
                + table_html(tables["fault_costs"], "table-fault-costs")
            )
        if not data.detection.empty:
            body += (
                "<p>Faults injected in the window and those the control system raised an alarm about "
                "while they were in effect.</p>" + table_html(tables["fault_detection"], "table-fault-detection")
            )
        sections.append(("fault-costs", "Downtime and detection", body))
    if not data.mission.empty:
        mission = safe_plot(lambda: plot_mission(data), "mission", notes)
        sections.append(("missions", "Mission reliability", mission + table_html(tables["mission"], "table-mission")))
    if not data.roi.empty:
        roi = safe_plot(
            lambda: plot_ci_panels(
                "roi",
                data.roi,
                list(pd.unique(data.roi["metric"])),
                points,
                "mean",
                lambda r: False,
                False,
                f"Economics per design point (means with {conf} confidence intervals).",
            ),
            "roi",
            notes,
        )
        sections.append(("economics", "Return on investment", roi + table_html(tables["roi"], "table-roi")))
    if notes:
        sections[0] = (sections[0][0], sections[0][1], sections[0][2] + notes_html(notes))
    return page_html(
        f"Campaign report: {data.name}",
        f"{len(points)} design points, {len(reps)} replications — {data.path}",
        sections,
        f"confidence intervals at {conf}; shares in %",
    )

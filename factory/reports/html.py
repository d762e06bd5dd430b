"""One self-contained HTML page of a run or a campaign report.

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

>>> "throughput" in RUN_FIGURES and "mission" in CAMPAIGN_FIGURES
True
>>> escape_text("<a & b>")
'&lt;a &amp; b&gt;'
"""

from __future__ import annotations

import html
import io
import math
import re
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from .report import CampaignReport, RunReport, report_tables
from .tables import STATES, is_share, label, unit_of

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

#: Colour of each equipment state in every plot.
STATE_COLOURS = {
    "productive": "#2ca02c",
    "setup": "#1f77b4",
    "starved": "#f2d13a",
    "blocked": "#ff7f0e",
    "down-waiting-repair": "#e377c2",
    "down-in-repair": "#d62728",
    "scheduled-down": "#9467bd",
    "off-shift": "#a0a0a0",
}

#: The state timeline shows at most this many stations (the busiest, in scenario order) ...
MAX_TIMELINE_STATIONS = 20
#: ... at most this many servers of each ...
MAX_TIMELINE_SERVERS = 6
#: ... and a window from the end of the warm-up holding at most this many intervals.
MAX_TIMELINE_INTERVALS = 4000

_CSS = """
:root { --fg: #1d232b; --muted: #5c6670; --line: #d5dbe1; --head: #eef2f6; --accent: #1f5f99; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
       color: var(--fg); margin: 0; background: #fafbfc; }
header { background: #1f3b57; color: #fff; padding: 18px 32px 14px; }
header h1 { margin: 0 0 4px; font-size: 24px; }
header p { margin: 0; color: #d6e2ee; font-size: 13px; }
nav { padding: 8px 32px; background: #e8eef4; border-bottom: 1px solid var(--line); font-size: 13px; }
nav a { color: var(--accent); margin-right: 14px; text-decoration: none; }
main { padding: 8px 32px 32px; max-width: 1280px; }
section { margin: 18px 0 28px; }
h2 { font-size: 19px; border-bottom: 2px solid var(--line); padding-bottom: 4px; margin: 24px 0 12px; }
figure.plot { margin: 12px 0 20px; padding: 10px; background: #fff; border: 1px solid var(--line);
              border-radius: 6px; }
figure.plot svg { display: block; width: 100%; max-width: 960px; height: auto; }
figcaption { color: var(--muted); font-size: 13px; margin-top: 6px; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 13px; background: #fff; }
th, td { border: 1px solid var(--line); padding: 3px 8px; }
th { background: var(--head); text-align: left; font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.scroll { overflow-x: auto; max-width: 100%; }
p.note { color: #7a4b00; background: #fff6e0; border-left: 4px solid #f0b429; padding: 6px 10px; }
dl.meta { display: grid; grid-template-columns: max-content 1fr; gap: 2px 14px; font-size: 13px; }
dl.meta dt { color: var(--muted); }
dl.meta dd { margin: 0; font-family: ui-monospace, monospace; word-break: break-all; }
footer { color: var(--muted); font-size: 12px; padding: 0 32px 24px; }
"""


def escape_text(text: Any) -> str:
    """HTML-escape any value's text."""
    return html.escape(str(text), quote=True)


# ---------------------------------------------------------------------------- building blocks


def svg_of(fig: Figure, salt: str) -> str:
    """The figure as an inline ``<svg>`` element (no XML prologue); the figure is cleared after.

    Text stays text (``svg.fonttype = none``); ``salt`` (the figure id) makes the ids
    inside the SVG unique on the page and the output deterministic.
    """
    buf = io.StringIO()
    try:
        with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": salt}):
            fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    finally:
        fig.clear()
    text = buf.getvalue()
    start = text.find("<svg")
    svg = text[start:] if start >= 0 else text
    svg = re.sub(r"\s*<metadata>.*?</metadata>", "", svg, count=1, flags=re.DOTALL)  # RDF block, no use inline
    return svg.replace("<svg ", f'<svg role="img" aria-label="{escape_text(salt)}" ', 1)


def _figure(fig_id: str, fig: Figure, caption: str) -> str:
    return (
        f'<figure class="plot" id="{escape_text(fig_id)}">\n{svg_of(fig, fig_id)}\n'
        f"<figcaption>{caption}</figcaption>\n</figure>\n"
    )


def _new_figure(width_in: float, height_in: float) -> Figure:
    fig = Figure(figsize=(width_in, height_in), dpi=96, layout="constrained")
    return fig


def _cell(value: Any, percent: bool) -> str:
    if isinstance(value, bool | np.bool_):
        return f"<td>{'yes' if value else 'no'}</td>"
    if isinstance(value, int | np.integer):
        return f'<td class="num">{int(value)}</td>'
    if isinstance(value, float | np.floating):
        v = float(value)
        if math.isnan(v):
            return '<td class="num">–</td>'
        if percent:
            return f'<td class="num">{100.0 * v:.1f}</td>'
        return f'<td class="num">{v:.6g}</td>'
    if value is None or value is pd.NA:
        return "<td>–</td>"
    return f"<td>{escape_text(value)}</td>"


def _table(df: pd.DataFrame, table_id: str, max_rows: int = 200) -> str:
    """A table with units in the headers (shares in percent); at most ``max_rows`` rows."""
    if df.empty:
        return '<p class="note">(no rows)</p>\n'
    cols = [str(c) for c in df.columns]
    share = [is_share(c) for c in cols]
    head = "".join(f"<th>{escape_text(label(c))}</th>" for c in cols)
    body = []
    for row in df.head(max_rows).itertuples(index=False):
        body.append("<tr>" + "".join(_cell(v, p) for v, p in zip(row, share, strict=True)) + "</tr>")
    more = ""
    if len(df) > max_rows:
        more = f'<p class="note">{len(df) - max_rows} more rows not shown (all of them with --csv).</p>\n'
    return (
        f'<div class="scroll"><table id="{escape_text(table_id)}"><thead><tr>{head}</tr></thead>\n'
        f"<tbody>\n" + "\n".join(body) + "\n</tbody></table></div>\n" + more
    )


def _page(title: str, subtitle: str, sections: Sequence[tuple[str, str, str]], footer: str) -> str:
    nav = "".join(f'<a href="#{sid}">{escape_text(head)}</a>' for sid, head, _ in sections)
    body = "".join(
        f'<section id="{sid}">\n<h2>{escape_text(head)}</h2>\n{content}</section>\n' for sid, head, content in sections
    )
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        '<link rel="icon" href="data:,">\n'
        f"<title>{escape_text(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        f"<header><h1>{escape_text(title)}</h1><p>{escape_text(subtitle)}</p></header>\n"
        f"<nav>{nav}</nav>\n<main>\n{body}</main>\n<footer>{escape_text(footer)}</footer>\n</body>\n</html>\n"
    )


def _notes(notes: Iterable[str]) -> str:
    return "".join(f'<p class="note">{escape_text(n)}</p>\n' for n in notes)


def _time_scale(span_s: float) -> tuple[float, str]:
    """Divisor and unit label for a time axis spanning ``span_s`` seconds."""
    if span_s >= 3 * 3600:
        return 3600.0, "h"
    if span_s >= 3 * 60:
        return 60.0, "min"
    return 1.0, "s"


def _meta(items: Iterable[tuple[str, Any]]) -> str:
    rows = "".join(f"<dt>{escape_text(k)}</dt><dd>{escape_text(v)}</dd>" for k, v in items if v not in (None, ""))
    return f'<dl class="meta">{rows}</dl>\n'


# ---------------------------------------------------------------------------- run report plots


def _plot_throughput(data: RunReport) -> str:
    line = data.line
    until, warm = data.until_s, data.warmup_s
    div, unit = _time_scale(until)
    fig = _new_figure(9.5, 3.6)
    ax = fig.add_subplot()
    t_end = line.index.to_numpy(dtype=float)
    width = line["interval_s"].to_numpy(dtype=float) if "interval_s" in line else np.zeros_like(t_end)
    edges = np.r_[t_end[:1] - width[:1], t_end] / div if len(t_end) else np.array([])
    if "throughput_per_hour" in line and len(t_end):
        tp = line["throughput_per_hour"].to_numpy(dtype=float)
        ax.stairs(tp, edges, color="#1f5f99", linewidth=1.6, label="throughput per interval")
    kpi = float(data.summary["kpis"].get("throughput_per_hour") or math.nan)
    if not math.isnan(kpi):
        ax.axhline(kpi, color="#1f5f99", linestyle="--", linewidth=1, label=f"window mean {kpi:.4g} /h")
    if warm > 0:
        ax.axvspan(0, warm / div, color="#bbbbbb", alpha=0.35, label="warm-up")
    ax.set_xlabel(f"time [{unit}]")
    ax.set_ylabel("throughput [parts/h]")
    ax.set_xlim(0, until / div)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if "wip_mean" in line and len(t_end):
        ax2 = ax.twinx()
        ax2.stairs(
            line["wip_mean"].to_numpy(dtype=float), edges, color="#e07b00", linewidth=1, alpha=0.8, label="WIP (mean)"
        )
        ax2.set_ylabel("WIP [parts]")
        ax2.set_ylim(bottom=0)
        h2, l2 = ax2.get_legend_handles_labels()
        handles, labels = handles + h2, labels + l2
    fig.legend(handles, labels, ncols=4, fontsize=8, loc="outside lower center", frameon=False)
    caption = (
        "Throughput of the line per result interval (parts out per hour, timeseries.parquet, entity "
        "<code>line</code>) with the time-weighted mean WIP; the dashed line is the window's throughput KPI."
    )
    return _figure("throughput", fig, caption)


def _plot_station_states(data: RunReport) -> str:
    states = data.states
    n = len(states)
    fig = _new_figure(9.5, max(2.2, (0.28 if n <= 25 else 0.2) * n + 1.3))
    ax = fig.add_subplot()
    y = np.arange(n)
    left = np.zeros(n)
    for state in STATES:
        values = states[state].to_numpy(dtype=float) * 100.0
        ax.barh(y, values, left=left, color=STATE_COLOURS[state], label=state, height=0.75)
        left += values
    ax.set_yticks(y, [str(s) for s in states.index], fontsize=8 if n > 25 else 9)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("share of server time [%]")
    fig.legend(ncols=8, fontsize=8, loc="outside lower center", frameon=False)
    ax.grid(axis="x", alpha=0.3)
    caption = "Share of server time in each of the eight equipment states per station over the window (stations.csv)."
    return _figure("station-states", fig, caption)


def _timeline_selection(data: RunReport) -> tuple[list[str], float, float]:
    iv = data.intervals
    stations = [s for s in data.states.index if s in set(iv["station"].astype(str))]
    if len(stations) > MAX_TIMELINE_STATIONS:
        st = data.states
        busy = (1.0 - st["starved"] - st["off-shift"]).loc[stations]
        neck = data.bottleneck["total_share"].astype(float) if "total_share" in data.bottleneck else pd.Series()
        neck = neck.reindex(stations).fillna(0.0)
        first = {data.waterfall_station}
        ranked = sorted(stations, key=lambda s: (s not in first, -float(neck[s]), -float(busy[s])))
        keep = set(ranked[:MAX_TIMELINE_STATIONS])
        stations = [s for s in stations if s in keep]
    start, end = data.warmup_s, data.until_s
    sub = iv[iv["station"].astype(str).isin(stations)]
    starts = np.sort(sub["start_s"].to_numpy(dtype=float))
    if len(starts) > MAX_TIMELINE_INTERVALS:
        end = float(starts[MAX_TIMELINE_INTERVALS])
    return stations, start, end


def _plot_timeline(data: RunReport) -> str:
    stations, start, end = _timeline_selection(data)
    iv = data.intervals
    iv = iv[iv["station"].astype(str).isin(stations) & (iv["end_s"] > start) & (iv["start_s"] < end)]
    div, unit = _time_scale(end - start)
    n = len(stations)
    fig = _new_figure(9.5, max(2.0, 0.38 * n + 1.4))
    ax = fig.add_subplot()
    dropped_servers = 0
    for row, station in enumerate(stations):
        mine = iv[iv["station"].astype(str) == station]
        servers = list(pd.unique(mine["server"].astype(str)))
        servers.sort(key=lambda s: (len(s), s))
        dropped_servers += max(0, len(servers) - MAX_TIMELINE_SERVERS)
        servers = servers[:MAX_TIMELINE_SERVERS]
        band = 0.8 / max(len(servers), 1)
        for k, server in enumerate(servers):
            rows = mine[mine["server"].astype(str) == server]
            y0 = row - 0.4 + k * band
            for state, grp in rows.groupby("state", sort=False):
                s0 = np.maximum(grp["start_s"].to_numpy(dtype=float), start)
                s1 = np.minimum(grp["end_s"].to_numpy(dtype=float), end)
                spans = list(zip(s0 / div, (s1 - s0) / div, strict=True))
                colour = STATE_COLOURS.get(str(state), "#444444")
                ax.broken_barh(spans, (y0, band * 0.92), facecolors=colour, edgecolor="none")
    ax.set_yticks(np.arange(n), stations, fontsize=8 if n > 12 else 9)
    ax.set_ylim(n - 0.5, -0.5)
    ax.set_xlim(start / div, end / div)
    ax.set_xlabel(f"time [{unit}]")
    handles = [Patch(color=STATE_COLOURS[s], label=s) for s in STATES]
    fig.legend(handles=handles, ncols=8, fontsize=8, loc="outside lower center", frameon=False)
    shown = f"{start / div:.4g}–{end / div:.4g} {unit}"
    limits = []
    if len(stations) < len(data.states):
        limits.append(f"{len(stations)} of {len(data.states)} stations (the bottlenecks first, then the busiest)")
    if end < data.until_s:
        limits.append(f"the first {MAX_TIMELINE_INTERVALS} state intervals after the warm-up")
    if dropped_servers:
        limits.append(f"at most {MAX_TIMELINE_SERVERS} servers per station")
    caption = f"State of every server over time, {shown} (events.parquet state rows; one thin row per server)." + (
        f" Shown: {'; '.join(limits)}." if limits else ""
    )
    return _figure("state-timeline", fig, caption)


def _plot_bottleneck(data: RunReport) -> str:
    shares = data.bottleneck.astype(float)
    shares = shares[shares["total_share"] > 0].sort_values("total_share", ascending=False).head(20)
    n = len(shares)
    fig = _new_figure(9.5, max(2.0, 0.32 * n + 1.2))
    ax = fig.add_subplot()
    y = np.arange(n)
    sole = shares["sole_share"].to_numpy() * 100.0
    shift = shares["shifting_share"].to_numpy() * 100.0
    ax.barh(y, sole, color="#b22222", label="sole bottleneck", height=0.7)
    ax.barh(y, shift, left=sole, color="#f4a582", label="shifting bottleneck", height=0.7)
    ax.set_yticks(y, [str(s) for s in shares.index], fontsize=9)
    ax.invert_yaxis()
    ax.set_xlabel("share of the window [%]")
    ax.set_xlim(0, max(5.0, float((sole + shift).max(initial=0)) * 1.1))
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    caption = (
        "Share of the window each station was the sole or a shifting bottleneck (active-period method, "
        "Roser et al.; from the state events). Stations never a bottleneck are left out"
        + (" (at most 20 shown)." if len(data.bottleneck) > 20 else ".")
    )
    return _figure("bottleneck", fig, caption)


def _plot_lead_time(data: RunReport) -> str:
    lead = data.lead_times["lead_time_s"].to_numpy(dtype=float)
    div, unit = _time_scale(float(np.percentile(lead, 95)) if len(lead) else 0.0)
    fig = _new_figure(9.5, 3.4)
    ax = fig.add_subplot()
    bins = int(min(60, max(10, math.sqrt(len(lead)))))
    ax.hist(lead / div, bins=bins, color="#5b8db8", edgecolor="white", linewidth=0.5)
    mean, p95 = float(lead.mean()), float(np.percentile(lead, 95))
    ax.axvline(mean / div, color="#222222", linestyle="--", linewidth=1.2, label=f"mean {mean / div:.4g} {unit}")
    ax.axvline(
        p95 / div, color="#d62728", linestyle=":", linewidth=1.5, label=f"95th percentile {p95 / div:.4g} {unit}"
    )
    ax.set_xlabel(f"lead time [{unit}]")
    ax.set_ylabel("parts")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    caption = (
        f"Distribution of the lead time (entering the system to leaving through a sink) of the {len(lead)} "
        "parts out in the window (parts.parquet, fate <code>out</code>)."
    )
    return _figure("lead-time", fig, caption)


def _plot_waterfall(data: RunReport) -> str:
    wf = data.waterfall
    fig = _new_figure(9.5, 3.6)
    ax = fig.add_subplot()
    x = np.arange(len(wf))
    start = wf["start"].to_numpy(dtype=float) * 100.0
    end = wf["end"].to_numpy(dtype=float) * 100.0
    steps = [str(s) for s in wf["step"]]
    colours = ["#1f5f99" if s in ("planned", "oee") else "#d62728" for s in steps]
    bottom = np.minimum(start, end)
    height = np.abs(end - start)
    ax.bar(x, height, bottom=bottom, color=colours, width=0.65)
    for i, (b, h, s) in enumerate(zip(bottom, height, steps, strict=True)):
        text = f"{h:.1f} %" if s in ("planned", "oee") else f"−{h:.1f} %"
        ax.text(i, b + h + 1.0, text, ha="center", va="bottom", fontsize=8)
    for i in range(len(wf) - 2):
        ax.plot([i + 0.33, i + 0.67], [end[i], end[i]], color="#777777", linewidth=0.8)
    ax.set_xticks(x, [s.replace("_", " ") for s in steps], fontsize=8, rotation=20, ha="right")
    ax.set_ylim(0, 112)
    ax.set_ylabel("share of planned time [%]")
    ax.grid(axis="y", alpha=0.3)
    caption = (
        f"OEE waterfall of <b>{escape_text(data.waterfall_station)}</b>, the station that rates the line "
        "(its bottleneck): planned time, minus the six big losses, leaves the OEE (shares of planned time)."
    )
    return _figure("oee-waterfall", fig, caption)


# ---------------------------------------------------------------------------- run report


def _safe_plot(plot: Callable[[], str], what: str, notes: list[str]) -> str:
    """A plot, or a note saying why it is missing (a plot never breaks the page)."""
    try:
        return plot()
    except (ValueError, KeyError, IndexError, TypeError) as exc:
        notes.append(f"no {what} plot: {type(exc).__name__}: {' '.join(str(exc).split())}")
        return ""


def run_report_html(data: RunReport) -> str:
    """The HTML page of a run report (one self-contained document)."""
    tables = report_tables(data)
    s = data.summary
    kpis = s.get("kpis") or {}
    notes: list[str] = []
    has_iv = not data.intervals.empty
    has_shares = not data.bottleneck.empty and float(data.bottleneck["total_share"].astype(float).max()) > 0

    overview = _meta(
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
    sections: list[tuple[str, str, str]] = [("overview", "Overview", overview + _notes(data.notes))]
    sections.append(("kpis", "Line KPIs", _table(tables["kpis"], "table-kpis")))
    flow = _safe_plot(lambda: _plot_throughput(data), "throughput", notes)
    if not data.lead_times.empty:
        flow += _safe_plot(lambda: _plot_lead_time(data), "lead-time", notes)
    if not data.warmup.empty:
        flow += (
            "<p>Warm-up suggested by MSER-5 (White 1997) on the line series from t = 0, next to the "
            "warm-up used; <i>at_limit</i> means the run is too short to trust it.</p>"
            + _table(tables["warmup"], "table-warmup")
        )
    sections.append(("flow", "Throughput and lead time", flow))
    states = ""
    if not data.states.empty:
        states += _safe_plot(lambda: _plot_station_states(data), "station-states", notes)
    if has_iv:
        states += _safe_plot(lambda: _plot_timeline(data), "state-timeline", notes)
    states += _table(tables["station_states"], "table-station-states")
    sections.append(("states", "Station states", states))
    neck = _safe_plot(lambda: _plot_bottleneck(data), "bottleneck", notes) if has_shares else ""
    neck += _table(tables["bottleneck"], "table-bottleneck")
    sections.append(("bottleneck-section", "Bottleneck", neck))
    sections.append(
        ("availability", "Availability, MTBF and MTTR", _table(tables["availability"], "table-availability"))
    )
    oee = _safe_plot(lambda: _plot_waterfall(data), "oee-waterfall", notes) if not data.waterfall.empty else ""
    oee += _table(tables["oee"], "table-oee")
    sections.append(("oee", "OEE and the six big losses", oee))
    if notes:
        sections[0] = (sections[0][0], sections[0][1], sections[0][2] + _notes(notes))
    version = (s.get("provenance") or {}).get("versions", {}).get("factory", "")
    return _page(
        f"Run report: {data.name}",
        f"seed {s.get('seed')}, {data.until_s / 3600:.4g} h, warm-up {data.warmup_s / 3600:.4g} h — {data.path}",
        sections,
        f"factory {version} — results schema {s.get('results_schema')} — shares in % of server or planned time",
    )


# ---------------------------------------------------------------------------- campaign plots


def _plot_ci_panels(
    fig_id: str,
    table: pd.DataFrame,
    metrics: Sequence[str],
    points: Sequence[str],
    value: str,
    highlight: Callable[[pd.Series], bool],
    zero_line: bool,
    caption: str,
) -> str:
    metrics = [m for m in metrics if m in set(table["metric"])][:6]
    cols = 2 if len(metrics) > 1 else 1
    rows = math.ceil(len(metrics) / cols)
    pts = [p for p in points if p in set(table["point"].astype(str))]
    fig = _new_figure(9.5, rows * (0.32 * len(pts) + 1.3) + 0.2)
    for k, metric in enumerate(metrics):
        ax = fig.add_subplot(rows, cols, k + 1)
        sub = table[table["metric"] == metric].set_index(table["point"].astype(str)[table["metric"] == metric])
        sub = sub.reindex([p for p in pts if p in sub.index])
        y = np.arange(len(sub))
        means = sub[value].to_numpy(dtype=float)
        hw = np.nan_to_num(sub["half_width"].to_numpy(dtype=float), nan=0.0)
        colours = ["#d62728" if highlight(r) else "#1f5f99" for _, r in sub.iterrows()]
        ax.errorbar(means, y, xerr=hw, fmt="none", ecolor="#555555", capsize=3, linewidth=1)
        ax.scatter(means, y, c=colours, zorder=3, s=22)
        if zero_line:
            ax.axvline(0.0, color="#333333", linewidth=0.8)
        ax.set_yticks(y, list(sub.index), fontsize=8)
        ax.set_ylim(len(sub) - 0.5, -0.5)
        unit = unit_of(metric)
        ax.set_title(f"{metric}" + (f" [{unit}]" if unit else ""), fontsize=9)
        ax.grid(axis="x", alpha=0.3)
        ax.tick_params(axis="x", labelsize=8)
    return _figure(fig_id, fig, caption)


def _plot_fault_loss(data: CampaignReport) -> str:
    fl = data.fault_loss
    n = len(fl)
    fig = _new_figure(9.5, max(2.0, 0.38 * n + 1.2))
    ax = fig.add_subplot()
    y = np.arange(n)
    base = fl["fault_free_per_hour"].to_numpy(dtype=float)
    pct = fl["loss_percent"].to_numpy(dtype=float)
    hw = np.nan_to_num(fl["loss_half_width_per_hour"].to_numpy(dtype=float) / base * 100.0, nan=0.0)
    ax.barh(y, pct, xerr=hw, color="#d62728", alpha=0.85, capsize=3, height=0.6, error_kw={"linewidth": 1})
    ax.axvline(0.0, color="#333333", linewidth=0.8)
    ax.set_yticks(y, [f"{p} ({f})" for p, f in zip(fl["point"], fl["fault_set"], strict=True)], fontsize=8)
    ax.set_ylim(n - 0.5, -0.5)
    ax.set_xlabel("throughput lost against the fault-free point [%]")
    ax.grid(axis="x", alpha=0.3)
    caption = (
        "Throughput lost to each fault set: mean paired difference (common random numbers) against the "
        f"fault-free point with the same factors, as % of its throughput, with {data.confidence:.0%} CI."
    )
    return _figure("fault-loss", fig, caption)


def _plot_mission(data: CampaignReport) -> str:
    m = data.mission
    n = len(m)
    fig = _new_figure(9.5, max(2.0, 0.38 * n + 1.2))
    ax = fig.add_subplot()
    y = np.arange(n)
    share = m["mission_share"].to_numpy(dtype=float) * 100.0
    lo = share - m["low_share"].to_numpy(dtype=float) * 100.0
    hi = m["high_share"].to_numpy(dtype=float) * 100.0 - share
    ax.errorbar(share, y, xerr=np.vstack([lo, hi]), fmt="o", color="#2c7a2c", ecolor="#555555", capsize=3)
    for i, (k, total) in enumerate(zip(m["successes"], m["n"], strict=True)):
        ax.annotate(f"{k}/{total}", (float(share[i]), float(i)), xytext=(6, 5), textcoords="offset points", fontsize=7)
    ax.set_yticks(y, [str(p) for p in m["point"]], fontsize=8)
    ax.set_ylim(n - 0.5, -0.5)
    ax.set_xlim(-2, 102)
    ax.set_xlabel("replications with the mission accomplished [%]")
    ax.grid(axis="x", alpha=0.3)
    caption = (
        f"Mission reliability per design point: share of replications with mission true, with the exact "
        f"(Clopper–Pearson) {data.confidence:.0%} interval."
    )
    return _figure("mission", fig, caption)


# ---------------------------------------------------------------------------- campaign report


def campaign_report_html(data: CampaignReport) -> str:
    """The HTML page of a campaign report (one self-contained document)."""
    tables = report_tables(data)
    m = data.manifest
    notes: list[str] = []
    points = data.points
    conf = f"{data.confidence:.0%}"
    reps = data.replications
    overview = _meta(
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
        ("overview", "Overview", overview + _notes(data.notes) + _table(tables["points"], "table-points"))
    ]
    means = _safe_plot(
        lambda: _plot_ci_panels(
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
    sections.append(("means", "KPIs per design point", means + _table(tables["kpi_means"], "table-kpi-means")))
    paired = ""
    if not data.paired.empty:
        paired = _safe_plot(
            lambda: _plot_ci_panels(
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
        ("paired", "Differences against the baseline", paired + _table(tables["paired_differences"], "table-paired"))
    )
    if not data.fault_loss.empty:
        loss = _safe_plot(lambda: _plot_fault_loss(data), "fault-loss", notes)
        sections.append(
            ("faults", "Throughput lost to faults", loss + _table(tables["fault_loss"], "table-fault-loss"))
        )
    if not data.fault_costs.empty or not data.detection.empty:
        body = ""
        if not data.fault_costs.empty:
            body += (
                "<p>Extra station downtime (and its cost, with an economics table) of each fault set "
                f"against its fault-free twin, paired over replications, {conf} intervals.</p>"
                + _table(tables["fault_costs"], "table-fault-costs")
            )
        if not data.detection.empty:
            body += (
                "<p>Faults injected in the window and those the control system raised an alarm about "
                "while they were in effect.</p>" + _table(tables["fault_detection"], "table-fault-detection")
            )
        sections.append(("fault-costs", "Downtime and detection", body))
    if not data.mission.empty:
        mission = _safe_plot(lambda: _plot_mission(data), "mission", notes)
        sections.append(("missions", "Mission reliability", mission + _table(tables["mission"], "table-mission")))
    if not data.roi.empty:
        roi = _safe_plot(
            lambda: _plot_ci_panels(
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
        sections.append(("economics", "Return on investment", roi + _table(tables["roi"], "table-roi")))
    if notes:
        sections[0] = (sections[0][0], sections[0][1], sections[0][2] + _notes(notes))
    return _page(
        f"Campaign report: {data.name}",
        f"{len(points)} design points, {len(reps)} replications — {data.path}",
        sections,
        f"confidence intervals at {conf}; shares in %",
    )

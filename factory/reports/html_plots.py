"""The plots of a report's HTML page, each an inline-SVG ``<figure>`` with its caption.

Plots are drawn with matplotlib's object-oriented ``Figure`` (neither pyplot's global
state nor the interactive backend is touched). Run report: throughput and WIP over
time, the lead-time distribution, station states, the state timeline, bottleneck
shares, the OEE waterfall. Campaign report: means or differences with confidence
intervals per design point, throughput lost to faults, mission reliability.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd
from matplotlib.patches import Patch

from .campaign_report import CampaignReport
from .html_page import escape_text, figure_html, new_figure, time_scale
from .run_report import RunReport
from .tables import STATES, unit_of

__all__ = [
    "MAX_TIMELINE_INTERVALS",
    "MAX_TIMELINE_SERVERS",
    "MAX_TIMELINE_STATIONS",
    "STATE_COLOURS",
    "plot_bottleneck",
    "plot_ci_panels",
    "plot_fault_loss",
    "plot_lead_time",
    "plot_mission",
    "plot_station_states",
    "plot_throughput",
    "plot_timeline",
    "plot_waterfall",
]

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


# ---------------------------------------------------------------------------- run report


def plot_throughput(data: RunReport) -> str:
    line = data.line
    until, warm = data.until_s, data.warmup_s
    div, unit = time_scale(until)
    fig = new_figure(9.5, 3.6)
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
    return figure_html("throughput", fig, caption)


def plot_station_states(data: RunReport) -> str:
    states = data.states
    n = len(states)
    fig = new_figure(9.5, max(2.2, (0.28 if n <= 25 else 0.2) * n + 1.3))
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
    return figure_html("station-states", fig, caption)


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


def plot_timeline(data: RunReport) -> str:
    stations, start, end = _timeline_selection(data)
    iv = data.intervals
    iv = iv[iv["station"].astype(str).isin(stations) & (iv["end_s"] > start) & (iv["start_s"] < end)]
    div, unit = time_scale(end - start)
    n = len(stations)
    fig = new_figure(9.5, max(2.0, 0.38 * n + 1.4))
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
    return figure_html("state-timeline", fig, caption)


def plot_bottleneck(data: RunReport) -> str:
    shares = data.bottleneck.astype(float)
    shares = shares[shares["total_share"] > 0].sort_values("total_share", ascending=False).head(20)
    n = len(shares)
    fig = new_figure(9.5, max(2.0, 0.32 * n + 1.2))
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
    return figure_html("bottleneck", fig, caption)


def plot_lead_time(data: RunReport) -> str:
    lead = data.lead_times["lead_time_s"].to_numpy(dtype=float)
    div, unit = time_scale(float(np.percentile(lead, 95)) if len(lead) else 0.0)
    fig = new_figure(9.5, 3.4)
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
    return figure_html("lead-time", fig, caption)


def plot_waterfall(data: RunReport) -> str:
    wf = data.waterfall
    fig = new_figure(9.5, 3.6)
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
    return figure_html("oee-waterfall", fig, caption)


# ---------------------------------------------------------------------------- campaign report


def plot_ci_panels(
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
    fig = new_figure(9.5, rows * (0.32 * len(pts) + 1.3) + 0.2)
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
    return figure_html(fig_id, fig, caption)


def plot_fault_loss(data: CampaignReport) -> str:
    fl = data.fault_loss
    n = len(fl)
    fig = new_figure(9.5, max(2.0, 0.38 * n + 1.2))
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
    return figure_html("fault-loss", fig, caption)


def plot_mission(data: CampaignReport) -> str:
    m = data.mission
    n = len(m)
    fig = new_figure(9.5, max(2.0, 0.38 * n + 1.2))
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
    return figure_html("mission", fig, caption)

"""The terminal tables of ``factory run``: the KPIs, orders and quality, messages per type,
the control system and the stations (:func:`run_table`; :func:`format_value` formats one
number). Numbers are rounded for display only (:mod:`factory.reports.display`)."""

from __future__ import annotations

import math
from typing import Any

from ..api import RunResult
from ..reports.display import column_scale, display_number, quantity_of
from ..sim.timeparse import format_duration

__all__ = ["format_value", "run_table"]


def format_value(v: Any, spec: str = ".3g") -> str:
    """``v`` with the format ``spec`` ("-" for None and NaN; integers as they are; float residue
    below 1e-12 in magnitude as 0)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float) and abs(v) < 1e-12:
        v = 0.0
    return format(v, spec)


def run_table(res: RunResult) -> str:
    """The terminal report of one run."""
    k = res.kpis
    lines = [
        f"scenario {res.scenario}  seed {res.seed}  until {format_duration(res.until_s)}"
        f"  warm-up {format_duration(res.warmup_s)}",
        f"digest {res.digest()}",
        f"{res.events_processed} kernel events in {res.wall_s:.2f} s wall",
        "",
        f"  throughput      {format_value(k['throughput_per_hour'], '.4g')} parts/h",
        f"  parts in / out  {k['parts_in']} / {k['parts_out']}"
        f"  (scrapped {k['parts_scrapped']}, consumed {k['parts_consumed']}, lost {k['parts_lost']})",
        f"  WIP             mean {format_value(k['wip_mean'], '.4g')}  (start {k['wip_start']}, end {k['wip_end']})",
        f"  lead time       mean {format_value(k['lead_time_mean_s'], '.4g')} s"
        f"  p95 {format_value(k['lead_time_p95_s'], '.4g')} s",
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
    scales = {col: column_scale(res.stations[col]) for _, _, col in cols[3:] if col is not None}
    for name, row in res.stations.iterrows():
        cells = [
            str(name)[:14].ljust(14),
            str(row["kind"])[:11].ljust(11),
            format_value(int(row["servers"])).rjust(7),
        ]
        for label, w, col in cols[3:]:
            assert col is not None
            v = row[col]
            if label in ("util", "starved", "blocked", "down"):
                cells.append(("-" if v != v else display_number(v, "share") + "%").rjust(w))
            elif label == "out":
                cells.append(str(int(v)).rjust(w))
            else:
                cells.append(display_number(v, quantity_of(col), scale=scales[col]).rjust(w))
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
            f"  {unit + 's/h':<15} {format_value(k['throughput_per_hour'], '.4g')}"
            f"  (capacity {format_value(k['line_capacity_per_hour'], '.4g')}/h, bottleneck {k['bottleneck']})"
        )
    if "orders_placed" in k:
        lines += [
            f"  orders          placed {k['orders_placed']}  shipped {k['orders_shipped']}  open {k['orders_open']}",
            f"  order-to-ship   p50 {_minutes(k['order_to_ship_p50_s'])}  p95 {_minutes(k['order_to_ship_p95_s'])}"
            f"  max {_minutes(k['order_to_ship_max_s'])}",
            f"  late orders     {k['orders_late']}  (shipped late {k['orders_shipped_late']},"
            f" open past due {k['orders_open_late']})",
        ]
        ts = res.timeseries_of("orders")
        book = ts[ts["metric"] == "open"] if len(ts) else ts
        if len(book) >= 2:
            first, last = book.iloc[0], book.iloc[-1]
            lines.append(
                f"  order backlog   {int(first['value'])} open at {format_duration(first['time_s'])}"
                f" -> {int(last['value'])} at {format_duration(last['time_s'])}"
            )
    if k.get("opportunities_shipped"):
        out = (
            f"DPMO {format_value(k['dpmo'], '.3g')}, sigma {format_value(k['sigma_level'], '.2f')}"
            if k["defects_shipped"]
            else f"no defect shipped (DPMO < {format_value(k['dpmo_upper95'], '.3g')}, sigma > "
            f"{format_value(k['sigma_level_lower95'], '.2f')}, 95 %)"
        )
        lines.append(f"  quality         outgoing {out}")
        lines.append(
            f"                  first pass DPMO {format_value(k['dpmo_first_pass'], '.3g')},"
            f" sigma {format_value(k['sigma_level_first_pass'], '.2f')} (1.5 sigma shift)"
        )
    return lines


def _message_lines(res: RunResult) -> list[str]:
    """Message counts and latency per type."""
    if res.rows("messages") == 0:
        return []
    table = res.messages_by_type
    header = f"{'message type':<22} {'sent':>7} {'delivered':>9} {'dropped':>7} {'mean ms':>8} {'p95 ms':>8}"
    lines = [header, "-" * len(header)]
    for mtype, row in table.iterrows():
        lines.append(
            f"{str(mtype)[:22]:<22} {int(row['sent']):>7} {int(row['delivered']):>9} {int(row['dropped']):>7}"
            f" {format_value(row['latency_mean_s'] * 1e3, '.3g'):>8}"
            f" {format_value(row['latency_p95_s'] * 1e3, '.3g'):>8}"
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

"""Key performance indicators, computed from result tables (never from live objects).

* :func:`line_kpis` takes the parts table (one row per part: when it entered,
  when and how it left) and the recorder's time-weighted WIP, and returns
  throughput, counts, WIP and lead times over the observation window
  ``[warmup_s, until_s)``.
* :func:`line_wip` reads the time-weighted WIP of the window (and the WIP at its
  start and end) from the line's rows of the time series.
* :func:`station_table` turns the raw per-station accumulations (seconds in
  each state, queue integrals, wait sums) into shares and means;
  :func:`down_minutes` sums the station-minutes down from it.
* :func:`capacity_kpis` names the line's capacity and bottleneck from the
  capacity table.

Lead time comes from per-part timestamps; WIP from the time-weighted count.
Neither is derived from the other, so Little's law is a real check.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "MESSAGE_COLUMNS",
    "SHARE_COLUMNS",
    "STATES",
    "STATION_COLUMNS",
    "MessageWindow",
    "capacity_kpis",
    "down_minutes",
    "fault_kpis",
    "line_kpis",
    "line_wip",
    "message_kpis",
    "message_summary",
    "station_table",
    "wip_integral_from_parts",
]

#: Columns of the messages table (one row per transmission).
MESSAGE_COLUMNS = (
    "seq",
    "msg_id",
    "attempt",
    "source",
    "dest",
    "type",
    "size_bytes",
    "sent_s",
    "delivered_s",
    "latency_s",
    "status",
    "link",
)

#: The eight equipment states (the ``<state>_s`` columns of the raw station rows), in display order.
STATES = (
    "productive",
    "setup",
    "starved",
    "blocked",
    "down-waiting-repair",
    "down-in-repair",
    "scheduled-down",
    "off-shift",
)

#: The share columns of the stations table that partition server time (they sum to 1).
SHARE_COLUMNS = (
    "utilization",
    "setup_share",
    "starved_share",
    "blocked_share",
    "down_share",
    "scheduled_down_share",
    "off_shift_share",
)

#: Columns of the stations table, in order (extra per-kind columns follow).
STATION_COLUMNS = (
    "kind",
    "servers",
    "utilization",
    "setup_share",
    "starved_share",
    "blocked_share",
    "down_share",
    "down_waiting_share",
    "down_repair_share",
    "scheduled_down_share",
    "off_shift_share",
    "mean_wait_s",
    "mean_queue_len",
    "parts_in",
    "parts_out",
    "parts_scrapped",
)


def line_kpis(
    parts: pd.DataFrame,
    *,
    warmup_s: float,
    until_s: float,
    wip_mean: float,
    wip_start: int,
    wip_end: int,
) -> dict[str, Any]:
    """Line KPIs over ``[warmup_s, until_s)``.

    Args:
        parts: the parts table (columns ``entered_s``, ``left_s``, ``fate``).
        warmup_s, until_s: the observation window, seconds.
        wip_mean: time-weighted mean number of parts in the system over the window.
        wip_start, wip_end: parts in the system at the start and end of the window.
    """
    span = until_s - warmup_s
    entered = parts["entered_s"].to_numpy(dtype=float)
    left = parts["left_s"].to_numpy(dtype=float)
    fate = parts["fate"].to_numpy()
    in_window = left >= warmup_s
    out = (fate == "out") & in_window
    lead = left[out] - entered[out]
    n_out = int(out.sum())
    kpis: dict[str, Any] = {
        "throughput_per_hour": n_out * 3600.0 / span if span > 0 else math.nan,
        "parts_in": int(((entered >= warmup_s) & ~np.isnan(entered)).sum()),
        "parts_out": n_out,
        "parts_scrapped": int(((fate == "scrap") & in_window).sum()),
        "parts_consumed": int(((fate == "consume") & in_window).sum()),
        "parts_lost": int(((fate == "lost") & in_window).sum()),
        "wip_mean": float(wip_mean),
        "wip_start": int(wip_start),
        "wip_end": int(wip_end),
        "lead_time_mean_s": float(lead.mean()) if n_out else math.nan,
        "lead_time_p50_s": float(np.percentile(lead, 50)) if n_out else math.nan,
        "lead_time_p95_s": float(np.percentile(lead, 95)) if n_out else math.nan,
        "lead_time_max_s": float(lead.max()) if n_out else math.nan,
        "observed_s": float(span),
    }
    return kpis


def line_wip(timeseries: pd.DataFrame, warmup_s: float, until_s: float) -> tuple[float, int, int]:
    """``(wip_mean, wip_start, wip_end)`` of the window from the line's rows of the time series.

    ``wip_mean`` is the time-weighted mean number of parts in the system over the window
    ``[warmup_s, until_s]`` (each interval's ``wip_mean`` times its length, summed over the
    intervals that end after ``warmup_s``, over ``until_s - warmup_s``: the recorder's
    time-weighted count, so it equals the mean it keeps up to rounding); ``wip_start`` the ``wip`` at the end of
    the warm-up (0 without one) and ``wip_end`` the ``wip`` at the end of the run. The end
    of the warm-up is always an interval boundary (docs/results.md).

    >>> ts = pd.DataFrame({"time_s": [10.0, 10.0, 30.0, 30.0], "interval_s": [10.0, 10.0, 20.0, 20.0],
    ...                    "entity": "line", "metric": ["wip", "wip_mean", "wip", "wip_mean"],
    ...                    "value": [2.0, 1.5, 4.0, 3.0]})
    >>> line_wip(ts, warmup_s=10.0, until_s=30.0)
    (3.0, 2, 4)

    Raises:
        ValueError: the table has no line rows, or none at the end of the warm-up.
    """
    line = timeseries[timeseries["entity"] == "line"]
    time_s = line["time_s"].to_numpy(dtype=float)
    metric = line["metric"].to_numpy()
    value = line["value"].to_numpy(dtype=float)
    level = metric == "wip"
    if not level.any():
        raise ValueError("the time series has no line wip rows")
    means = (metric == "wip_mean") & (time_s > warmup_s)
    area = float((value[means] * line["interval_s"].to_numpy(dtype=float)[means]).sum())
    wip_mean = area / (until_s - warmup_s) if until_s > warmup_s else 0.0
    start = 0
    if warmup_s > 0:
        at = level & (time_s == warmup_s)
        if not at.any():
            raise ValueError(f"the time series has no line wip row at the end of the warm-up ({warmup_s:g} s)")
        start = int(value[at][0])
    last = np.flatnonzero(level)[np.argmax(time_s[level])]
    return wip_mean, start, int(value[last])


def down_minutes(stations: pd.DataFrame, span_s: float) -> float:
    """Station-minutes down (failed or waiting for repair) in the window: the down share of
    every station times its servers and the window (``span_s``, s), min."""
    if stations.empty or "down_share" not in stations:
        return 0.0
    down = stations["down_share"].fillna(0.0) * stations["servers"].astype(float) * span_s / 60.0
    return float(down.sum())


def capacity_kpis(capacity: pd.DataFrame) -> dict[str, Any]:
    """``line_capacity_per_hour`` and ``bottleneck`` from the capacity table (one row per
    station of the main flow: ``station``, ``time_per_unit_s``, ``capacity_per_hour``): the
    station needing the most time per unit (the first of equals); none for an empty table."""
    if capacity.empty:
        return {}
    rows = capacity.to_dict(orient="records")
    worst = max(rows, key=lambda r: r["time_per_unit_s"])
    return {"line_capacity_per_hour": float(worst["capacity_per_hour"]), "bottleneck": str(worst["station"])}


def wip_integral_from_parts(parts: pd.DataFrame, warmup_s: float, until_s: float) -> float:
    """Part-seconds spent in the system within the window, from part timestamps.

    Equals the time integral of WIP over ``[warmup_s, until_s]`` exactly (up to
    rounding): each part contributes the overlap of its stay with the window.
    """
    entered = parts["entered_s"].to_numpy(dtype=float)
    left = parts["left_s"].to_numpy(dtype=float)
    ok = ~np.isnan(entered)
    start = np.maximum(entered[ok], warmup_s)
    end = np.where(np.isnan(left[ok]), until_s, np.minimum(left[ok], until_s))
    return float(np.clip(end - start, 0.0, None).sum())


def station_table(raw: pd.DataFrame, span_s: float) -> pd.DataFrame:
    """Per-station shares and means from raw accumulations.

    ``raw`` has one row per node with ``station``, ``kind``, ``servers``,
    ``observed_s`` (server-seconds observed), ``<state>_s`` (server-seconds in
    each state), ``queue_area`` (part-seconds waiting), ``wait_sum_s``,
    ``waits``, ``parts_in``, ``parts_out``, ``parts_scrapped``. Shares are of
    server time, so they are averaged over servers and sum to 1 per station.
    """
    df = raw.set_index("station")
    out = pd.DataFrame(index=df.index)
    out["kind"] = df["kind"]
    out["servers"] = df["servers"].astype(int)
    obs = df["observed_s"].astype(float).replace(0.0, np.nan)

    def share(*states: str) -> pd.Series:
        total = sum(df[f"{s}_s"].astype(float) for s in states)
        return total / obs

    out["utilization"] = share("productive")
    out["setup_share"] = share("setup")
    out["starved_share"] = share("starved")
    out["blocked_share"] = share("blocked")
    out["down_share"] = share("down-waiting-repair", "down-in-repair")
    out["down_waiting_share"] = share("down-waiting-repair")
    out["down_repair_share"] = share("down-in-repair")
    out["scheduled_down_share"] = share("scheduled-down")
    out["off_shift_share"] = share("off-shift")
    waits = df["waits"].astype(float)
    out["mean_wait_s"] = (df["wait_sum_s"].astype(float) / waits.replace(0.0, np.nan)).where(waits > 0)
    out["mean_queue_len"] = df["queue_area"].astype(float) / span_s if span_s > 0 else np.nan
    for col in ("parts_in", "parts_out", "parts_scrapped"):
        out[col] = df[col].astype(int)
    core = {"station", "path", "kind", "servers", "observed_s", "queue_area", "wait_sum_s", "waits"}
    core |= {f"{s}_s" for s in STATES} | set(STATION_COLUMNS)
    for col in df.columns:
        if col not in core and col not in out.columns:
            out[col] = df[col]
    out.index.name = "station"
    return out


def _sent_in_window(messages: pd.DataFrame, warmup_s: float, until_s: float) -> pd.DataFrame:
    if messages.empty:
        return messages
    sent = messages["sent_s"].astype(float)
    return messages[(sent >= warmup_s) & (sent < until_s)]


class MessageWindow:
    """The transmissions of a messages table sent in the window ``[warmup_s, until_s)``,
    reduced as its rows come (:meth:`add`, a chunk of rows at a time, in table order):
    what :func:`message_kpis` and :func:`message_summary` need, without holding the table.

    It keeps counts and the latencies of the delivered transmissions (8 bytes each and a
    2-byte type code), in table order, so means and percentiles are those of the whole
    table to the last bit.
    """

    def __init__(self, warmup_s: float, until_s: float) -> None:
        self.warmup_s = warmup_s
        self.until_s = until_s
        self.sent = 0
        self.delivered = 0
        self.dropped = 0
        #: Per type: [sent, delivered, dropped, in flight], in order of first appearance.
        self.counts: dict[str, list[int]] = {}
        self._lat: list[np.ndarray] = []
        self._codes: list[np.ndarray] = []

    @classmethod
    def of(cls, messages: pd.DataFrame, warmup_s: float, until_s: float) -> MessageWindow:
        """The window of a whole messages table."""
        window = cls(warmup_s, until_s)
        window.add(messages)
        return window

    def add(self, chunk: pd.DataFrame) -> None:
        """Take the next rows of the table (columns ``type``, ``sent_s``, ``status``, ``latency_s``)."""
        win = _sent_in_window(chunk, self.warmup_s, self.until_s)
        if win.empty:
            return
        self.sent += len(win)
        status = win["status"]
        delivered = status == "delivered"
        self.delivered += int(delivered.sum())
        self.dropped += int((status == "dropped").sum())
        for mtype, g in win.groupby("type", sort=False):
            c = self.counts.setdefault(str(mtype), [0, 0, 0, 0])
            st = g["status"]
            c[0] += len(g)
            c[1] += int((st == "delivered").sum())
            c[2] += int((st == "dropped").sum())
            c[3] += int((st == "in-flight").sum())
        code = {t: i for i, t in enumerate(self.counts)}
        self._lat.append(win.loc[delivered, "latency_s"].to_numpy(dtype=float))
        self._codes.append(win.loc[delivered, "type"].astype(str).map(code).to_numpy(dtype=np.int16))

    def _latencies(self) -> tuple[np.ndarray, np.ndarray]:
        if not self._lat:
            return np.empty(0), np.empty(0, dtype=np.int16)
        return np.concatenate(self._lat), np.concatenate(self._codes)

    def kpis(self) -> dict[str, Any]:
        """Totals over the transmissions sent in the window (:func:`message_kpis`)."""
        if self.sent == 0:
            return {
                "messages_sent": 0,
                "messages_delivered": 0,
                "messages_dropped": 0,
                "message_latency_mean_s": math.nan,
            }
        lat, _ = self._latencies()
        return {
            "messages_sent": self.sent,
            "messages_delivered": self.delivered,
            "messages_dropped": self.dropped,
            "message_latency_mean_s": float(lat.mean()) if len(lat) else math.nan,
        }

    def summary(self) -> pd.DataFrame:
        """Per message type (:func:`message_summary`)."""
        cols = ["sent", "delivered", "dropped", "in_flight", "latency_mean_s", "latency_p95_s", "latency_max_s"]
        lat_all, codes = self._latencies()
        rows = {}
        for i, (mtype, (sent, delivered, dropped, in_flight)) in enumerate(self.counts.items()):
            lat = lat_all[codes == i]
            rows[mtype] = {
                "sent": sent,
                "delivered": delivered,
                "dropped": dropped,
                "in_flight": in_flight,
                "latency_mean_s": float(lat.mean()) if len(lat) else math.nan,
                "latency_p95_s": float(np.percentile(lat, 95)) if len(lat) else math.nan,
                "latency_max_s": float(lat.max()) if len(lat) else math.nan,
            }
        rows = dict(sorted(rows.items(), key=lambda kv: kv[0]))
        out = pd.DataFrame.from_dict(rows, orient="index", columns=cols)
        out.index.name = "type"
        return out


def message_summary(messages: pd.DataFrame | MessageWindow, warmup_s: float, until_s: float) -> pd.DataFrame:
    """Per message type, over transmissions sent in the window: counts and latency (s).

    Columns: ``sent``, ``delivered``, ``dropped``, ``in_flight`` (not delivered by the
    end), ``latency_mean_s``, ``latency_p95_s``, ``latency_max_s``. ``messages`` is the
    table or a :class:`MessageWindow` of it (over the same window).
    """
    if isinstance(messages, MessageWindow):
        return messages.summary()
    return MessageWindow.of(messages, warmup_s, until_s).summary()


def message_kpis(messages: pd.DataFrame | MessageWindow, warmup_s: float, until_s: float) -> dict[str, Any]:
    """Totals over transmissions sent in the window (``messages``: the table or a
    :class:`MessageWindow` of it)."""
    if isinstance(messages, MessageWindow):
        return messages.kpis()
    return MessageWindow.of(messages, warmup_s, until_s).kpis()


def fault_kpis(faults: pd.DataFrame, warmup_s: float, until_s: float) -> dict[str, Any]:
    """Injected faults that started in the window: how many, how many the control system
    detected (an alarm while the fault was in effect), and the mean time to detect (s)."""
    if faults.empty:
        return {"faults_injected": 0, "faults_detected": 0, "fault_detect_mean_s": math.nan}
    start = faults["start_s"].to_numpy(dtype=float)
    win = faults[(start >= warmup_s) & (start < until_s)]
    detected = win["detected_s"].to_numpy(dtype=float)
    ok = ~np.isnan(detected)
    delay = detected[ok] - win["start_s"].to_numpy(dtype=float)[ok]
    return {
        "faults_injected": len(win),
        "faults_detected": int(ok.sum()),
        "fault_detect_mean_s": float(delay.mean()) if len(delay) else math.nan,
    }

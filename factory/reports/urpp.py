"""The URPP's KPIs (``urpp_*``), from its table (``urpp.parquet``, ``RunResult.urpp``).

A run with a ``[urpp]`` table hands over one tidy table of what its URPP did, one row
per record (docs/results.md):

=================  ==========================================================================
``record``         ``cycle`` (a control cycle), ``message`` (a message of its network),
                   ``detection`` (a node declared faulty by the diagnosis) or
                   ``reconfiguration`` (a change of the mapping)
``id``             the cycle's request, the message's id, the detection's diagnosis round, the
                   reconfiguration's task version (-1: none)
``node``           the message's sender, the node declared or reconfigured (-1: none)
``time_s``         when it began: the cycle's start, the message's send, the first verdict, the
                   verdict a reconfiguration follows, s
``latency_s``      the cycle's latency; the message's (NaN: not delivered); from the fault's
                   onset until every fault-free node declared it (NaN: a false accusation, or
                   not agreed by the end); from the verdict until the new mapping took effect, s
``outcome``        a cycle's ``agreed-correct``, ``agreed-wrong``, ``no-majority`` or
                   ``deadline-miss``; a message's ``delivered``, ``lost`` or ``in-flight``; a
                   detection's ``fault`` or ``false-accusation``; a reconfiguration's action
                   (``remap``, ``degrade``, ``no-degrade``, ``restore``, ``release``)
=================  ==========================================================================

:func:`urpp_kpis` counts the cycles and messages that began in the observation window
(``time_s >= warmup_s``) and every detection and reconfiguration of the run.

>>> import math
>>> import pandas as pd
>>> t = pd.DataFrame({
...     "record": ["cycle", "cycle", "message", "detection"],
...     "id": [0, 1, 0, 1], "node": [-1, -1, 2, 3],
...     "time_s": [5.0, 20.0, 20.0, 30.0], "latency_s": [0.001, 0.002, 0.0005, 4.0],
...     "outcome": ["agreed-correct", "no-majority", "delivered", "fault"],
... })
>>> k = urpp_kpis(t, warmup_s=10.0)
>>> k["urpp_cycles"], k["urpp_no_majority"], k["urpp_detections"], k["urpp_detection_latency_mean_s"]
(1, 1, 1, 4.0)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["URPP_KPIS", "URPP_RECORDS", "urpp_kpis"]

#: The record kinds of the URPP table.
URPP_RECORDS = ("cycle", "message", "detection", "reconfiguration")

#: The KPIs a run with a URPP reports, in order.
URPP_KPIS = (
    "urpp_cycles",
    "urpp_agreed_correct",
    "urpp_agreed_wrong",
    "urpp_no_majority",
    "urpp_deadline_miss",
    "urpp_latency_p50_s",
    "urpp_latency_p99_s",
    "urpp_network_latency_p50_s",
    "urpp_network_latency_p99_s",
    "urpp_detections",
    "urpp_false_accusations",
    "urpp_reconfigurations",
    "urpp_detection_latency_mean_s",
    "urpp_reconfiguration_mean_s",
)


def _percentile(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else math.nan


def _finite_mean(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.mean(finite)) if len(finite) else math.nan


def urpp_kpis(urpp: pd.DataFrame, warmup_s: float) -> dict[str, Any]:
    """The ``urpp_*`` KPIs (:data:`URPP_KPIS`) of a URPP table (see the module docstring).

    Cycles and network messages count from ``warmup_s`` (s) on; detections and
    reconfigurations over the whole run. Latencies are in seconds; a percentile or
    mean over nothing is NaN.
    """
    record = urpp["record"].to_numpy()
    time_s = urpp["time_s"].to_numpy(dtype=float)
    latency = urpp["latency_s"].to_numpy(dtype=float)
    outcome = urpp["outcome"].to_numpy()
    cycles = (record == "cycle") & (time_s >= warmup_s)
    cycle_latency = latency[cycles]
    cycle_latency = cycle_latency[np.isfinite(cycle_latency)]
    net = latency[(record == "message") & (time_s >= warmup_s) & (outcome == "delivered")]
    detections = record == "detection"
    reconfigurations = record == "reconfiguration"

    def count(kind: str) -> int:
        return int((cycles & (outcome == kind)).sum())

    return {
        "urpp_cycles": int(cycles.sum()),
        "urpp_agreed_correct": count("agreed-correct"),
        "urpp_agreed_wrong": count("agreed-wrong"),
        "urpp_no_majority": count("no-majority"),
        "urpp_deadline_miss": count("deadline-miss"),
        "urpp_latency_p50_s": _percentile(cycle_latency, 50),
        "urpp_latency_p99_s": _percentile(cycle_latency, 99),
        "urpp_network_latency_p50_s": _percentile(net, 50),
        "urpp_network_latency_p99_s": _percentile(net, 99),
        "urpp_detections": int(detections.sum()),
        "urpp_false_accusations": int((detections & (outcome == "false-accusation")).sum()),
        "urpp_reconfigurations": int(reconfigurations.sum()),
        "urpp_detection_latency_mean_s": _finite_mean(latency[detections]),
        "urpp_reconfiguration_mean_s": _finite_mean(latency[reconfigurations]),
    }

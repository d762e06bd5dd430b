"""Run one (design point, replication) and turn its :class:`~factory.RunResult` into one row.

:func:`run_replication` is what the workers execute (in-process, in a spawned
process of a local pool, or on a Dask worker): it takes a picklable
:class:`Task` and returns a plain ``dict`` of Python scalars. An exception
raised by the model is caught and reported in the row (``status = "failed"``);
the parent process decides about retries and writes the result store.
"""

from __future__ import annotations

import logging
import math
import signal
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..network.transport import Transport
from .spec import Campaign, Condition, DesignPoint, render_value

__all__ = ["FIXED_COLUMNS", "Task", "failed_row", "run_replication", "task_for", "worker_init"]

log = logging.getLogger(__name__)

#: The leading columns of every row, before the factors and the KPIs.
FIXED_COLUMNS = ("point", "point_index", "fault_set")
#: The columns between the factors and the KPIs.
RUN_COLUMNS = ("replication", "seed", "status", "error", "attempts", "wall_s", "digest")


@dataclass(frozen=True)
class Task:
    """Everything a worker needs to run one replication (picklable)."""

    point: str
    point_index: int
    fault_set: str
    factors: tuple[tuple[str, Any], ...]
    replication: int
    seed: int
    scenario_path: str
    until_s: float | None
    warmup_s: float | None
    overrides: tuple[str, ...]
    faults: tuple[dict[str, Any], ...]
    mission: tuple[Condition, ...]
    #: The transport of the run's messages (picklable: shipped to the worker).
    bus: Transport | str = "local"

    @property
    def key(self) -> tuple[int, int]:
        """``(point_index, replication)``."""
        return (self.point_index, self.replication)


def task_for(campaign: Campaign, point: DesignPoint, replication: int, bus: Transport | str = "local") -> Task:
    """The task of ``point`` at replication ``replication`` of ``campaign``, its messages over ``bus``."""
    return Task(
        point=point.name,
        point_index=point.index,
        fault_set=point.fault_set,
        factors=tuple((k, _cell(v)) for k, v in point.factors.items()),
        replication=replication,
        seed=campaign.seed_of(replication),
        scenario_path=campaign.scenario_path,
        until_s=campaign.until_s,
        warmup_s=campaign.warmup_s,
        overrides=point.overrides,
        faults=point.faults,
        mission=campaign.mission,
        bus=bus,
    )


def _cell(value: Any) -> Any:
    """A factor value as a table cell: scalars as they are, lists and tables as TOML text."""
    return value if isinstance(value, str | int | float | bool) else render_value(value)


def worker_init() -> None:
    """Initializer of pool workers: Ctrl-C is the parent's business."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _head(task: Task, status: str, error: str, wall_s: float, digest: str) -> dict[str, Any]:
    row: dict[str, Any] = {"point": task.point, "point_index": task.point_index, "fault_set": task.fault_set}
    row.update(dict(task.factors))
    row.update(
        {
            "replication": task.replication,
            "seed": task.seed,
            "status": status,
            "error": error,
            "attempts": 1,
            "wall_s": wall_s,
            "digest": digest,
        }
    )
    return row


def failed_row(task: Task, error: str, attempts: int, wall_s: float = math.nan) -> dict[str, Any]:
    """The row of a replication that did not produce a result."""
    row = _head(task, "failed", error, wall_s, "")
    row["attempts"] = attempts
    row["down_minutes"] = math.nan
    row["mission"] = None
    return row


def _scalar(value: Any) -> Any:
    if isinstance(value, np.generic):
        value = value.item()
    return value if isinstance(value, bool | int | float | str) else None


def mission_of(conditions: tuple[Condition, ...], values: Mapping[str, Any]) -> bool | None:
    """True when every condition holds; None without conditions or with a missing KPI."""
    if not conditions:
        return None
    verdicts = [c.holds(values.get(c.kpi)) for c in conditions]
    if any(v is None for v in verdicts):
        return None
    return all(verdicts)


def run_replication(task: Task) -> dict[str, Any]:
    """Run ``task`` with ``factory.run`` (no events kept) and return its row.

    A model error (any ``Exception``) gives a row with ``status = "failed"`` and
    the error text; it is not retried.
    """
    from ..api import run  # the worker imports the model lazily

    t0 = time.perf_counter()
    try:
        res = run(
            task.scenario_path,
            seed=task.seed,
            until=task.until_s,
            warmup=task.warmup_s,
            overrides=list(task.overrides),
            events="none",
            faults=[dict(f) for f in task.faults],
            bus=task.bus,
        )
    except Exception as exc:
        wall = time.perf_counter() - t0
        log.info("replication %s:%d failed: %s", task.point, task.replication, exc)
        return failed_row(task, f"{type(exc).__name__}: {exc}", 1, wall)
    wall = time.perf_counter() - t0
    # the row needs the KPIs only: the result's temporary folder goes now (a pool worker
    # ends with os._exit, which runs no garbage-collection finalizer)
    with res:
        row = _head(task, "ok", "", wall, res.digest())
        for key, value in res.kpis.items():
            v = _scalar(value)
            if v is None or key in row:
                continue
            row[key] = v
    row["mission"] = mission_of(task.mission, row)
    return row

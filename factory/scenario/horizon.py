"""How big a run may get: the checks of a scenario against its horizon.

A run holds its time series (``until / results.interval`` intervals, at most
:data:`MAX_INTERVALS`) and makes its arrivals, failures and recurring faults one by one
(``until`` over each one's mean cycle, at most :data:`MAX_OCCURRENCES`; a source that
waits for room in nodes that hold a finite number of parts goes at the line's pace). Beyond these a
run could neither be held in memory nor finish, so the loader refuses them for the
scenario's ``until`` and ``factory.run`` for the horizon it is given (``--until``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..cells.core.node import DowntimeConfig
from ..cells.stations.source import SourceConfig
from ..config import bound_text
from ..faults.spec import FaultSpec
from ..sim.timeparse import format_duration
from .errors import Key, Problem
from .schema import Scenario

__all__ = [
    "MAX_INTERVALS",
    "MAX_OCCURRENCES",
    "fault_occurrence_problems",
    "horizon_problems",
    "interval_problem",
    "occurrence_problem",
]

#: Most time-series intervals in a run (``until / results.interval``).
MAX_INTERVALS = 10**6
#: Most arrivals of a source, failures of a failure mode or occurrences of a recurring fault in
#: a run, on average (``until`` over the mean cycle): more could not be held or run.
MAX_OCCURRENCES = 10**9


def interval_problem(until_s: float, interval_s: float) -> str | None:
    """Why a time series of ``interval_s`` over ``until_s`` is too long, or ``None``."""
    if until_s / interval_s <= MAX_INTERVALS:
        return None
    most = bound_text(MAX_INTERVALS)
    return (
        f"an interval of {format_duration(interval_s)} over until {format_duration(until_s)} makes more than "
        f"{most} intervals (expected at most {most}: a longer interval or a shorter horizon)"
    )


def horizon_problems(scn: Scenario, until_s: float, *, faults: bool = True) -> list[Problem]:
    """What makes a run of ``scn`` to ``until_s`` (s) too big to hold: a time series of more than
    :data:`MAX_INTERVALS` intervals, or a source, a failure mode or a recurring fault that would
    happen more than :data:`MAX_OCCURRENCES` times on average (``until`` over its mean cycle);
    the scenario's recurring faults only with ``faults``."""
    out: list[Problem] = []
    interval = scn.results.interval
    why = interval_problem(until_s, interval) if interval is not None else None
    if why is not None:
        out.append(Problem(None, None, ("results", "interval"), why))
    nodes = {cfg.name: cfg for _, _, cfg in scn.nodes()}
    for i, src in enumerate(scn.sources):
        if isinstance(src, SourceConfig) and src.interarrival is not None and src.limit is None:
            targets = [nodes[t] for t in src.to.targets if t in nodes]
            if src.on_full == "block" and all(math.isfinite(t.input_capacity()) for t in targets):
                continue  # it waits for room: the line's pace, not the interarrival, sets its arrivals
            why = occurrence_problem("arrivals", until_s, src.interarrival.mean, src.batch)
            if why is not None:
                out.append(Problem("sources", i, ("interarrival",), why))
    for section, i, cfg in scn.nodes():
        if isinstance(cfg, DowntimeConfig):
            for k, mode in enumerate(cfg.failures):
                why = occurrence_problem("failures", until_s, mode.ttf.mean + mode.ttr.mean)
                if why is not None:
                    out.append(Problem(section, i, ("failures", k, "ttf"), why))
    if faults:
        out.extend(fault_occurrence_problems(scn.faults, until_s))
    return out


def fault_occurrence_problems(specs: Sequence[FaultSpec], until_s: float, key: Key = ("faults",)) -> list[Problem]:
    """Recurring faults of ``specs`` (without a ``count``) that would occur too often over ``until_s`` (s)."""
    out: list[Problem] = []
    for i, spec in enumerate(specs):
        if spec.every is not None and spec.count is None:
            why = occurrence_problem("occurrences", until_s, spec.every.mean + spec.duration.mean)
            if why is not None:
                out.append(Problem(None, None, (*key, i, "every"), why))
    return out


def occurrence_problem(what: str, until_s: float, cycle_s: float, per_cycle: int = 1) -> str | None:
    """Why ``per_cycle`` ``what`` every ``cycle_s`` (s, on average) over ``until_s`` (s) are too many, or ``None``."""
    n = until_s / cycle_s * per_cycle if cycle_s > 0 else math.inf
    if n <= MAX_OCCURRENCES:
        return None
    most = bound_text(MAX_OCCURRENCES)
    return (
        f"a mean cycle of {format_duration(cycle_s)} over until {format_duration(until_s)} makes about "
        f"{n:.3g} {what} (expected at most {most}: a longer time, a limit or a shorter horizon)"
    )

"""Campaign files: TOML -> validated, frozen :class:`Campaign` -> design points.

A campaign runs one scenario many times: every *design point* (one value per
factor × one fault set) for ``replications`` seeds. Example::

    [campaign]
    name = "two-machines-crews"       # required; letters, digits, _ . -
    scenario = "../two_machines.toml" # required; relative to the campaign file
    replications = 20                 # required; whole number 1..10,000
    until = "8h"                      # optional horizon (default: the scenario's)
    warmup = "1h"                     # optional end of the warm-up (default: the scenario's)
    seed = 1                          # optional base seed (default: the scenario's seed)
    baseline = "crew=1|none"          # optional baseline point for paired differences
                                      # (default: the first point, index 0)

    [[factors]]                       # optional, repeatable: full factorial
    name = "crew"                     # column name of the factor in the results
    key = "crews.maint.size"          # a scenario override key (as `factory run --set`)
    values = [1, 2]                   # non-empty list of distinct TOML values

    [[fault_sets]]                    # optional, repeatable
    name = "robots"
    faults = [ { kind = "station-breakdown", target = "cells/m*", duration = "10m",
                 every = { dist = "exponential", mean = "2h" } } ]

    [mission]                         # optional: all conditions must hold
    require = [ { kpi = "parts_out", min = 100 }, { kpi = "down_minutes", max = 30 } ]


**Design points.** The points are the product of the factor values (in file
order, the last factor varying fastest) and the fault sets (varying fastest of
all); point 0 takes the first value of every factor and the first fault set.
Without ``[[fault_sets]]`` there is one implicit, empty set named ``none``. A
point is named ``<factor>=<value>,...|<fault set>`` (e.g. ``crew=2|robots``); a
campaign without factors names its points by the fault set alone. Values are
shown as written (strings without quotes, ``true``/``false``, tables and lists
as inline TOML).

**Seeds.** Replication ``r`` (0-based) runs with seed ``seed + r`` at every
design point: common random numbers, so comparisons between points are paired.

**Faults.** Every entry of ``faults`` is passed unchanged to
``factory.run(..., faults=[...])``; it is validated with
``factory.faults.FaultSpec`` when the campaign is loaded, and its target must
match something of the scenario the kind can hit.

**Economics.** A campaign values its runs with the scenario's ``[economics]``
table (docs/scenarios.md); vary its values with factors
(``key = "economics.shifts_per_day"``) to compare, say, one and two shifts.

**Mission.** Each condition names a KPI column of the results (any KPI of
``RunResult.kpis`` or ``down_minutes``) and a ``min`` and/or ``max`` (inclusive).
A replication's ``mission`` is true when all hold, NA when a KPI is missing or
NaN (or the replication failed).

**Validation.** The file's tables are typed configuration models
(:mod:`factory.campaign.schema`, the same machinery as a scenario's): unknown keys,
wrong types, bad durations, duplicate names and counts over their bounds (at most
10,000 replications and 10,000 design points, ...) are refused there; then a missing
scenario file, factor values and design points the scenario rejects (each value and
each design point is loaded with ``factory.scenario.load(path, overrides)``), fault
targets that match nothing of the scenario and a baseline that names no point.
Every problem raises :class:`CampaignError` with one line
``FILE:LINE: field.path: message``. The warm-up must end before the horizon at every
design point (the campaign's ``until``/``warmup`` else the point's scenario values).

This module loads the file; the meaning (:class:`Campaign`, design points) is
:mod:`factory.campaign.design`, the tables and their bounds :mod:`factory.campaign.schema`.
"""

from __future__ import annotations

import hashlib
import os
import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..scenario.check import check_faults
from ..scenario.errors import ScenarioError, format_path
from ..scenario.loader import load as load_scenario
from ..scenario.locate import Path as KeyPath
from ..scenario.locate import locate, nearest_line
from ..scenario.schema import Scenario
from ..scenario.translate import toml_error, translate
from ..sim.timeparse import DurationError, format_duration, parse_duration
from .design import (
    Campaign,
    Condition,
    DesignPoint,
    Factor,
    FaultSet,
    design_points,
    render_value,
    show_point_value,
)
from .errors import CampaignError
from .schema import MAX_HORIZON_S, MAX_REPLICATIONS, RESERVED_COLUMNS, CampaignFile

__all__ = [
    "RESERVED_COLUMNS",
    "Campaign",
    "CampaignError",
    "Condition",
    "DesignPoint",
    "Factor",
    "FaultSet",
    "load_campaign",
    "render_value",
]


class _Doc:
    """The campaign file's text: its name and the line of every key; raises located errors."""

    def __init__(self, file: str, text: str) -> None:
        self.file = file
        self.pos = locate(text)

    def error(self, path: KeyPath, message: str) -> CampaignError:
        return CampaignError(self.file, nearest_line(self.pos, path), format_path(path), message)


def _campaign_error(err: ScenarioError) -> CampaignError:
    return CampaignError(err.file, err.line, err.field, err.message)


def load_campaign(
    path: str | os.PathLike[str], *, replications: int | None = None, until: float | str | None = None
) -> Campaign:
    """Load and validate the campaign file ``path``.

    Args:
        path: the campaign file (TOML).
        replications: replace the file's ``replications`` (``--replications``).
        until: replace the file's ``until``, seconds or a duration (``--until``).

    Raises:
        CampaignError: the first problem found.
    """
    file = str(path)
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise CampaignError(file, 0, "", "no such file (expected a campaign .toml file)") from None
    except IsADirectoryError:
        raise CampaignError(file, 0, "", "is a directory (expected a campaign .toml file)") from None
    except OSError as exc:
        raise CampaignError(file, 0, "", f"cannot read: {exc.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise CampaignError(file, line, "", "not UTF-8 text (expected a TOML file in UTF-8)") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _campaign_error(toml_error(text, file, str(exc))) from None
    doc = _Doc(file, text)
    try:
        spec = CampaignFile.model_validate(raw)
    except ValidationError as exc:
        raise _campaign_error(translate(exc, raw, {}, doc.pos, [], file)) from None
    return _build(doc, raw, spec, Path(path), hashlib.sha256(data).hexdigest(), replications, until)


def _cli_overrides(replications: int | None, until: float | str | None) -> dict[str, Any]:
    """``--replications`` and ``--until``, checked as the file's values are."""
    cli: dict[str, Any] = {}
    if replications is not None:
        if isinstance(replications, bool) or not isinstance(replications, int) or replications < 1:
            raise CampaignError("--replications", 0, "", f"got {replications!r} (expected a whole number >= 1)")
        if replications > MAX_REPLICATIONS:
            raise CampaignError("--replications", 0, "", f"got {replications} (expected at most {MAX_REPLICATIONS})")
        cli["replications"] = replications
    if until is not None:
        try:
            u = parse_duration(until)
        except DurationError as exc:
            raise CampaignError("--until", 0, "", str(exc)) from None
        if not u > 0:
            raise CampaignError("--until", 0, "", f"got {until!r} (expected a duration > 0)")
        if u > MAX_HORIZON_S:
            raise CampaignError("--until", 0, "", f"got {until!r} (expected at most 100 years)")
        cli["until_s"] = u
    return cli


def _build(
    doc: _Doc,
    raw: dict[str, Any],
    spec: CampaignFile,
    path: Path,
    sha256: str,
    replications: int | None,
    until: float | str | None,
) -> Campaign:
    """The campaign of a file whose tables are valid: what needs the scenario is checked here."""
    head = spec.campaign
    cli = _cli_overrides(replications, until)
    reps = cli.get("replications", head.replications)
    until_s = cli.get("until_s", head.until)
    warmup_s = head.warmup

    scn_path = path.parent / head.scenario if not Path(head.scenario).is_absolute() else Path(head.scenario)
    if not scn_path.is_file():
        raise doc.error(("campaign", "scenario"), f"no such file {str(scn_path)!r} (expected a scenario .toml file)")
    try:
        base = load_scenario(scn_path)
    except ScenarioError as err:
        raise _campaign_error(err) from None
    why = _horizon_problem(base, until_s, warmup_s)
    if why:
        raise doc.error(("campaign", "warmup") if head.warmup is not None else ("campaign", "until"), why)
    seed = head.seed if head.seed is not None else int(base.meta.seed)

    loaded: dict[tuple[str, ...], Scenario] = {(): base}
    factors = tuple(Factor(name=f.name, key=f.key, values=tuple(f.values)) for f in spec.factors)
    for i, factor in enumerate(factors):
        for k, value in enumerate(factor.values):
            override = f"{factor.key}={render_value(value)}"
            try:
                loaded[(override,)] = load_scenario(scn_path, [override])
            except ScenarioError as err:
                shown = show_point_value(value)
                raise doc.error(
                    ("factors", i, "values", k), f"{factor.key}={shown} is rejected by the scenario: {_detail(err)}"
                ) from None
    fault_sets = _fault_sets(doc, raw, spec, base)
    mission = tuple(Condition(kpi=c.kpi, min=c.min, max=c.max) for c in spec.mission.require) if spec.mission else ()

    try:
        points = design_points(factors, fault_sets)
    except ValueError as exc:
        raise doc.error(("factors",), str(exc)) from None
    for p in points:
        if p.overrides not in loaded:  # each value was checked alone; now the combination
            try:
                loaded[p.overrides] = load_scenario(scn_path, list(p.overrides))
            except ScenarioError as err:
                raise doc.error(
                    ("factors",), f"design point {p.name!r} is rejected by the scenario: {_detail(err)}"
                ) from None
        why = _horizon_problem(loaded[p.overrides], until_s, warmup_s)
        if why:
            raise doc.error(("factors",), f"design point {p.name!r}: {why}")
    baseline = points[0].name
    if head.baseline is not None:
        baseline = head.baseline
        if baseline not in {p.name for p in points}:
            shown = ", ".join(p.name for p in points[:8]) + (", ..." if len(points) > 8 else "")
            raise doc.error(("campaign", "baseline"), f"no design point {baseline!r} (expected one of: {shown})")
    return Campaign(
        path=doc.file,
        sha256=sha256,
        name=head.name,
        scenario_path=str(scn_path),
        scenario_sha256=base.sha256,
        replications=reps,
        until_s=until_s,
        warmup_s=warmup_s,
        seed=seed,
        baseline=baseline,
        factors=factors,
        fault_sets=fault_sets,
        points=points,
        mission=mission,
        overrides=cli,
    )


def _horizon_problem(scn: Scenario, until_s: float | None, warmup_s: float | None) -> str:
    """What is wrong with the horizon of ``scn`` under the campaign's until/warmup ("" if nothing)."""
    horizon = until_s if until_s is not None else scn.meta.until
    start = warmup_s if warmup_s is not None else scn.meta.warmup
    if start < horizon:
        return ""
    return f"warm-up {format_duration(start)} is not before until {format_duration(horizon)} (expected warmup < until)"


def _detail(err: ScenarioError) -> str:
    if err.file == "--set":
        return f"{err.field}: {err.message}" if err.field else err.message
    return str(err)


def _fault_sets(doc: _Doc, raw: dict[str, Any], spec: CampaignFile, base: Scenario) -> tuple[FaultSet, ...]:
    """The fault sets, their faults as written (passed unchanged to ``factory.run``); every
    fault's target must match something of the scenario that its kind can hit."""
    if spec.fault_sets is None:
        return (FaultSet("none"),)
    out: list[FaultSet] = []
    for i, (table, written) in enumerate(zip(spec.fault_sets, raw["fault_sets"], strict=True)):
        for j, fault in enumerate(table.faults):
            problems = check_faults(base, [fault], ())
            if problems:
                raise doc.error(("fault_sets", i, "faults", j, *problems[0].key[1:]), problems[0].message)
        out.append(FaultSet(name=table.name, faults=tuple(dict(f) for f in written.get("faults", []))))
    return tuple(out)

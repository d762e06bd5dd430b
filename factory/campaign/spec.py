"""Campaign files: TOML -> validated, frozen :class:`Campaign` -> design points.

A campaign runs one scenario many times: every *design point* (one value per
factor × one fault set) for ``replications`` seeds. Example::

    [campaign]
    name = "two-machines-crews"       # required; letters, digits, _ . -
    scenario = "../two_machines.toml" # required; relative to the campaign file
    replications = 20                 # required; whole number >= 1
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

**Validation.** Unknown keys, wrong types, bad durations, a missing scenario
file, duplicate names and factor values the scenario rejects (each value and
each design point is loaded with ``factory.scenario.load(path, overrides)``)
raise :class:`CampaignError` with one line ``FILE:LINE: field.path: message``.
The warm-up must end before the horizon at every design point (the campaign's
``until``/``warmup`` else the point's scenario values).
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import NAME_PATTERN, show_value
from ..faults.spec import FaultSpec
from ..scenario.check import check_faults
from ..scenario.errors import ScenarioError, format_path
from ..scenario.loader import load as load_scenario
from ..scenario.loader import loads as _loads_scenario_text
from ..scenario.loader import parse_override
from ..scenario.locate import Path as KeyPath
from ..scenario.locate import locate, nearest_line
from ..scenario.schema import Scenario
from ..sim.timeparse import DurationError, format_duration, parse_duration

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

#: Columns of the result table that factor names may not take.
RESERVED_COLUMNS = (
    "point",
    "point_index",
    "fault_set",
    "replication",
    "seed",
    "status",
    "error",
    "attempts",
    "wall_s",
    "digest",
    "down_minutes",
    "mission",
)


class CampaignError(ScenarioError):
    """An invalid campaign file, command-line value or result folder.

    ``str(err)`` is ``FILE:LINE: field.path: message``; line 0 means the file as
    a whole. Command-line options (``--until``) are shown without a line.
    """

    def __str__(self) -> str:
        where = self.file if self.file.startswith("-") else f"{self.file}:{self.line}"
        return f"{where}: {self.field}: {self.message}" if self.field else f"{where}: {self.message}"


@dataclass(frozen=True)
class Factor:
    """One factor: a scenario override key and the values it takes."""

    name: str
    key: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class FaultSet:
    """A named list of fault specs (dicts passed unchanged to ``factory.run``)."""

    name: str
    faults: tuple[dict[str, Any], ...] = ()


@dataclass(frozen=True)
class Condition:
    """A mission condition: ``min <= kpis[kpi] <= max`` (either bound optional)."""

    kpi: str
    min: float | None = None
    max: float | None = None

    def holds(self, value: Any) -> bool | None:
        """True or False; None when ``value`` is missing, not a number or NaN."""
        if isinstance(value, bool):
            value = float(value)
        if not isinstance(value, int | float) or math.isnan(value):
            return None
        return (self.min is None or value >= self.min) and (self.max is None or value <= self.max)


@dataclass(frozen=True)
class DesignPoint:
    """One design point: a value per factor and a fault set."""

    index: int
    name: str
    factors: dict[str, Any]
    fault_set: str
    overrides: tuple[str, ...]
    faults: tuple[dict[str, Any], ...]

    def manifest(self) -> dict[str, Any]:
        """The JSON form stored in ``campaign.json``."""
        return {
            "index": self.index,
            "name": self.name,
            "factors": dict(self.factors),
            "fault_set": self.fault_set,
            "overrides": list(self.overrides),
            "faults": [dict(f) for f in self.faults],
        }


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file (times in seconds; ``None`` = the scenario's)."""

    path: str
    sha256: str
    name: str
    scenario_path: str
    scenario_sha256: str
    replications: int
    until_s: float | None
    warmup_s: float | None
    seed: int
    baseline: str
    factors: tuple[Factor, ...]
    fault_sets: tuple[FaultSet, ...]
    points: tuple[DesignPoint, ...]
    mission: tuple[Condition, ...] = ()
    overrides: dict[str, Any] = field(default_factory=dict)

    def seed_of(self, replication: int) -> int:
        """The seed of replication ``replication`` (the same at every design point)."""
        return self.seed + replication

    def point(self, ref: str | int) -> DesignPoint:
        """A design point by name or index (``"3"`` is an index)."""
        if isinstance(ref, int) or ref.strip().isdigit():
            idx = int(ref)
            if 0 <= idx < len(self.points):
                return self.points[idx]
        else:
            for p in self.points:
                if p.name == ref:
                    return p
        names = ", ".join(p.name for p in self.points[:8]) + (", ..." if len(self.points) > 8 else "")
        raise CampaignError(
            "--only", 0, "", f"no design point {ref!r} (expected an index 0..{len(self.points) - 1} or one of: {names})"
        )

    def select(self, only: str | None = None) -> list[tuple[DesignPoint, int]]:
        """The (point, replication) pairs to run: all, or ``POINT:REP`` / ``POINT``."""
        if only is None:
            return [(p, r) for p in self.points for r in range(self.replications)]
        ref, sep, rep = only.rpartition(":")
        if not sep or not rep.strip().isdigit():
            return [(self.point(only), r) for r in range(self.replications)]
        r = int(rep)
        if not 0 <= r < self.replications:
            raise CampaignError("--only", 0, "", f"replication {r} out of range (expected 0..{self.replications - 1})")
        return [(self.point(ref), r)]


def render_value(value: Any) -> str:
    """``value`` as a TOML value (``"x"``, ``2``, ``true``, ``{ a = 1 }``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t") + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(render_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        items = ", ".join(f"{_render_key(str(k))} = {render_value(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def _render_key(key: str) -> str:
    return key if key and all(c.isalnum() or c in "_-" for c in key) else render_value(key)


def _show(value: Any) -> str:
    """A value in a design point name."""
    return value if isinstance(value, str) else render_value(value)


# -- loading -----------------------------------------------------------------
class _Doc:
    """The raw document with its key positions; raises located errors."""

    def __init__(self, file: str, text: str) -> None:
        self.file = file
        self.pos = locate(text)

    def error(self, path: KeyPath, message: str) -> CampaignError:
        return CampaignError(self.file, nearest_line(self.pos, path), format_path(path), message)

    def table(self, value: Any, path: KeyPath, allowed: Sequence[str], required: Sequence[str] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.error(path, f"got {show_value(value)} (expected a table)")
        for key in value:
            if key not in allowed:
                raise self.error((*path, key), f"unknown key (expected one of: {', '.join(allowed)})")
        for key in required:
            if key not in value:
                raise self.error((*path, key), "missing (a required key)")
        return value

    def tables(self, value: Any, path: KeyPath) -> list[Any]:
        if not isinstance(value, list):
            raise self.error(path, f"got {show_value(value)} (expected an array of tables [[{format_path(path)}]])")
        return value

    def name(self, value: Any, path: KeyPath) -> str:
        if not isinstance(value, str):
            raise self.error(path, f"got {show_value(value)} (expected a string)")
        if not NAME_PATTERN.match(value):
            raise self.error(path, f"got {value!r} (expected a name of letters, digits, '_', '.', '-')")
        return value

    def string(self, value: Any, path: KeyPath) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.error(path, f"got {show_value(value)} (expected a non-empty string)")
        return value

    def whole(self, value: Any, path: KeyPath, low: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise self.error(path, f"got {show_value(value)} (expected a whole number >= {low})")
        return value

    def number(self, value: Any, path: KeyPath) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
            raise self.error(path, f"got {show_value(value)} (expected a number)")
        return float(value)

    def duration(self, value: Any, path: KeyPath, positive: bool) -> float:
        try:
            seconds = parse_duration(value)
        except DurationError as exc:
            raise self.error(path, str(exc)) from None
        if seconds < 0 or (positive and seconds == 0):
            raise self.error(path, f"got {show_value(value)} (expected a duration {'>' if positive else '>='} 0)")
        return seconds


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
    except tomllib.TOMLDecodeError:
        try:  # the scenario loader's message for malformed TOML, with its line
            _loads_scenario_text(text, file)
        except ScenarioError as err:
            raise CampaignError(err.file, err.line, err.field, err.message) from None
        raise  # pragma: no cover - both parsers are tomllib
    return _build(_Doc(file, text), raw, Path(path), hashlib.sha256(data).hexdigest(), replications, until)


def _build(
    doc: _Doc,
    raw: dict[str, Any],
    path: Path,
    sha256: str,
    replications: int | None,
    until: float | str | None,
) -> Campaign:
    doc.table(raw, (), ("campaign", "factors", "fault_sets", "mission"), ("campaign",))
    head = doc.table(
        raw["campaign"],
        ("campaign",),
        ("name", "scenario", "replications", "until", "warmup", "seed", "baseline"),
        ("name", "scenario", "replications"),
    )
    name = doc.name(head["name"], ("campaign", "name"))
    reps = doc.whole(head["replications"], ("campaign", "replications"), 1)
    until_s = doc.duration(head["until"], ("campaign", "until"), True) if "until" in head else None
    warmup_s = doc.duration(head["warmup"], ("campaign", "warmup"), False) if "warmup" in head else None
    cli: dict[str, Any] = {}
    if replications is not None:
        if isinstance(replications, bool) or not isinstance(replications, int) or replications < 1:
            raise CampaignError("--replications", 0, "", f"got {replications!r} (expected a whole number >= 1)")
        reps = cli["replications"] = replications
    if until is not None:
        try:
            u = parse_duration(until)
        except DurationError as exc:
            raise CampaignError("--until", 0, "", str(exc)) from None
        if not u > 0:
            raise CampaignError("--until", 0, "", f"got {until!r} (expected a duration > 0)")
        until_s = cli["until_s"] = u

    scn_rel = doc.string(head["scenario"], ("campaign", "scenario"))
    scn_path = (path.parent / scn_rel) if not Path(scn_rel).is_absolute() else Path(scn_rel)
    if not scn_path.is_file():
        raise doc.error(("campaign", "scenario"), f"no such file {str(scn_path)!r} (expected a scenario .toml file)")
    try:
        base = load_scenario(scn_path)
    except ScenarioError as err:
        raise CampaignError(err.file, err.line, err.field, err.message) from None
    horizon_key = ("campaign", "warmup") if "warmup" in head else ("campaign", "until")
    why = _horizon_problem(base, until_s, warmup_s)
    if why:
        raise doc.error(horizon_key, why)
    seed = doc.whole(head["seed"], ("campaign", "seed"), 0) if "seed" in head else int(base.meta.seed)

    loaded: dict[tuple[str, ...], Scenario] = {(): base}
    factors = _factors(doc, raw.get("factors", []), str(scn_path), loaded)
    fault_sets = _fault_sets(doc, raw.get("fault_sets"), base)
    mission = _mission(doc, raw["mission"]) if "mission" in raw else ()

    points = _points(doc, factors, fault_sets, str(scn_path), loaded)
    for p in points:
        why = _horizon_problem(loaded[p.overrides], until_s, warmup_s)
        if why:
            raise doc.error(("factors",), f"design point {p.name!r}: {why}")
    baseline = points[0].name
    if "baseline" in head:
        baseline = doc.string(head["baseline"], ("campaign", "baseline"))
        if baseline not in {p.name for p in points}:
            shown = ", ".join(p.name for p in points[:8]) + (", ..." if len(points) > 8 else "")
            raise doc.error(("campaign", "baseline"), f"no design point {baseline!r} (expected one of: {shown})")
    return Campaign(
        path=doc.file,
        sha256=sha256,
        name=name,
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


def _factors(doc: _Doc, value: Any, scenario: str, loaded: dict[tuple[str, ...], Scenario]) -> tuple[Factor, ...]:
    out: list[Factor] = []
    seen: dict[str, int] = {}
    for i, item in enumerate(doc.tables(value, ("factors",))):
        where: KeyPath = ("factors", i)
        t = doc.table(item, where, ("name", "key", "values"), ("name", "key", "values"))
        name = doc.name(t["name"], (*where, "name"))
        if name in RESERVED_COLUMNS:
            raise doc.error((*where, "name"), f"{name!r} is a column of the results (expected another name)")
        if name in seen:
            raise doc.error((*where, "name"), f"duplicate factor name {name!r} (first at factors[{seen[name]}])")
        seen[name] = i
        key = doc.string(t["key"], (*where, "key"))
        try:
            parse_override(f"{key}=0")
        except ScenarioError as err:
            raise doc.error((*where, "key"), err.message) from None
        values = t["values"]
        if not isinstance(values, list) or not values:
            raise doc.error((*where, "values"), f"got {show_value(values)} (expected a non-empty list of values)")
        shown: dict[str, int] = {}
        for k, v in enumerate(values):
            vpath: KeyPath = (*where, "values", k)
            if not isinstance(v, str | int | float | bool | list | dict):
                raise doc.error(
                    vpath, f"got {type(v).__name__} {v!r} (expected a string, number, boolean, list or table)"
                )
            s = _show(v)
            if s in shown:
                raise doc.error(vpath, f"duplicate value {s} (first at values[{shown[s]}])")
            shown[s] = k
            override = f"{key}={render_value(v)}"
            try:
                loaded[(override,)] = load_scenario(scenario, [override])
            except ScenarioError as err:
                raise doc.error(vpath, f"{key}={s} is rejected by the scenario: {_detail(err)}") from None
        out.append(Factor(name=name, key=key, values=tuple(values)))
    return tuple(out)


def _detail(err: ScenarioError) -> str:
    if err.file == "--set":
        return f"{err.field}: {err.message}" if err.field else err.message
    return str(err)


def _fault_sets(doc: _Doc, value: Any, base: Scenario) -> tuple[FaultSet, ...]:
    if value is None:
        return (FaultSet("none"),)
    items = doc.tables(value, ("fault_sets",))
    if not items:
        raise doc.error(("fault_sets",), "empty (expected at least one [[fault_sets]] table)")
    out: list[FaultSet] = []
    seen: dict[str, int] = {}
    for i, item in enumerate(items):
        where: KeyPath = ("fault_sets", i)
        t = doc.table(item, where, ("name", "faults"), ("name",))
        name = doc.name(t["name"], (*where, "name"))
        if name in seen:
            raise doc.error((*where, "name"), f"duplicate fault set name {name!r} (first at fault_sets[{seen[name]}])")
        seen[name] = i
        faults = t.get("faults", [])
        if not isinstance(faults, list):
            raise doc.error((*where, "faults"), f"got {show_value(faults)} (expected a list of fault tables)")
        for j, entry in enumerate(faults):
            if not isinstance(entry, dict):
                raise doc.error((*where, "faults", j), f"got {show_value(entry)} (expected a fault table)")
            _check_fault(doc, entry, (*where, "faults", j), base)
        out.append(FaultSet(name=name, faults=tuple(dict(f) for f in faults)))
    return tuple(out)


def _check_fault(doc: _Doc, entry: dict[str, Any], where: KeyPath, base: Scenario) -> None:
    """Validate one fault spec with ``factory.faults.FaultSpec`` and its target against the scenario."""
    from pydantic import ValidationError

    try:
        spec = FaultSpec.model_validate(entry)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(p for p in err["loc"] if isinstance(p, str | int))
        raise doc.error((*where, *_existing(entry, loc)), _pydantic_message(err)) from None
    except ScenarioError as err:
        sub = tuple(int(s) if s.isdigit() else s for s in err.field.replace("[", ".").replace("]", "").split(".") if s)
        raise doc.error((*where, *sub), err.message) from None
    problems = check_faults(base, [spec], ())
    if problems:
        raise doc.error((*where, *problems[0].key[1:]), problems[0].message)


def _existing(node: Any, loc: Sequence[str | int]) -> KeyPath:
    out: list[str | int] = []
    for part in loc:
        inside = isinstance(node, dict) and part in node
        if inside or (isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)):
            node = node[part]
            out.append(part)
        elif isinstance(part, str) and isinstance(node, dict):
            out.append(part)  # a missing or unknown key: name it
            break
    return tuple(out)


def _pydantic_message(err: Any) -> str:
    try:  # the scenario loader's wording, for the same kinds of errors
        from ..scenario.translate import pydantic_message

        return pydantic_message(err)[0]
    except Exception:  # pragma: no cover - a pydantic error the loader does not know
        return str(err.get("msg", "invalid"))


def _mission(doc: _Doc, value: Any) -> tuple[Condition, ...]:
    t = doc.table(value, ("mission",), ("require",), ("require",))
    req = t["require"]
    if not isinstance(req, list) or not req:
        raise doc.error(("mission", "require"), f"got {show_value(req)} (expected a non-empty list of conditions)")
    out: list[Condition] = []
    for i, item in enumerate(req):
        where: KeyPath = ("mission", "require", i)
        c = doc.table(item, where, ("kpi", "min", "max"), ("kpi",))
        kpi = doc.string(c["kpi"], (*where, "kpi"))
        low = doc.number(c["min"], (*where, "min")) if "min" in c else None
        high = doc.number(c["max"], (*where, "max")) if "max" in c else None
        if low is None and high is None:
            raise doc.error(where, "no bound (expected min, max or both)")
        if low is not None and high is not None and low > high:
            raise doc.error((*where, "max"), f"got {high:g} (expected a value >= min {low:g})")
        out.append(Condition(kpi=kpi, min=low, max=high))
    return tuple(out)


def _points(
    doc: _Doc,
    factors: tuple[Factor, ...],
    fault_sets: tuple[FaultSet, ...],
    scenario: str,
    loaded: dict[tuple[str, ...], Scenario],
) -> tuple[DesignPoint, ...]:
    points: list[DesignPoint] = []
    names: dict[str, int] = {}
    combos = itertools.product(*(f.values for f in factors), fault_sets) if factors else ((fs,) for fs in fault_sets)
    for index, combo in enumerate(combos):
        *values, fs = combo
        assert isinstance(fs, FaultSet)
        part = ",".join(f"{f.name}={_show(v)}" for f, v in zip(factors, values, strict=True))
        name = f"{part}|{fs.name}" if factors else fs.name
        if name in names:
            raise doc.error(("factors",), f"two design points are named {name!r} (expected distinct values)")
        names[name] = index
        overrides = tuple(f"{f.key}={render_value(v)}" for f, v in zip(factors, values, strict=True))
        if overrides not in loaded:  # each value was checked alone; now the combination
            try:
                loaded[overrides] = load_scenario(scenario, list(overrides))
            except ScenarioError as err:
                raise doc.error(
                    ("factors",), f"design point {name!r} is rejected by the scenario: {_detail(err)}"
                ) from None
        points.append(
            DesignPoint(
                index=index,
                name=name,
                factors={f.name: v for f, v in zip(factors, values, strict=True)},
                fault_set=fs.name,
                overrides=overrides,
                faults=fs.faults,
            )
        )
    return tuple(points)

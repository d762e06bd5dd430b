"""The campaign file's tables as typed configuration models, with their bounds.

The same machinery as a scenario's tables (:class:`factory.config.Config`: frozen,
strict, unknown keys refused; the types of :mod:`factory.config`), so a campaign file's
errors read like a scenario's and are translated into one line by
:func:`factory.scenario.translate.translate`. What needs the scenario (that a factor
value or a design point loads, that a fault's target exists, the warm-up before the
horizon, the baseline names a point) is checked by :func:`factory.campaign.load_campaign`
after these models have validated the file.

Every count has an upper bound checked here (:data:`MAX_REPLICATIONS`,
:data:`MAX_DESIGN_POINTS`, ...), every number is finite; a factor's values are bounded
as the scenario's own values are, since each is loaded with the scenario.

>>> CampaignTable.model_validate({"name": "c", "scenario": "s.toml", "replications": 3}).replications
3
>>> FactorTable.model_validate({"name": "seed", "key": "crews.maint.size", "values": [1]})
Traceback (most recent call last):
...
pydantic_core._pydantic_core.ValidationError: 1 validation error for FactorTable
name
  'seed' is a column of the results (expected another name) ...
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import Field, PlainValidator, WithJsonSchema, field_validator, model_validator

from ..config import (
    MAX_SECONDS,
    MAX_UNITS,
    Config,
    DocType,
    Name,
    PositiveSeconds,
    Seconds,
    Units,
    Whole,
    config_error,
    show_value,
)
from ..config import MAX_SEED as SCENARIO_MAX_SEED
from ..faults.spec import FaultSpec
from ..reports.campaign_report import CAMPAIGN_META_COLUMNS
from ..scenario.errors import ScenarioError
from ..scenario.loader import parse_override
from .design import show_point_value

__all__ = [
    "MAX_BOUND",
    "MAX_CONDITIONS",
    "MAX_DESIGN_POINTS",
    "MAX_FACTORS",
    "MAX_FAULTS",
    "MAX_HORIZON_S",
    "MAX_REPLICATIONS",
    "MAX_SEED",
    "RESERVED_COLUMNS",
    "CampaignFile",
    "CampaignTable",
    "ConditionTable",
    "FactorTable",
    "FaultSetTable",
    "MissionTable",
    "design_point_count",
]

#: Replications per design point, at most.
MAX_REPLICATIONS = MAX_UNITS
#: Design points (factor values x fault sets), at most.
MAX_DESIGN_POINTS = 10_000
#: Factors of a campaign, at most.
MAX_FACTORS = 100
#: Faults of one fault set, at most.
MAX_FAULTS = 10_000
#: Mission conditions, at most.
MAX_CONDITIONS = 1_000
#: The campaign's horizon and warm-up, at most (s): the bound of every duration.
MAX_HORIZON_S = MAX_SECONDS
#: The base seed, at most (every replication's seed, seed + r, is a scenario seed).
MAX_SEED = SCENARIO_MAX_SEED - MAX_UNITS
#: A mission bound, at most this in magnitude.
MAX_BOUND = 10**15

#: Columns of the result table that factor names may not take.
RESERVED_COLUMNS = (*CAMPAIGN_META_COLUMNS, "down_minutes", "mission")


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise config_error(f"got {show_value(value)} (expected a number)")
    v = float(value)
    if not math.isfinite(v):
        raise config_error(f"got {show_value(value)} (expected a finite number)")
    return v


#: A finite number.
Number = Annotated[float, PlainValidator(_number), WithJsonSchema({"type": "number"}), DocType("number")]


def _nonempty_text(value: str) -> str:
    if not value.strip():
        raise config_error(f"got {value!r} (expected a non-empty string)")
    return value


def _array_of_tables(value: Any, section: str) -> Any:
    if not isinstance(value, list):
        raise config_error(f"got {show_value(value)} (expected an array of tables [[{section}]])")
    return value


class CampaignTable(Config):
    """The `[campaign]` table."""

    doc_title = "campaign"

    name: Name = Field(description="Name of the campaign (in the results and the report).")
    scenario: str = Field(description="The scenario file, relative to the campaign file.")
    replications: Units = Field(
        description=f"Replications (seeds) of every design point, at most {MAX_REPLICATIONS:,} (`--replications`)."
    )
    until: PositiveSeconds | None = Field(
        None, description="Horizon of every run, at most 100 years (default: the scenario's; `--until`)."
    )
    warmup: Seconds | None = Field(
        None, description="End of the warm-up, before the horizon at every point (default: the scenario's)."
    )
    seed: Annotated[int, Whole(0, MAX_SEED)] | None = Field(
        None, description="Base seed: replication r runs with seed + r, at most 2^63 - 10^4 (default: the scenario's)."
    )
    baseline: str | None = Field(None, description="The design point the others are compared with (default: point 0).")

    @field_validator("scenario", "baseline")
    @classmethod
    def _nonempty(cls, v: str | None) -> str | None:
        return v if v is None else _nonempty_text(v)


class FactorTable(Config):
    """A `[[factors]]` table: a scenario value the design varies."""

    doc_title = "factor"

    name: Name = Field(description="Column of the factor in the results (not one of the results' own columns).")
    key: str = Field(description="A scenario override key, as `factory run --set` takes (`crews.maint.size`).")
    values: Annotated[list[Any], DocType("list of values")] = Field(
        description="Distinct TOML values (strings, numbers, booleans, lists, tables), each checked by the scenario."
    )

    @field_validator("name")
    @classmethod
    def _not_reserved(cls, v: str) -> str:
        if v in RESERVED_COLUMNS:
            raise config_error(f"{v!r} is a column of the results (expected another name)")
        return v

    @field_validator("key")
    @classmethod
    def _override_key(cls, v: str) -> str:
        _nonempty_text(v)
        try:
            parse_override(f"{v}=0")
        except ScenarioError as err:
            raise config_error(err.message) from None
        return v

    @field_validator("values", mode="before")
    @classmethod
    def _distinct(cls, v: Any) -> Any:
        if not isinstance(v, list) or not v:
            raise config_error(f"got {show_value(v)} (expected a non-empty list of values)")
        shown: dict[str, int] = {}
        for k, value in enumerate(v):
            if not isinstance(value, str | int | float | bool | list | dict):
                raise config_error(
                    f"got {type(value).__name__} {value!r} (expected a string, number, boolean, list or table)",
                    sub=str(k),
                )
            s = show_point_value(value)
            if s in shown:
                raise config_error(f"duplicate value {s} (first at values[{shown[s]}])", sub=str(k))
            shown[s] = k
        return v


class FaultSetTable(Config):
    """A `[[fault_sets]]` table: faults injected on top of the scenario's own."""

    doc_title = "fault set"

    name: Name = Field(description="Name of the fault set (in the design point's name and the results).")
    faults: Annotated[list[FaultSpec], Field(max_length=MAX_FAULTS)] = Field(
        default_factory=list,
        description=f"Faults in the `[[faults]]` format of docs/faults.md, at most {MAX_FAULTS:,}; "
        "`[]` is the fault-free twin of the sets with the same factor values.",
    )

    @field_validator("faults", mode="before")
    @classmethod
    def _list(cls, v: Any) -> Any:
        if not isinstance(v, list):
            raise config_error(f"got {show_value(v)} (expected a list of fault tables)")
        return v


class ConditionTable(Config):
    """A condition of `[mission]`: `min <= KPI <= max` (inclusive, either bound optional)."""

    doc_title = "mission condition"

    kpi: str = Field(description="A KPI of the results (any key of `RunResult.kpis`, or `down_minutes`).")
    min: Annotated[Number, Field(ge=-MAX_BOUND, le=MAX_BOUND)] | None = Field(
        None, description="Lower bound, |min| <= 10^15."
    )
    max: Annotated[Number, Field(ge=-MAX_BOUND, le=MAX_BOUND)] | None = Field(
        None, description="Upper bound, |max| <= 10^15, >= min."
    )

    @field_validator("kpi")
    @classmethod
    def _nonempty(cls, v: str) -> str:
        return _nonempty_text(v)

    @model_validator(mode="after")
    def _bounds(self) -> ConditionTable:
        if self.min is None and self.max is None:
            raise config_error("no bound (expected min, max or both)")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise config_error(f"got {self.max:g} (expected a value >= min {self.min:g})", sub="max")
        return self


class MissionTable(Config):
    """The `[mission]` table: a replication accomplished its mission when all conditions hold."""

    doc_title = "mission"

    require: Annotated[list[ConditionTable], Field(max_length=MAX_CONDITIONS)] = Field(
        description=f"Conditions, at least one, at most {MAX_CONDITIONS:,}."
    )

    @field_validator("require", mode="before")
    @classmethod
    def _nonempty_list(cls, v: Any) -> Any:
        if not isinstance(v, list) or not v:
            raise config_error(f"got {show_value(v)} (expected a non-empty list of conditions)")
        return v


def _distinct(names: list[str], section: str, what: str) -> None:
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in seen:
            raise config_error(
                f"duplicate {what} name {name!r} (first at {section}[{seen[name]}])", sub=f"{section}.{i}.name"
            )
        seen[name] = i


def design_point_count(factors: list[FactorTable], fault_sets: int) -> int:
    """The number of design points: the product of the factors' value counts and the fault sets."""
    return math.prod(len(f.values) for f in factors) * fault_sets


class CampaignFile(Config):
    """A campaign file: `[campaign]`, and optionally `[[factors]]`, `[[fault_sets]]`, `[mission]`."""

    doc_title = "campaign file"

    campaign: CampaignTable = Field(description="What to run and how often.")
    factors: Annotated[list[FactorTable], Field(max_length=MAX_FACTORS)] = Field(
        default_factory=list, description=f"Factors, full factorial, at most {MAX_FACTORS}."
    )
    fault_sets: list[FaultSetTable] | None = Field(
        None, description='Fault sets (default: one empty set named "none").'
    )
    mission: MissionTable | None = Field(None, description="The mission of every replication.")

    @field_validator("factors", mode="before")
    @classmethod
    def _factors(cls, v: Any) -> Any:
        return _array_of_tables(v, "factors")

    @field_validator("fault_sets", mode="before")
    @classmethod
    def _fault_sets(cls, v: Any) -> Any:
        _array_of_tables(v, "fault_sets")
        if not v:
            raise config_error("empty (expected at least one [[fault_sets]] table)")
        return v

    @model_validator(mode="after")
    def _distinct_and_bounded(self) -> CampaignFile:
        _distinct([f.name for f in self.factors], "factors", "factor")
        _distinct([f.name for f in self.fault_sets or []], "fault_sets", "fault set")
        n = design_point_count(self.factors, len(self.fault_sets or [None]))
        if n > MAX_DESIGN_POINTS:
            raise config_error(
                f"{n} design points (factor values x fault sets; expected at most {MAX_DESIGN_POINTS:,})",
                sub="factors" if self.factors else "fault_sets",
            )
        return self

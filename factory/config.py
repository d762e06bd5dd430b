"""Typed, validated configuration shared by every component of factory.

Each component declares its configuration as a frozen pydantic model derived
from :class:`Config`; the scenario loader composes them. Field types carry
their unit: :data:`Seconds` accepts ``"90s"``, ``"5m"``, ``"2h"``, ``"1d"`` or
a number of seconds; :data:`Dist` accepts a distribution table
(``{ dist = "exponential", mean = "5m" }``) or a plain duration (``fixed``).

Validation errors are raised as ``PydanticCustomError`` whose context may carry
``sub`` (a sub-key of the field that is at fault), so the scenario loader can
point at the exact key.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Annotated, Any, ClassVar

from pydantic import (
    BaseModel,
    ConfigDict,
    PlainValidator,
    WithJsonSchema,
    model_validator,
)
from pydantic_core import PydanticCustomError

from .sim.distributions import Distribution, DistributionError, distribution_from_spec
from .sim.timeparse import DurationError, parse_duration

__all__ = [
    "NAME_PATTERN",
    "Config",
    "Count",
    "Dist",
    "DocType",
    "Fraction",
    "Name",
    "Period",
    "PositiveCount",
    "PositiveReal",
    "PositiveSeconds",
    "Probability",
    "Seconds",
    "config_error",
    "show_value",
    "validate_name",
]

#: Names of nodes, crews, calendars, templates and part types.
NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


@dataclass(frozen=True)
class DocType:
    """How a field type is described in docs/scenarios.md: its type and unit."""

    type: str
    unit: str = ""


def config_error(message: str, sub: str | None = None) -> PydanticCustomError:
    """An error with a ready message; ``sub`` names a sub-key at fault."""
    ctx: dict[str, Any] = {"what": message}
    if sub is not None:
        ctx["sub"] = sub
    return PydanticCustomError("factory", "{what}", ctx)


class Config(BaseModel):
    """Base of every component configuration: frozen, unknown keys refused."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True, strict=True)

    #: Short description of the table for docs/scenarios.md.
    doc_title: ClassVar[str] = ""

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            allowed = sorted(f.alias or n for n, f in cls.model_fields.items())
            for key in data:
                if key not in allowed:
                    raise PydanticCustomError(
                        "unknown_key",
                        "unknown key (expected one of: {allowed})",
                        {"key": str(key), "allowed": ", ".join(allowed)},
                    )
        elif not isinstance(data, BaseModel):
            raise config_error(f"got {show_value(data)} (expected a table)")
        return data


def show_value(value: Any) -> str:
    """A short rendering of a scenario value for error messages."""
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


_DURATION_HINT = "a duration such as '90s', '5m', '2h', '1d' or seconds"


def _parse_seconds(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise config_error(f"got {show_value(value)} (expected {_DURATION_HINT})")
    try:
        return parse_duration(value)
    except DurationError as exc:
        raise config_error(str(exc)) from None


def _seconds(value: Any) -> float:
    s = _parse_seconds(value)
    if s < 0:
        raise config_error(f"got {show_value(value)} (expected a duration >= 0)")
    return s


def _positive_seconds(value: Any) -> float:
    s = _parse_seconds(value)
    if not s > 0:
        raise config_error(f"got {show_value(value)} (expected a duration > 0)")
    return s


def _real(value: Any, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise config_error(f"got {show_value(value)} (expected a number{' > 0' if positive else ''})")
    v = float(value)
    if not math.isfinite(v) or (positive and not v > 0):
        raise config_error(f"got {show_value(value)} (expected a finite number{' > 0' if positive else ''})")
    return v


def _fraction(value: Any) -> float:
    v = _real(value, positive=False)
    if not 0.0 < v <= 1.0:
        raise config_error(f"got {show_value(value)} (expected a share in (0, 1])")
    return v


def _period(value: Any) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise config_error(f"got {show_value(value)} (expected [start, end] durations)")
    return _seconds(value[0]), _seconds(value[1])


def _dist(value: Any) -> Distribution:
    if isinstance(value, Distribution):
        return value
    if not isinstance(value, dict | str | int | float) or isinstance(value, bool):
        raise config_error(
            f"got {show_value(value)} (expected a distribution table such as "
            '{ dist = "exponential", mean = "5m" } or a duration)'
        )
    try:
        return distribution_from_spec(value, time=True)
    except DistributionError as exc:
        if isinstance(value, dict):
            raise config_error(exc.message, sub=exc.param) from None
        raise config_error(exc.message) from None


def _probability(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise config_error(f"got {show_value(value)} (expected a probability between 0 and 1)")
    v = float(value)
    if not (0.0 <= v <= 1.0):
        raise config_error(f"got {value!r} (expected a probability between 0 and 1)")
    return v


def _count(value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise config_error(f"got {show_value(value)} (expected a whole number >= {minimum})")
    if value < minimum:
        raise config_error(f"got {value} (expected a whole number >= {minimum})")
    return int(value)


def validate_name(value: Any) -> str:
    """``value`` if it is a valid name (see :data:`NAME_PATTERN`), else a config error."""
    if not isinstance(value, str):
        raise config_error(f"got {show_value(value)} (expected a name)")
    if not NAME_PATTERN.match(value):
        raise config_error(
            f"got {value!r} (expected a name of letters, digits, '_', '-' and '.', starting with a letter or '_')"
        )
    return value


#: A duration in seconds, >= 0 (``"90s"``, ``"5m"``, ``"2h"``, ``"1d"`` or a number).
Seconds = Annotated[
    float,
    PlainValidator(_seconds),
    WithJsonSchema({"type": ["string", "number"]}),
    DocType("duration >= 0", "s"),
]
#: A duration in seconds, > 0.
PositiveSeconds = Annotated[
    float,
    PlainValidator(_positive_seconds),
    WithJsonSchema({"type": ["string", "number"]}),
    DocType("duration > 0", "s"),
]
#: A time distribution (seconds): a table with ``dist`` and its parameters, or a duration.
Dist = Annotated[
    Distribution,
    PlainValidator(_dist),
    WithJsonSchema({"type": ["object", "string", "number"]}),
    DocType("distribution", "s"),
]
#: A number > 0 (lengths in m, speeds in m/s, rates).
PositiveReal = Annotated[
    float,
    PlainValidator(lambda v: _real(v, True)),
    WithJsonSchema({"type": "number"}),
    DocType("number > 0"),
]
#: A share in (0, 1] (an efficiency).
Fraction = Annotated[float, PlainValidator(_fraction), WithJsonSchema({"type": "number"}), DocType("share in (0, 1]")]
#: A [start, end] pair of durations, seconds.
Period = Annotated[
    tuple[float, float],
    PlainValidator(_period),
    WithJsonSchema({"type": "array"}),
    DocType("[start, end]", "s"),
]
#: A probability in [0, 1].
Probability = Annotated[
    float,
    PlainValidator(_probability),
    WithJsonSchema({"type": "number"}),
    DocType("probability in [0, 1]"),
]
#: A whole number >= 0.
Count = Annotated[
    int,
    PlainValidator(lambda v: _count(v, 0)),
    WithJsonSchema({"type": "integer"}),
    DocType("integer >= 0"),
]
#: A whole number >= 1.
PositiveCount = Annotated[
    int,
    PlainValidator(lambda v: _count(v, 1)),
    WithJsonSchema({"type": "integer"}),
    DocType("integer >= 1"),
]
#: A name (``m1``, ``R07``, ``bowl-1``).
Name = Annotated[str, PlainValidator(validate_name), WithJsonSchema({"type": "string"}), DocType("name")]

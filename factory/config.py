"""Typed, validated configuration shared by every component of factory.

Each component declares its configuration as a frozen pydantic model derived
from :class:`Config`; the scenario loader composes them. Field types carry
their unit: :data:`Seconds` accepts ``"90s"``, ``"5m"``, ``"2h"``, ``"1d"`` or
a number of seconds; :data:`Dist` accepts a distribution table
(``{ dist = "exponential", mean = "5m" }``) or a plain duration (``fixed``).

Every input is bounded, so no scenario can make the loader or a run allocate
without limit or compute with infinities: every number is finite, and

========================  ==================================================
:data:`MAX_UNITS`         10,000: things built one by one (servers, crew and
                          operator sizes, parts of a batch, ``repeat``)
:data:`MAX_NODES`         100,000 nodes and computers in a scenario
:data:`MAX_COUNT`         10^9: other counts and sizes (buffer, rack, feeder
                          capacities, limits, bytes, bits)
:data:`MAX_SECONDS`       100 years: every duration, horizon and time
:data:`MAX_REAL`          10^12: other numbers (lengths, speeds, rates, forces)
:data:`MAX_MONEY`         10^15: amounts of money, $
:data:`MAX_NAME_LENGTH`   200 characters of a name
========================  ==================================================

The bounded types (:data:`Count`, :data:`Units`, :data:`PositiveReal`,
:data:`Money`, ...) are built from two pieces of annotated metadata that other
configurations reuse with bounds of their own: :class:`Whole` and :class:`Real`
(``Annotated[int, Whole(1, 100)]``).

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
    GetCoreSchemaHandler,
    GetJsonSchemaHandler,
    PlainValidator,
    WithJsonSchema,
    model_validator,
)
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema, PydanticCustomError, core_schema

from .sim.distributions import Distribution, DistributionError, distribution_from_spec
from .sim.timeparse import MAX_DURATION_S, DurationError, parse_duration

__all__ = [
    "MAX_COUNT",
    "MAX_MONEY",
    "MAX_NAME_LENGTH",
    "MAX_NODES",
    "MAX_REAL",
    "MAX_SECONDS",
    "MAX_SEED",
    "MAX_UNITS",
    "NAME_PATTERN",
    "Config",
    "Count",
    "Dist",
    "DocType",
    "Fraction",
    "Money",
    "Name",
    "NonNegativeMoney",
    "NonNegativeReal",
    "PartsPerMillion",
    "Period",
    "PositiveCount",
    "PositiveMoney",
    "PositiveReal",
    "PositiveSeconds",
    "Probability",
    "Real",
    "Seconds",
    "Seed",
    "SmallCount",
    "Units",
    "Whole",
    "bound_text",
    "config_error",
    "show_value",
    "validate_name",
]

#: Most units built one by one: servers of a station, people in a crew or pool, parts of a batch, ``repeat``.
MAX_UNITS = 10_000
#: Most nodes and computers in a scenario, after templates and repeats.
MAX_NODES = 100_000
#: Most of any other count or size: buffer, rack and feeder capacities, limits, bytes, bits.
MAX_COUNT = 10**9
#: Longest duration, s: 100 years of 365.25 days (horizons, times, distribution parameters).
MAX_SECONDS = MAX_DURATION_S
#: Largest magnitude of other numbers: lengths, speeds, rates, masses, forces.
MAX_REAL = 1e12
#: Largest magnitude of an amount of money, $.
MAX_MONEY = 1e15
#: Largest root seed (a signed 64-bit integer, as the campaign tables store it).
MAX_SEED = 2**63 - 1
#: Longest name, characters.
MAX_NAME_LENGTH = 200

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

    model_config = ConfigDict(
        extra="forbid", frozen=True, populate_by_name=True, strict=True, allow_inf_nan=False, defer_build=True
    )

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
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:50]}... ({len(text)} characters)"


_DURATION_HINT = "a duration such as '90s', '5m', '2h', '1d' or seconds"


def bound_text(x: float) -> str:
    """A bound as messages and docs write it: ``10000``, ``1e9``, ``1e15``, ``0.5``.

    >>> bound_text(10_000), bound_text(10**9), bound_text(-1e15), bound_text(0.5)
    ('10000', '1e9', '-1e15', '0.5')
    """
    if isinstance(x, int):
        digits = str(abs(x))
        if abs(x) >= 10**6 and digits.rstrip("0") == "1":
            return f"{'-' if x < 0 else ''}1e{len(digits) - 1}"
        return str(x)
    if abs(x) >= 1e6 and float(x).is_integer():
        mantissa, exponent = f"{x:e}".split("e")
        return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
    return f"{x:g}"


def _as_float(value: int | float) -> float:
    try:
        return float(value)
    except OverflowError:  # an int beyond the float range
        return math.inf if value > 0 else -math.inf


class Whole:
    """Annotated metadata: a whole number in [``minimum``, ``maximum``].

    ``Annotated[int, Whole(1, 100)]`` is a field type that accepts 1 to 100 (and
    ``3.0`` as 3), refuses anything else with a one-line message that says the
    bound, and documents itself as ``integer in [1, 100]`` in docs/scenarios.md.

    >>> Whole(1, 100)(7), Whole(1, 100).doc
    (7, DocType(type='integer in [1, 100]', unit=''))
    >>> Whole(1, 100)(1e300)
    Traceback (most recent call last):
    pydantic_core._pydantic_core.PydanticCustomError: got 1e+300 (expected a whole number <= 100)
    """

    def __init__(self, minimum: int, maximum: int, unit: str = "") -> None:
        self.minimum = minimum
        self.maximum = maximum
        self.doc = DocType(f"integer in [{bound_text(minimum)}, {bound_text(maximum)}]", unit)

    def __call__(self, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                whole = int(value)
            else:
                raise config_error(f"got {show_value(value)} (expected a whole number >= {self.minimum})")
        else:
            whole = value
        if whole < self.minimum:
            raise config_error(f"got {show_value(value)} (expected a whole number >= {self.minimum})")
        if whole > self.maximum:
            raise config_error(f"got {show_value(value)} (expected a whole number <= {bound_text(self.maximum)})")
        return int(whole)

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> CoreSchema:
        return core_schema.no_info_plain_validator_function(self)

    def __get_pydantic_json_schema__(self, schema: CoreSchema, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        return {"type": "integer", "minimum": self.minimum, "maximum": self.maximum}


class Real:
    """Annotated metadata: a finite number in [``minimum``, ``maximum``] (open ends with ``above``, ``below``).

    ``what`` names it in messages (``a length in mm``), ``noun`` in the docs (default ``what``).

    >>> Real(0.0, 1e12, above=True).doc
    DocType(type='number in (0, 1e12]', unit='')
    >>> Real(0.0, 1e12, above=True)(float("nan"))
    Traceback (most recent call last):
    pydantic_core._pydantic_core.PydanticCustomError: got nan (expected a finite number > 0)
    """

    def __init__(
        self,
        minimum: float,
        maximum: float,
        *,
        above: bool = False,
        below: bool = False,
        what: str = "number",
        unit: str = "",
        noun: str | None = None,
    ) -> None:
        self.minimum = minimum
        self.maximum = maximum
        self.above = above
        self.below = below
        self.what = what
        low = f"({bound_text(minimum)}" if above else f"[{bound_text(minimum)}"
        high = f"{bound_text(maximum)})" if below else f"{bound_text(maximum)}]"
        self.doc = DocType(f"{noun or what} in {low}, {high}", unit)

    def _a(self, finite: bool = False) -> str:
        word = f"finite {self.what}" if finite else self.what
        return f"{'an' if word[0] in 'aeiou' else 'a'} {word}"

    def _low(self) -> str:
        if self.minimum == -self.maximum:
            return ""
        return f" {'>' if self.above else '>='} {bound_text(self.minimum)}"

    def __call__(self, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise config_error(f"got {show_value(value)} (expected {self._a()}{self._low()})")
        v = _as_float(value)
        if not math.isfinite(v):
            raise config_error(f"got {show_value(value)} (expected {self._a(True)}{self._low()})")
        if v < self.minimum or (self.above and v == self.minimum):
            op = ">" if self.above else ">="
            plain = self.what == "number"  # "a finite number > 0", as the messages have always said
            raise config_error(f"got {show_value(value)} (expected {self._a(plain)} {op} {bound_text(self.minimum)})")
        if v > self.maximum or (self.below and v == self.maximum):
            op = "<" if self.below else "<="
            raise config_error(f"got {show_value(value)} (expected {self._a()} {op} {bound_text(self.maximum)})")
        return v

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler) -> CoreSchema:
        return core_schema.no_info_plain_validator_function(self)

    def __get_pydantic_json_schema__(self, schema: CoreSchema, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        return {"type": "number", "minimum": self.minimum, "maximum": self.maximum}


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


def _fraction(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise config_error(f"got {show_value(value)} (expected a number)")
    v = _as_float(value)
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
    v = _as_float(value)
    if not (0.0 <= v <= 1.0):
        raise config_error(f"got {value!r} (expected a probability between 0 and 1)")
    return v


def validate_name(value: Any) -> str:
    """``value`` if it is a valid name (see :data:`NAME_PATTERN`, at most
    :data:`MAX_NAME_LENGTH` characters), else a config error."""
    if not isinstance(value, str):
        raise config_error(f"got {show_value(value)} (expected a name)")
    if not NAME_PATTERN.match(value):
        raise config_error(
            f"got {show_value(value)} (expected a name of letters, digits, '_', '-' and '.', "
            "starting with a letter or '_')"
        )
    if len(value) > MAX_NAME_LENGTH:
        raise config_error(f"got a name of {len(value)} characters (expected at most {MAX_NAME_LENGTH})")
    return value


#: A duration in seconds, 0 to 100 years (``"90s"``, ``"5m"``, ``"2h"``, ``"1d"`` or a number).
Seconds = Annotated[
    float,
    PlainValidator(_seconds),
    WithJsonSchema({"type": ["string", "number"]}),
    DocType("duration in [0, 100 years]", "s"),
]
#: A duration in seconds, > 0 and at most 100 years.
PositiveSeconds = Annotated[
    float,
    PlainValidator(_positive_seconds),
    WithJsonSchema({"type": ["string", "number"]}),
    DocType("duration in (0, 100 years]", "s"),
]
#: A time distribution (seconds): a table with ``dist`` and its parameters, or a duration.
Dist = Annotated[
    Distribution,
    PlainValidator(_dist),
    WithJsonSchema({"type": ["object", "string", "number"]}),
    DocType("distribution", "s"),
]
#: A number > 0 and at most :data:`MAX_REAL` (lengths in m, speeds in m/s, rates).
PositiveReal = Annotated[float, Real(0.0, MAX_REAL, above=True)]
#: A number >= 0 and at most :data:`MAX_REAL` (standard deviations, tolerances, rates that may be 0).
NonNegativeReal = Annotated[float, Real(0.0, MAX_REAL)]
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
#: A whole number from 0 to :data:`MAX_COUNT` (capacities, limits, sizes in bytes or bits).
Count = Annotated[int, Whole(0, MAX_COUNT)]
#: A whole number from 1 to :data:`MAX_COUNT`.
PositiveCount = Annotated[int, Whole(1, MAX_COUNT)]
#: A whole number of units built one by one, 1 to :data:`MAX_UNITS` (servers, crew, parts of a batch).
Units = Annotated[int, Whole(1, MAX_UNITS)]
#: A whole number from 0 to :data:`MAX_UNITS` (retries, spares: a loop or an object per unit).
SmallCount = Annotated[int, Whole(0, MAX_UNITS)]
#: A root seed, 0 to :data:`MAX_SEED`.
Seed = Annotated[int, Whole(0, MAX_SEED)]
#: An amount of money, $, of magnitude at most :data:`MAX_MONEY` (a margin may be negative).
Money = Annotated[float, Real(-MAX_MONEY, MAX_MONEY, what="amount", unit="$")]
#: An amount of money >= 0, $, at most :data:`MAX_MONEY`.
NonNegativeMoney = Annotated[float, Real(0.0, MAX_MONEY, what="amount", unit="$")]
#: An amount of money > 0, $, at most :data:`MAX_MONEY`.
PositiveMoney = Annotated[float, Real(0.0, MAX_MONEY, above=True, what="amount", unit="$")]
#: A rate in parts per million, 0 to 10^6.
PartsPerMillion = Annotated[float, Real(0.0, 1e6, what="rate", unit="ppm")]
#: A name (``m1``, ``R07``, ``bowl-1``), at most :data:`MAX_NAME_LENGTH` characters.
Name = Annotated[str, PlainValidator(validate_name), WithJsonSchema({"type": "string"}), DocType("name")]

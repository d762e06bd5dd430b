"""Durations: ``"90s"``, ``"5m"``, ``"2h"``, ``"1d"``, ``"1h30m"`` or plain seconds.

All simulated time in ``factory`` is in **seconds** (float). Scenario files may
write any duration as a number of seconds or as a string of one or more
``<number><unit>`` terms, with units ``ms``, ``s``, ``m`` (minutes), ``h``,
``d`` and ``w`` (weeks). No duration is longer than :data:`MAX_DURATION_S`
(100 years of 365.25 days): horizons, times and distribution parameters alike.

>>> parse_duration("90s")
90.0
>>> parse_duration("1h30m")
5400.0
>>> parse_duration(2.5)
2.5
>>> format_duration(5400.0)
'1h30m'
"""

from __future__ import annotations

import math
import re

__all__ = ["MAX_DURATION_S", "UNIT_SECONDS", "DurationError", "format_duration", "parse_duration"]

#: The longest duration accepted anywhere, seconds: 100 years of 365.25 days.
MAX_DURATION_S = 100 * 365.25 * 86400.0

#: Seconds per unit accepted in duration strings.
UNIT_SECONDS: dict[str, float] = {
    "ms": 0.001,
    "s": 1.0,
    "m": 60.0,
    "min": 60.0,
    "h": 3600.0,
    "d": 86400.0,
    "w": 604800.0,
}

_TERM = re.compile(r"\s*(\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?\s*(ms|min|s|m|h|d|w)\s*")
_NUMBER = re.compile(r"\s*[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?\s*")


class DurationError(ValueError):
    """A value that is not a valid duration; the message says what was expected."""


def parse_duration(value: object) -> float:
    """Return ``value`` as a number of seconds.

    Accepts ints and floats (seconds), numeric strings (``"12.5"``) and strings
    of unit terms (``"90s"``, ``"5m"``, ``"2h"``, ``"1d"``, ``"1h30m"``,
    ``"250ms"``). Negative durations are allowed only as plain numbers or with a
    leading ``-`` on a unit string; whether they are acceptable is the caller's
    decision. NaN, infinity and durations longer than :data:`MAX_DURATION_S`
    (100 years, either sign) are refused.

    Raises:
        DurationError: when ``value`` is not a duration.
    """
    if isinstance(value, bool):
        raise DurationError(f"got {value!r} (expected a duration such as '90s', '5m', '2h' or seconds)")
    if isinstance(value, int | float):
        try:
            seconds = float(value)
        except OverflowError:  # an int beyond the float range
            seconds = math.inf
    elif isinstance(value, str):
        seconds = _parse_string(value)
    else:
        raise DurationError(
            f"got {type(value).__name__} {value!r} (expected a duration such as '90s', '5m', '2h' or seconds)"
        )
    if not math.isfinite(seconds):
        raise DurationError(f"got {value!r} (expected a finite duration)")
    if abs(seconds) > MAX_DURATION_S:
        raise DurationError(f"got {value!r} (expected a duration of at most 100 years)")
    return seconds


def _parse_string(text: str) -> float:
    s = text.strip()
    if not s:
        raise DurationError("got an empty string (expected a duration such as '90s', '5m', '2h' or seconds)")
    if _NUMBER.fullmatch(s):
        return float(s)
    sign = 1.0
    if s[0] in "+-":
        sign = -1.0 if s[0] == "-" else 1.0
        s = s[1:]
    pos = 0
    total = 0.0
    seen: set[str] = set()
    while pos < len(s):
        m = _TERM.match(s, pos)
        if m is None or m.end() == pos:
            raise DurationError(
                f"got {text!r} (expected a duration such as '90s', '5m', '2h', '1d', '1h30m' or seconds)"
            )
        unit = m.group(2)
        if unit in seen:
            raise DurationError(f"got {text!r}: unit {unit!r} appears twice (expected each unit at most once)")
        seen.add(unit)
        number = float(m.group(0).strip()[: -len(unit)].strip())
        total += number * UNIT_SECONDS[unit]
        pos = m.end()
    return sign * total


def format_duration(seconds: float) -> str:
    """Format seconds compactly (``5400.0 -> '1h30m'``); inverse of :func:`parse_duration`.

    Whole days, hours, minutes and seconds are written as terms; a fractional
    remainder of seconds is written with up to 6 significant digits, so the
    result parses back to within 1e-6 relative error (exactly for whole seconds).
    """
    if not math.isfinite(seconds):
        return str(seconds)
    if seconds == 0:
        return "0s"
    sign = "-" if seconds < 0 else ""
    rest = abs(seconds)
    whole = math.floor(rest)
    frac = rest - whole
    parts = []
    for unit, size in (("d", 86400), ("h", 3600), ("m", 60)):
        n, whole = divmod(whole, size)
        if n:
            parts.append(f"{n}{unit}")
    if whole or frac:
        sec = whole + frac
        parts.append(f"{int(sec)}s" if frac == 0 else f"{sec:.6g}s")
    return sign + "".join(parts)

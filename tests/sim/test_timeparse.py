"""Durations: examples, errors, and round-trip properties."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from factory.sim.timeparse import DurationError, format_duration, parse_duration


@pytest.mark.parametrize(
    ("text", "seconds"),
    [
        ("90s", 90.0),
        ("5m", 300.0),
        ("2h", 7200.0),
        ("1d", 86400.0),
        ("1w", 604800.0),
        ("250ms", 0.25),
        ("1h30m", 5400.0),
        ("1d 2h 3m 4s", 93784.0),
        ("2min", 120.0),
        ("1.5h", 5400.0),
        (".5s", 0.5),
        ("1e3s", 1000.0),
        ("12.5", 12.5),
        (" 7 ", 7.0),
        (3, 3.0),
        (2.5, 2.5),
        ("-5m", -300.0),
    ],
)
def test_examples(text: object, seconds: float) -> None:
    assert parse_duration(text) == seconds


@pytest.mark.parametrize(
    "bad", ["", "5x", "h", "1h1h", "5 m m", "1m-2s", "abc", "nan", "inf", None, True, [1], {"a": 1}]
)
def test_errors_say_what_is_expected(bad: object) -> None:
    with pytest.raises(DurationError, match="expected"):
        parse_duration(bad)


def test_non_finite_numbers_refused() -> None:
    for v in (math.inf, -math.inf, math.nan):
        with pytest.raises(DurationError):
            parse_duration(v)


@given(st.integers(min_value=0, max_value=10**9))
def test_whole_seconds_round_trip_exactly(n: int) -> None:
    assert parse_duration(format_duration(float(n))) == float(n)


@given(st.floats(min_value=0, max_value=1e8, allow_nan=False, allow_infinity=False))
def test_format_round_trips_within_1e_6(x: float) -> None:
    back = parse_duration(format_duration(x))
    assert math.isclose(back, x, rel_tol=1e-6, abs_tol=1e-6)


@given(st.integers(0, 50), st.integers(0, 23), st.integers(0, 59), st.integers(0, 59))
def test_unit_terms_add_up(d: int, h: int, m: int, s: int) -> None:
    text = f"{d}d{h}h{m}m{s}s"
    assert parse_duration(text) == d * 86400 + h * 3600 + m * 60 + s


@given(st.floats(min_value=-1e9, max_value=1e9, allow_nan=False))
def test_numbers_and_numeric_strings_agree(x: float) -> None:
    assert parse_duration(x) == x
    assert parse_duration(repr(x)) == x

"""Bounded inputs: every count, size, duration and amount has a bound, checked at load time.

The corpus ``tests/scenario/bad/bound_*.toml`` checks the line, field and message of
each kind of bound in a file; here: the bounded types themselves, the bounds of the
command line (``--until``, ``--warmup``, ``--set``) and of a run's horizon, and that
the node count is refused before the repeats are made.
"""

from __future__ import annotations

import math
import time
import tracemalloc
from pathlib import Path
from typing import Annotated

import pytest
from pydantic import ValidationError

import factory
from factory.cli import main
from factory.config import (
    MAX_COUNT,
    MAX_MONEY,
    MAX_NODES,
    MAX_SECONDS,
    MAX_UNITS,
    Config,
    Count,
    Money,
    PositiveReal,
    PositiveSeconds,
    Real,
    Seconds,
    Units,
    Whole,
)
from factory.scenario.docgen import _describe
from factory.sim.timeparse import MAX_DURATION_S, DurationError, parse_duration

ROOT = Path(__file__).resolve().parents[2]
TWO = (ROOT / "scenarios" / "two_machines.toml").read_text()


class _Bounded(Config):
    count: Count = 0
    units: Units = 1
    seconds: Seconds = 0.0
    positive: PositiveSeconds = 1.0
    real: PositiveReal = 1.0
    money: Money = 0.0
    percent: Annotated[float, Real(0.0, 100.0, below=True, what="share in %")] = 0.0
    dozen: Annotated[int, Whole(1, 12)] = 1


def _error(**kw: object) -> str:
    with pytest.raises(ValidationError) as err:
        _Bounded.model_validate(kw)
    (e,) = err.value.errors()
    return str(e["msg"])


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("count", MAX_COUNT + 1, "got 1000000001 (expected a whole number <= 1e9)"),
        ("count", 1e300, "got 1e+300 (expected a whole number <= 1e9)"),
        ("count", -1, "got -1 (expected a whole number >= 0)"),
        ("count", 2.5, "got 2.5 (expected a whole number >= 0)"),
        ("count", True, "got true (expected a whole number >= 0)"),
        ("units", MAX_UNITS + 1, "got 10001 (expected a whole number <= 10000)"),
        ("units", 10**400, "(expected a whole number <= 10000)"),
        ("seconds", "5300w", "got '5300w' (expected a duration of at most 100 years)"),
        ("seconds", 1e300, "got 1e+300 (expected a duration of at most 100 years)"),
        ("seconds", 10**400, "(expected a finite duration)"),
        ("seconds", "1e400s", "got '1e400s' (expected a finite duration)"),
        ("positive", math.nan, "got nan (expected a finite duration)"),
        ("real", 1e13, "got 10000000000000.0 (expected a number <= 1e12)"),
        ("real", math.inf, "got inf (expected a finite number > 0)"),
        ("real", 0, "got 0 (expected a finite number > 0)"),
        ("real", 10**400, "(expected a finite number > 0)"),
        ("money", 1e309, "got inf (expected a finite amount)"),
        ("money", -2 * MAX_MONEY, "got -2000000000000000.0 (expected an amount >= -1e15)"),
        ("money", "5", "got '5' (expected an amount)"),
        ("percent", 100.0, "got 100.0 (expected a share in % < 100)"),
        ("dozen", 13, "got 13 (expected a whole number <= 12)"),
    ],
)
def test_bounded_types_say_the_bound(key: str, value: object, message: str) -> None:
    assert message in _error(**{key: value})


def test_bounds_are_inclusive_and_documented() -> None:
    ok = _Bounded.model_validate(
        {
            "count": MAX_COUNT,
            "units": float(MAX_UNITS),
            "seconds": MAX_SECONDS,
            "real": 1e12,
            "money": -MAX_MONEY,
            "percent": 99.5,
            "dozen": 12,
        }
    )
    assert (ok.count, ok.units, ok.seconds, ok.money, ok.dozen) == (MAX_COUNT, MAX_UNITS, MAX_SECONDS, -MAX_MONEY, 12)
    assert isinstance(ok.units, int)
    fields = _Bounded.model_fields
    described = {k: _describe(f.annotation, list(f.metadata))[0] for k, f in fields.items()}
    assert described == {
        "count": "integer in [0, 1e9]",
        "units": "integer in [1, 10000]",
        "seconds": "duration in [0, 100 years]",
        "positive": "duration in (0, 100 years]",
        "real": "number in (0, 1e12]",
        "money": "amount in [-1e15, 1e15]",
        "percent": "share in % in [0, 100)",
        "dozen": "integer in [1, 12]",
    }


def test_durations_are_at_most_100_years() -> None:
    assert MAX_DURATION_S == 100 * 365.25 * 86400
    assert parse_duration("5217w") == 5217 * 604800.0  # 100 years are 5217.75 weeks
    assert parse_duration(-MAX_DURATION_S) == -MAX_DURATION_S
    for bad in ("5218w", 4e9, -4e9, "36525d1s", 10**400):
        with pytest.raises(DurationError, match=r"at most 100 years|finite"):
            parse_duration(bad)


@pytest.fixture
def two(tmp_path: Path) -> Path:
    p = tmp_path / "two.toml"
    p.write_text(TWO)
    return p


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (["--until", "4e9"], "error: --until: got '4e9' (expected a duration of at most 100 years)"),
        (["--until", "6000w"], "error: --until: got '6000w' (expected a duration of at most 100 years)"),
        (["--warmup", "1e10"], "error: --warmup: got '1e10' (expected a duration of at most 100 years)"),
        (
            ["--set", "scenario.until=4000000000"],
            "error: --set: scenario.until: got 4000000000 (expected a duration of at most 100 years)",
        ),
        (
            ["--set", "stations.m1.servers=99999999999999999999"],
            "error: --set: stations[0].servers: got 99999999999999999999 (expected a whole number <= 10000)",
        ),
        (
            ["--set", "stations.m1.buffer=" + "9" * 5000],
            "error: --set: stations[0].buffer: got '"
            + "9" * 49
            + "... (5002 characters) (expected a whole number >= 0)",
        ),
    ],
)
def test_the_command_line_has_the_same_bounds(two: Path, args: list[str], line: str, capsys) -> None:
    assert main(["run", str(two), *args]) == 2
    err = capsys.readouterr().err
    assert err == line + "\n"


def test_a_long_horizon_over_a_short_interval_is_refused_at_run_time(two: Path, capsys) -> None:
    text = TWO.replace("[[sources]]", '[results]\ninterval = "1s"\n\n[[sources]]', 1)
    two.write_text(text)
    line = text.splitlines().index('interval = "1s"') + 1
    assert main(["validate", str(two)]) == 0  # 100 h of 1 s intervals: 360,000
    capsys.readouterr()
    assert main(["run", str(two), "--until", "12d"]) == 2  # 1,036,800 intervals
    assert capsys.readouterr().err == (
        f"error: {two}:{line}: results.interval: an interval of 1s over until 12d makes more than 1e6 intervals "
        "(expected at most 1e6: a longer interval or a shorter horizon)\n"
    )
    with pytest.raises(factory.ScenarioError, match="more than 1e6 intervals"):
        factory.run(factory.load_scenario(two), until="12d")


def test_too_many_nodes_are_refused_before_any_is_made() -> None:
    tables = "".join(f'[[stations]]\nname = "s{k}_"\nprocess = "1s"\nrepeat = 10000\nto = "out"\n' for k in range(11))
    text = f'[scenario]\nname = "big"\nuntil = "1h"\n{tables}[[sinks]]\nname = "out"\n'
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(factory.ScenarioError) as err:
            factory.loads_scenario(text)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert err.value.field == "stations[10].repeat"
    assert err.value.message.endswith(f"(expected at most {MAX_NODES} in a scenario)")
    # 100,000 expanded tables would take hundreds of MB and seconds; the count takes neither
    assert peak < 20 * 2**20 and time.perf_counter() - t0 < 5.0


def test_a_scenario_at_the_bounds_loads(tmp_path: Path) -> None:
    text = TWO.replace("servers = 1", f"servers = {MAX_UNITS}").replace("buffer = 10 ", f"buffer = {MAX_COUNT} ")
    scn = factory.loads_scenario(text)
    m1 = scn.stations[0]
    assert (m1.servers, m1.buffer) == (MAX_UNITS, MAX_COUNT)  # type: ignore[attr-defined]


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("old", "new", "key", "what"),
    [
        # a source that drops what finds no room: every arrival is an event (it used to stall time)
        ('mean = "60s" }', 'mean = 5e-324 }\non_full = "drop"', "sources[0].interarrival", "arrivals"),
        # a failure mode so frequent that simulated time would hardly advance
        (
            'failures = { ttf = { dist = "exponential", mean = "8h" }, ttr = { dist = "exponential", mean = "20m" } }',
            "failures = { ttf = 1e-9, ttr = 1e-9 }",
            "stations[0].failures.ttf",
            "failures",
        ),
    ],
)
def test_what_would_happen_too_often_is_refused(two: Path, old: str, new: str, key: str, what: str, capsys) -> None:
    text = TWO.replace(old, new, 1)
    assert text != TWO, f"{old!r} is not in the shipped two-machine scenario any more"
    two.write_text(text)
    assert main(["run", str(two), "--until", "1h"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {two}:") and f": {key}: " in err, err
    assert f" {what} (expected at most 1e9" in err


def test_a_frequent_source_is_refused_only_for_a_horizon_that_makes_too_many(two: Path, capsys) -> None:
    # into an unbounded queue: every arrival is a part that stays
    two.write_text(TWO.replace('mean = "60s"', 'mean = "1ms"', 1).replace("buffer = 10 ", "# unbounded ", 1))
    assert main(["validate", str(two)]) == 0  # 100 h of 1 ms arrivals: 3.6e8
    capsys.readouterr()
    assert main(["run", str(two), "--until", "20d"]) == 2  # 1.7e9 arrivals
    assert "makes about 1.73e+09 arrivals" in capsys.readouterr().err


def test_a_source_that_waits_for_room_goes_at_the_line_s_pace(two: Path) -> None:
    # a saturated line: the source blocks on m1's finite buffer, so its 1 ns interarrival is harmless
    two.write_text(TWO.replace('mean = "60s"', "mean = 1e-9", 1))
    res = factory.run(two, until="5h", warmup=0, seed=1)
    assert 0 < res.kpis["parts_in"] < 5 * 3600 / 50 * 1.5  # about one per 50 s service


def test_a_recurring_fault_too_frequent_for_the_horizon_is_refused(two: Path) -> None:
    fault = {"kind": "station-breakdown", "target": "cells/m1", "at": 0, "every": 1e-9, "duration": 1e-9}
    with pytest.raises(factory.ScenarioError, match=r"faults\[0\]\.every: .* occurrences \(expected at most 1e9"):
        factory.run(two, until="1h", warmup=0, faults=[fault])
    factory.run(two, until="1h", warmup=0, faults=[{**fault, "every": "10m", "duration": "1m"}])  # an ordinary one runs

"""The headline figures of a benchmark, in one form that ``run_all.py`` collects.

Every benchmark script ends by calling :func:`emit` with its headline figures
(:class:`Result`: the measure, its value and unit, and the target if the issue
sets one). :func:`emit` prints them as the script's last line, ``RESULT`` and a
JSON list, and with ``--json FILE`` (added by :func:`add_json_arg`) writes the
same list to ``FILE``. ``run_all.py`` reads that line back with :func:`parse`
and prints one table of every benchmark. A target is never asserted: a missed
target is a row marked ``no``, not a failure.

>>> r = Result("demo", "ratio a/b", 0.5, "x", target=0.75)
>>> r.met(), r.target_text()
(True, '<= 0.75')
>>> parse("noise\\n" + line([r]))[0] == r
True
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

__all__ = ["PREFIX", "Result", "add_json_arg", "dumps", "emit", "line", "parse"]

#: Start of the line that carries a script's results.
PREFIX = "RESULT "


@dataclass(frozen=True)
class Result:
    """One headline figure of a benchmark.

    ``better`` says which way is good: ``"lower"`` (times, ratios of a cost,
    memory: met when ``value <= target``) or ``"higher"`` (rates, speed-ups:
    met when ``value >= target``). ``target`` is ``None`` where none is set;
    ``value`` is NaN where the measure could not be taken (e.g. a child killed
    above its memory guard; ``note`` says why).
    """

    benchmark: str
    measure: str
    value: float
    unit: str = ""
    target: float | None = None
    better: str = "lower"
    note: str = ""

    def met(self) -> bool | None:
        """Whether the target is met; ``None`` without a target."""
        if self.target is None:
            return None
        if math.isnan(self.value):
            return False
        return self.value <= self.target if self.better == "lower" else self.value >= self.target

    def target_text(self) -> str:
        """The target as text, e.g. ``<= 0.75``, or ``-``."""
        if self.target is None:
            return "-"
        return f"{'<=' if self.better == 'lower' else '>='} {self.target:g}"


def dumps(results: list[Result], indent: int | None = None) -> str:
    """``results`` as a JSON list of objects (a missing value is ``null``)."""
    rows = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(r).items()} for r in results]
    return json.dumps(rows, indent=indent)


def _from_row(row: dict[str, Any]) -> Result:
    value = row.get("value")
    return Result(
        benchmark=str(row["benchmark"]),
        measure=str(row["measure"]),
        value=math.nan if value is None else float(value),
        unit=str(row.get("unit", "")),
        target=None if row.get("target") is None else float(row["target"]),
        better=str(row.get("better", "lower")),
        note=str(row.get("note", "")),
    )


def line(results: list[Result]) -> str:
    """The ``RESULT [...]`` line of ``results``."""
    return PREFIX + dumps(results)


def parse(text: str) -> list[Result]:
    """Every result on the ``RESULT`` lines of a script's output (the last such line wins per measure)."""
    found: dict[tuple[str, str], Result] = {}
    for raw in text.splitlines():
        if raw.startswith(PREFIX):
            for row in json.loads(raw[len(PREFIX) :]):
                r = _from_row(row)
                found[(r.benchmark, r.measure)] = r
    return list(found.values())


def add_json_arg(parser: argparse.ArgumentParser) -> None:
    """Add ``--json FILE`` (write the headline results to FILE as JSON) to ``parser``."""
    parser.add_argument("--json", metavar="FILE", type=Path, help="also write the headline results to FILE (JSON)")


def emit(results: list[Result], path: Path | None = None) -> None:
    """Print the ``RESULT`` line (last line of the output) and write ``path`` if given."""
    if path is not None:
        path.write_text(dumps(results) + "\n", encoding="utf-8")
    print(line(results), flush=True)

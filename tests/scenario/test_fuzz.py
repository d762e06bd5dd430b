"""Fuzz the loader and a short run with mutated copies of the shipped scenarios.

A seeded mutator (one :class:`random.Random` per case, never the global state) takes
every shipped scenario (``scenarios/*.toml``) and the Bandit line's data files
(``scenarios/bandit/``) and replaces values (huge, negative, zero, NaN and infinity
spellings, wrong types, long strings), deletes, swaps and repeats lines and drops in
stray characters. Each case runs ``factory validate`` on the mutated copy and, when
it validates, a short ``factory run``, each in a process of its own with a 60 s wall
limit and a 2 GiB address space (``tests/scenario/fork_server.py`` forks them from
one interpreter that imported ``factory`` once). The only acceptable outcomes are
success (exit 0, no traceback or warning) and the one-line error (exit 2, one stderr line that
starts with ``error: ``).

``FACTORY_FUZZ_CASES`` (default :data:`CASES`) and ``FACTORY_FUZZ_SEED`` change how
many cases run and from which seed, to hunt for more.
"""

from __future__ import annotations

import csv
import io
import json
import os
import random
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
SERVER = Path(__file__).resolve().parent / "fork_server.py"

#: Cases of the default run (about 40 s on the 2-core reference machine, the fork server included).
CASES = int(os.environ.get("FACTORY_FUZZ_CASES", "200"))
#: Seed of the mutator.
SEED = int(os.environ.get("FACTORY_FUZZ_SEED", "14"))
#: Horizon of the short run of a case that validates.
RUN_UNTIL = "5m"

#: Scenario that reads each data file.
DATA_FILES = {
    "bandit/bom.csv": "bandit.toml",
    "bandit/machine_files.csv": "bandit.toml",
    "bandit/process_plan.csv": "bandit.toml",
    "bandit/variants.toml": "bandit.toml",
}

#: Numbers written in place of a TOML value: huge, tiny, negative, zero, NaN and infinity spellings.
NUMBERS = (
    "99999999999999999999",
    "-99999999999999999999",
    "9" * 5000,
    "9223372036854775808",
    "4294967296",
    "1000000001",
    "10001",
    "1e309",
    "-1e309",
    "1e300",
    "-1e300",
    "1e16",
    "1e12",
    "nan",
    "+nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "0.0",
    "-0.0",
    "5e-324",
    "1e-300",
    "1e-9",
    "1",
    "2.5",
)
#: Durations written in place of a TOML value.
DURATIONS = (
    '"nan"',
    '"inf"',
    '"-inf"',
    '"1e309"',
    '"1e400s"',
    '"99999999999999999999d"',
    '"1e300w"',
    '"5300w"',
    '"1e-300s"',
    '"0s"',
    '"0ms"',
    '"-5m"',
    '"1h1h"',
)
#: Other values: wrong types, long strings, tables.
OTHERS = (
    '""',
    '"x"',
    '"' + "x" * 5000 + '"',
    '"{i"',
    '"R{i:99999999d}"',
    "true",
    "false",
    "[]",
    '["a", "a"]',
    "[1e309]",
    "{}",
    '{ dist = "fixed", value = "nan" }',
    '{ dist = "exponential", mean = "1e-300s" }',
    '{ dist = "weibull", shape = 1e-300, scale = "1h" }',
    '{ dist = "lognormal", mean = 5e-324, sd = "1h" }',
    "{ count = 99999999999999999999 }",
    "1979-05-27T07:32:00Z",
)
#: Every value written in place of a TOML value.
TOML_VALUES = NUMBERS + DURATIONS + OTHERS
#: Values written in place of a CSV cell.
CSV_VALUES = (
    "99999999999999999999",
    "1000000001",
    "1e309",
    "-1e309",
    "1e300",
    "nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "5e-324",
    "",
    "x",
    "x" * 5000,
    "9" * 5000,
    "yes",
    "2.5",
    "a,b",
)
#: Characters and fragments dropped into a file.
STRAY = ("[", "]", "{", "}", '"', "'", "=", ",", "#", "\\", "\x00", "\n", ".", "é", "\ufeff", "\t", " = 1", "\udcff")

_TOKEN = re.compile(
    r"\"(?:[^\"\\\n]|\\.)*\"|'[^'\n]*'|(?P<comment>#.*$)|[-+]?(?:inf|nan)\b|[-+]?\d[\d_]*(?:\.\d+)?(?:[eE][-+]?\d+)?|\btrue\b|\bfalse\b"
)


@dataclass(frozen=True)
class Case:
    """A mutated file: which one, how, and the scenario that reads it."""

    index: int
    file: str
    scenario: str
    text: str
    what: tuple[str, ...]


def _lines(text: str) -> list[str]:
    return text.split("\n")


def _content(lines: list[str]) -> list[int]:
    """Indices of lines that are neither blank nor comments."""
    return [i for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]


_DURATION = re.compile(r'^"[-+]?[\d.]+(ms|s|m|min|h|d|w)"$')


def _value_for(rng: random.Random, token: str) -> str:
    """A value to write in place of ``token``: mostly of its own kind (number, duration, other)."""
    if token[0] not in "\"'tf":
        groups = (NUMBERS, DURATIONS, OTHERS), (75, 15, 10)
    elif _DURATION.match(token):
        groups = (DURATIONS, NUMBERS, OTHERS), (55, 35, 10)
    else:
        groups = (OTHERS, NUMBERS, DURATIONS), (50, 25, 25)
    return rng.choice(rng.choices(groups[0], weights=groups[1])[0])


def _replace_toml(rng: random.Random, lines: list[str]) -> str:
    i = rng.choice([k for k in _content(lines) if "=" in lines[k] or _TOKEN.search(lines[k])])
    line = lines[i]
    eq = line.find("=")
    tokens: list[re.Match[str]] = []
    for m in _TOKEN.finditer(line):
        if m.group("comment") is not None:
            break
        if m.start() > eq:
            tokens.append(m)
    if tokens and (eq < 0 or rng.random() < 0.8):
        m = rng.choice(tokens)
        value = _value_for(rng, m.group(0))
        lines[i] = line[: m.start()] + value + line[m.end() :]
        return f"line {i + 1}: {m.group(0)[:40]!r} -> {value[:40]!r}"
    value = rng.choice(TOML_VALUES)
    if eq < 0:
        lines[i] = value
    else:
        lines[i] = line[: eq + 1] + " " + value
    return f"line {i + 1}: value of {line[:40]!r} -> {value[:40]!r}"


def _replace_csv(rng: random.Random, lines: list[str]) -> str:
    i = rng.choice(_content(lines))
    row = next(csv.reader([lines[i]]))
    if not row:
        return "no cells"
    col = rng.randrange(len(row))
    value = rng.choice(CSV_VALUES)
    old, row[col] = row[col], value
    buf = io.StringIO()
    csv.writer(buf, lineterminator="").writerow(row)
    lines[i] = buf.getvalue()
    return f"line {i + 1} cell {col}: {old[:40]!r} -> {value[:40]!r}"


def _mutate(rng: random.Random, text: str, is_csv: bool) -> tuple[str, str]:
    lines = _lines(text)
    content = _content(lines) or [0]
    op = rng.choices(("replace", "delete", "swap", "repeat", "stray"), weights=(70, 9, 7, 4, 10))[0]
    if op == "replace":
        what = (_replace_csv if is_csv else _replace_toml)(rng, lines)
    elif op == "delete":
        i = rng.choice(content)
        what = f"line {i + 1} deleted"
        del lines[i]
    elif op == "swap":
        i, j = rng.choice(content), rng.choice(content)
        lines[i], lines[j] = lines[j], lines[i]
        what = f"lines {i + 1} and {j + 1} swapped"
    elif op == "repeat":
        i = rng.choice(content)
        lines.insert(i, lines[i])
        what = f"line {i + 1} repeated"
    else:
        i = rng.choice(content)
        col = rng.randrange(len(lines[i]) + 1)
        ch = rng.choice(STRAY)
        lines[i] = lines[i][:col] + ch + lines[i][col:]
        what = f"line {i + 1} column {col + 1}: {ch!r} inserted"
    return "\n".join(lines), f"{op}: {what}"


def _files() -> list[tuple[str, str, float]]:
    """(file, scenario that reads it, weight) of every file the mutator changes."""
    out = [(p.name, p.name, 1.0) for p in sorted(SCENARIOS.glob("*.toml"))]
    out += [(f, s, 0.5) for f, s in DATA_FILES.items()]
    return out


def cases(n: int, seed: int = SEED) -> Iterator[Case]:
    """The first ``n`` cases of the mutator seeded with ``seed`` (deterministic)."""
    files = _files()
    texts = {f: (SCENARIOS / f).read_text(encoding="utf-8") for f, _, _ in files}
    for index in range(n):
        rng = random.Random(f"{seed}:{index}")
        file, scenario, _ = rng.choices(files, weights=[w for _, _, w in files])[0]
        text = texts[file]
        what: list[str] = []
        for _ in range(rng.choices((1, 2, 3), weights=(80, 15, 5))[0]):
            text, w = _mutate(rng, text, file.endswith(".csv"))
            what.append(w)
        yield Case(index, file, scenario, text, tuple(what))


class ForkServer:
    """The client side of ``fork_server.py``."""

    def __init__(self) -> None:
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, str(SERVER)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
            cwd=str(ROOT),
        )
        assert self._read() == {"ready": True}

    def _read(self) -> dict[str, Any]:
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the fork server stopped (exit {self.proc.wait()})")
        out: dict[str, Any] = json.loads(line)
        return out

    def run(self, argv: list[str], cwd: Path) -> dict[str, Any]:
        assert self.proc.stdin is not None
        self.proc.stdin.write(json.dumps({"argv": argv, "cwd": str(cwd)}) + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=30)


@pytest.fixture(scope="module")
def server() -> Iterator[ForkServer]:
    s = ForkServer()
    try:
        yield s
    finally:
        s.close()


def verdict(out: dict[str, Any]) -> str | None:
    """``None`` if the outcome is acceptable, else what is wrong with it."""
    err: str = out["stderr"]
    lines = err.splitlines()
    if out["timeout"]:
        return "no answer within the wall limit"
    if out["signal"] is not None:
        return f"killed by signal {out['signal']}"
    if "Traceback" in err:
        return "a traceback"
    if out["rc"] == 0:
        return "a warning (overflow, division by zero, ...)" if "Warning:" in err else None
    if out["rc"] != 2:
        return f"exit {out['rc']}"
    if len(lines) != 1 or not lines[0].startswith("error: "):
        return f"exit 2 with {len(lines)} stderr lines (expected one line 'error: ...')"
    return None


def _workdir(tmp: Path, case: Case) -> Path:
    work = tmp / f"case{case.index}"
    shutil.copytree(SCENARIOS, work, ignore=shutil.ignore_patterns("campaigns"))
    (work / case.file).write_bytes(case.text.encode("utf-8", "surrogateescape"))
    return work


def run_case(server: ForkServer, case: Case, tmp: Path) -> str | None:
    """Validate the mutated scenario and, if valid, run it shortly; a failure's description or ``None``."""
    work = _workdir(tmp, case)
    try:
        steps = (
            ["validate", case.scenario],
            ["run", case.scenario, "--until", RUN_UNTIL, "--warmup", "0", "--out", "out"],
        )
        for argv in steps:
            out = server.run(argv, work)
            bad = verdict(out)
            if bad is not None:
                tail = "\n    ".join(out["stderr"].splitlines()[-6:])
                return (
                    f"case {case.index} ({case.file}: {'; '.join(case.what)}): factory {' '.join(argv)}: "
                    f"{bad}\n    {tail}"
                )
            if out["rc"] != 0:
                return None
        return None
    finally:
        shutil.rmtree(work, ignore_errors=True)


#: The two escapes that issue 14 reports, kept as regression cases: (file, line to change, new line).
REGRESSIONS = (
    ("flexible_cell.toml", "repeat = 3 ", "repeat = 99999999999999999999 "),
    ("robot_cell.toml", "downtime_cost_per_minute = ", "downtime_cost_per_minute = 1e309 #"),
)


def _regression_case(file: str, old: str, new: str) -> Case:
    text = (SCENARIOS / file).read_text(encoding="utf-8")
    assert text.count(old) == 1, f"{file} has no single {old!r}"
    return Case(-1, file, file, text.replace(old, new), (f"{old.strip()!r} -> {new.strip()!r}",))


@pytest.mark.timeout(300)
@pytest.mark.parametrize(("file", "old", "new"), REGRESSIONS, ids=["huge-repeat", "infinite-cost"])
def test_the_escapes_of_issue_14_are_one_line_errors(
    server: ForkServer, tmp_path: Path, file: str, old: str, new: str
) -> None:
    case = _regression_case(file, old, new)
    work = _workdir(tmp_path, case)
    out = server.run(["validate", file], work)
    assert verdict(out) is None, out
    assert out["rc"] == 2, out
    assert out["stderr"].startswith(f"error: {file}:"), out


def test_the_mutator_is_deterministic() -> None:
    a = [(c.file, c.what, c.text) for c in cases(20)]
    b = [(c.file, c.what, c.text) for c in cases(20)]
    assert a == b
    assert a != [(c.file, c.what, c.text) for c in cases(20, seed=SEED + 1)]
    assert {c.file for c in cases(60)} == {f for f, _, _ in _files()}


@pytest.mark.timeout(600)
def test_mutated_scenarios_validate_and_run_or_fail_in_one_line(server: ForkServer, tmp_path: Path) -> None:
    failures = [f for case in cases(CASES) if (f := run_case(server, case, tmp_path)) is not None]
    assert not failures, f"{len(failures)} of {CASES} cases escaped:\n" + "\n".join(failures[:20])

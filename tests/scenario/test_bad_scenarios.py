"""The corpus of invalid scenarios in ``tests/scenario/bad/``: each gives exactly the right error.

Every ``bad/*.toml`` file is a small, complete scenario with one defect. It starts
with a header of exactly five comment lines::

    # case: what is wrong, in words
    # expect-line: 12
    # expect-field: stations[0].process.mean
    # expect-message: expected a value > 0
    # known-bug: none

``expect-line`` and ``expect-field`` must equal the error's ``line`` and ``field``;
``expect-message`` must be a substring of its ``message``. The expectation is what
a user should see (the line of the offending key, or of the table header when a
key is missing), not whatever the loader happens to say.

``known-bug: <description>`` marks a case where the loader is wrong today; the test
is then an ``xfail(strict=True)``, so it starts failing (XPASS) once the loader is
fixed. To unmark a case, write ``# known-bug: none``: do not delete the line, since
``expect-line`` counts the header (a test below checks that the header is intact).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import factory

BAD_DIR = Path(__file__).resolve().parent / "bad"
FILES = sorted(BAD_DIR.glob("*.toml"))
HEADER_KEYS = ("case", "expect-line", "expect-field", "expect-message", "known-bug")

#: Cases also checked through ``python -m factory.cli validate``.
CLI_CASES = (
    "calendar_overlap.toml",
    "repeat_bad_format.toml",
    "repeat_error_in_instance.toml",
    "route_to_itself.toml",
    "template_error_in_template_key.toml",
    "toml_missing_equals.toml",
)

#: A valid scenario: the corpus files are variations of it with one defect each.
BASELINE = """\
[scenario]
name = "two-machines"
until = "100h"
warmup = "10h"
[[sources]]
name = "in"
part = "widget"
interarrival = { dist = "exponential", mean = "60s" }
to = "m1"
[[stations]]
name = "m1"
servers = 1
process = { dist = "exponential", mean = "50s" }
buffer = 10
to = "out"
failures = { ttf = { dist = "exponential", mean = "8h" }, ttr = "20m" }
[[sinks]]
name = "out"
"""


def read_header(path: Path) -> dict[str, str]:
    """The ``# key: value`` lines at the top of ``path``, in order (empty if unreadable)."""
    out: dict[str, str] = {}
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return out
    for line in lines[: len(HEADER_KEYS)]:
        if not line.startswith("# ") or ":" not in line:
            break
        key, _, value = line[2:].partition(":")
        out[key.strip()] = value.strip()
    return out


def known_bug(header: dict[str, str]) -> str | None:
    value = header.get("known-bug", "none")
    return None if value in ("", "none") else value


def _param(path: Path) -> object:
    bug = known_bug(read_header(path))
    marks = [pytest.mark.xfail(strict=True, reason=bug)] if bug else []
    return pytest.param(path, id=path.stem, marks=marks)


def _expect(path: Path) -> tuple[int, str, str]:
    h = read_header(path)
    return int(h["expect-line"]), h["expect-field"], h["expect-message"]


def test_corpus_size() -> None:
    assert len(FILES) >= 40, f"only {len(FILES)} files in {BAD_DIR}"


def test_cli_cases_exist() -> None:
    names = {p.name for p in FILES}
    assert [c for c in CLI_CASES if c not in names] == []


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_header_is_intact(path: Path) -> None:
    h = read_header(path)
    assert tuple(h) == HEADER_KEYS, (
        f"{path.name}: the header must be exactly the five lines {', '.join(HEADER_KEYS)} "
        "(write '# known-bug: none' rather than deleting the line: expect-line counts it)"
    )
    assert h["case"] and h["expect-field"] and h["expect-message"]
    line = int(h["expect-line"])
    assert 1 <= line <= len(path.read_text(encoding="utf-8").splitlines())


@pytest.mark.parametrize("path", [_param(p) for p in FILES])
def test_bad_scenario(path: Path) -> None:
    line, field, message = _expect(path)
    try:
        factory.load_scenario(path)
    except factory.ScenarioError as exc:
        err = exc
    except Exception as exc:  # a traceback, not a one-line error
        pytest.fail(f"{path.name}: raised {type(exc).__name__}: {exc} (expected a ScenarioError)")
    else:
        pytest.fail(f"{path.name}: loaded without error (expected {line}: {field}: {message!r})")
    text = str(err)
    assert "\n" not in text, text
    assert err.file == str(path)
    assert text == f"{path}:{err.line}: {err.field}: {err.message}"
    got = text.removeprefix(f"{BAD_DIR}/")
    assert (err.line, err.field) == (line, field), got
    assert message in err.message, got


@pytest.mark.timeout(120)
@pytest.mark.parametrize("path", [_param(BAD_DIR / name) for name in CLI_CASES])
def test_cli_validate_bad(path: Path) -> None:
    line, field, message = _expect(path)
    proc = subprocess.run(
        [sys.executable, "-m", "factory.cli", "validate", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert "Traceback" not in proc.stdout + proc.stderr, proc.stderr
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    assert proc.stderr.endswith("\n") and proc.stderr.count("\n") == 1, proc.stderr
    err_line = proc.stderr.rstrip("\n")
    prefix = f"error: {path}:{line}: {field}: "
    assert err_line.startswith(prefix), err_line
    assert message in err_line[len(prefix) :], err_line


@pytest.mark.timeout(120)
def test_baseline_is_valid(tmp_path: Path) -> None:
    """The control: the scenario the corpus mutates loads, and validate says ok."""
    path = tmp_path / "baseline.toml"
    path.write_text(BASELINE, encoding="utf-8")
    scn = factory.load_scenario(path)
    assert [cfg.name for _, _, cfg in scn.nodes()] == ["in", "m1", "out"]
    proc = subprocess.run(
        [sys.executable, "-m", "factory.cli", "validate", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"ok: {path}: two-machines"), proc.stdout
    assert "Traceback" not in proc.stderr

"""The ``factory`` command: run, validate, options, output and exit codes."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from factory.cli import main, progress
from factory.cli.progress import ProgressBar

ROOT = Path(__file__).resolve().parents[1]
TWO = (ROOT / "scenarios" / "two_machines.toml").read_text()


@pytest.fixture
def two(tmp_path: Path) -> Path:
    p = tmp_path / "two.toml"
    p.write_text(TWO)
    return p


def test_run_prints_a_summary_table(two: Path, capsys) -> None:
    assert main(["run", str(two), "--seed", "3", "--until", "20h"]) == 0
    out = capsys.readouterr().out
    assert "scenario two-machines  seed 3  until 20h" in out
    assert "digest " in out and "throughput" in out
    lines = [ln for ln in out.splitlines() if ln.startswith("m1 ")]
    assert len(lines) == 1 and "machine" in lines[0]


def test_the_run_table_shows_float_residue_as_zero(two: Path) -> None:
    import factory
    from factory.cli.tables import run_table

    res = factory.run(two, seed=3, until="20h")
    exact = float(res.stations.loc["m1", "mean_wait_s"])
    res.stations.loc["m1", "mean_wait_s"] = 7.98e-16  # what a zero wait sums to in floating point
    res.stations.loc["m1", "blocked_share"] = 3.2e-17
    row = next(ln for ln in run_table(res).splitlines() if ln.startswith("m1 ")).split()
    # station kind servers util starved blocked down wait_s queue out
    assert row[5] == "0.0%" and row[7] == "0"
    assert exact > 1.0 and "e-" not in " ".join(row)


def test_run_json_and_out_folder(two: Path, tmp_path: Path, capsys) -> None:
    out_dir = tmp_path / "res"
    assert main(["run", str(two), "--seed", "3", "--json", "--out", str(out_dir), "--events", "full"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["seed"] == 3 and doc["until_s"] == 360000.0 and len(doc["digest"]) == 64
    assert {s["station"] for s in doc["stations"]} == {"in", "m1", "out"}
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["digest"] == doc["digest"]
    assert sorted(p.name for p in out_dir.iterdir()) == [
        "capacity.csv",
        "components.parquet",
        "computers.csv",
        "events.parquet",
        "faults.csv",
        "feeders.csv",
        "messages.parquet",
        "orders.csv",
        "parts.parquet",
        "stations.csv",
        "summary.json",
        "timeseries.parquet",
    ]
    ev = pd.read_parquet(out_dir / "events.parquet")
    assert {"arrive", "start", "state", "create", "exit"} <= set(ev["kind"])


def test_set_overrides_a_value(two: Path, capsys) -> None:
    assert main(["run", str(two), "--json", "--until", "20h", "--set", "stations.m1.servers=2"]) == 0
    doc = json.loads(capsys.readouterr().out)
    m1 = next(s for s in doc["stations"] if s["station"] == "m1")
    assert m1["servers"] == 2


def test_validate(two: Path, capsys) -> None:
    assert main(["validate", str(two)]) == 0
    assert capsys.readouterr().out.startswith(f"ok: {two}: two-machines")


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["run", "{two}", "--until", "5q"], "error: --until: got '5q'"),
        (["run", "{two}", "--seed", "-1"], "error: --seed: got -1"),
        (["run", "{two}", "--seed", "x"], "error: argument --seed: invalid int value"),
        (["run", "{two}", "--warmup", "200h"], "error: --warmup: 8d8h is not before until"),
        (
            ["run", "{two}", "--set", "stations.m9.servers=2"],
            "error: --set: stations.m9: no table named 'm9'",
        ),
        (
            ["run", "{two}", "--set", "stations.m1.servers=0"],
            "error: --set: stations[0].servers: got 0",
        ),
        (["run", "{two}", "--set", "nonsense"], "error: --set: nonsense: missing '='"),
        (["run", "{two}", "--events", "all"], "error: argument --events: invalid choice"),
        (["run", "missing.toml"], "error: missing.toml: no such file"),
        (["validate", "{dir}"], "is a directory"),
        (["frobnicate"], "error: argument COMMAND: invalid choice"),
    ],
)
def test_bad_input_gives_one_line_and_exit_2(two: Path, args: list[str], fragment: str, capsys) -> None:
    argv = [a.format(two=two, dir=two.parent) for a in args]
    with pytest.raises(SystemExit) if args[0] == "frobnicate" or "invalid" in fragment else _no_raise() as exc:
        code = main(argv)
    code = exc.value.code if exc is not None and hasattr(exc, "value") else code
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert fragment in err
    assert "Traceback" not in err


class _no_raise:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


@pytest.mark.timeout(120)
def test_console_script_runs_and_progress_bar(two: Path) -> None:
    exe = Path(sys.executable).with_name("factory")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "factory.cli"]
    out = subprocess.run(
        [*cmd, "run", str(two), "--until", "200h", "--progress", "always"],
        capture_output=True,
        text=True,
        timeout=100,
    )
    assert out.returncode == 0, out.stderr
    assert "100.0%" in out.stderr and "sim-h/s" in out.stderr and "ETA" in out.stderr
    assert "throughput" in out.stdout


@pytest.mark.timeout(120)
def test_no_progress_bar_when_not_a_terminal(two: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "factory.cli", "run", str(two), "--until", "20h"],
        capture_output=True,
        text=True,
        timeout=100,
        env={**os.environ, "TERM": "xterm"},
    )
    assert out.returncode == 0 and out.stderr == ""


@pytest.mark.timeout(120)
def test_bad_scenario_via_console_exit_code(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(TWO.replace('mean = "50s"', 'mean = "-50s"'))
    out = subprocess.run(
        [sys.executable, "-m", "factory.cli", "run", str(bad)],
        capture_output=True,
        text=True,
        timeout=100,
    )
    assert out.returncode == 2
    assert out.stderr == f"error: {bad}:18: stations[0].process.mean: got '-50s' (expected a value > 0)\n"
    assert out.stdout == ""


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_progress_bar_waits_2_s_on_a_terminal_and_ends_with_the_last_state(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("TERM", "xterm")
    fast = _Terminal()
    bar = ProgressBar.for_run("auto", fast)
    for t in (0.0, 1800.0, 3600.0):
        bar.update(t, 3600.0)
    bar.close()
    assert fast.getvalue() == ""  # over in less than 2 s: never drawn
    monkeypatch.setattr(progress, "AUTO_DELAY_S", 0.2)
    slow = _Terminal()
    bar = ProgressBar.for_run("auto", slow)
    bar.update(0.0, 3600.0)
    time.sleep(0.3)
    bar.update(1800.0, 3600.0)
    bar.update(3600.0, 3600.0)  # within the redraw interval: drawn when the bar closes
    bar.close()
    lines = slow.getvalue().split("\r")
    assert "50.0%" in slow.getvalue() and "100.0%  1h/1h simulated" in lines[-1] and lines[-1].endswith("\n")
    monkeypatch.setenv("TERM", "dumb")
    assert not ProgressBar.for_run("auto", _Terminal()).enabled and ProgressBar.for_run("always", io.StringIO()).enabled


@pytest.mark.timeout(120)
@pytest.mark.parametrize("extra", [[], ["--out", "OUT"]])
def test_run_leaves_no_temporary_folder_even_when_the_process_ends_abruptly(
    two: Path, tmp_path: Path, extra: list[str]
) -> None:
    # a run's tables stream into a temporary folder; the command removes it when done, so a
    # process that ends with os._exit (a forked or pooled worker: no finalizers) leaves none
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out"
    args = ["run", str(two), "--until", "50h", *[str(out) if a == "OUT" else a for a in extra]]
    code = f"import os, sys; from factory.cli import main; c = main({args!r}); sys.stdout.flush(); os._exit(c)"
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=100,
        env={**os.environ, "TMPDIR": str(tmp)},
    )
    assert done.returncode == 0, done.stderr
    assert "throughput" in done.stdout
    assert sorted(p.name for p in tmp.iterdir()) == []
    if extra:
        assert (out / "parts.parquet").is_file() and (out / "summary.json").is_file()

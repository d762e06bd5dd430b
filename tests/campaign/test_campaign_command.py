"""The ``factory campaign`` command: crashed workers, interruption and resume, bad input."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest
from campaign_support import same_rows

from factory.campaign import run_campaign

UNTIL = "30h"  # ~0.15 s a replication: long enough to act in the middle of a campaign


@pytest.fixture(scope="module")
def serial_long() -> pd.DataFrame:
    return run_campaign(Path(__file__).parent / "data" / "basic.toml", until=UNTIL)


def _start(campaign: Path, out: Path, *extra: str) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "factory.cli.campaign", str(campaign), "--out", str(out), *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _files(out: Path) -> list[Path]:
    d = out / "replications"
    return sorted(d.glob("*.parquet")) if d.is_dir() else []


def _wait_for_files(proc: subprocess.Popen[str], out: Path, n: int, timeout: float = 120) -> None:
    t0 = time.monotonic()
    while len(_files(out)) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout
        time.sleep(0.02)


def _workers(proc: subprocess.Popen[str]) -> list[psutil.Process]:
    found = []
    for child in psutil.Process(proc.pid).children(recursive=True):
        try:
            if "spawn_main" in " ".join(child.cmdline()):
                found.append(child)
        except psutil.NoSuchProcess:
            continue
    return found


@pytest.mark.timeout(300)
def test_killed_worker_is_retried(tmp_path: Path, data: Path, serial_long: pd.DataFrame) -> None:
    out = tmp_path / "out"
    proc = _start(data / "basic.toml", out, "--workers", "2", "--until", UNTIL, "--progress", "never")
    try:
        _wait_for_files(proc, out, 3)
        workers = _workers(proc)
        assert workers, "no worker processes found"
        workers[0].send_signal(signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    assert "40 ok, 0 failed" in stdout
    names = [p.name for p in _files(out)]
    assert len(names) == len(set(names)) == 40
    df = run_campaign(data / "basic.toml", out=out, until=UNTIL)  # everything is read back
    same_rows(df, serial_long)
    assert df["attempts"].max() == 2  # the replications of the broken pool ran again
    assert (out / "summary.csv").is_file()


@pytest.mark.timeout(300)
def test_interrupt_and_resume(campaign_copy: Path, tmp_path: Path, serial_long: pd.DataFrame) -> None:
    out = tmp_path / "out"
    proc = _start(campaign_copy, out, "--workers", "2", "--until", UNTIL, "--progress", "never")
    try:
        _wait_for_files(proc, out, 6)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted:" in stderr and "run again to resume" in stderr
    kept = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in _files(out)}
    assert 6 <= len(kept) < 40
    assert not [p for p in (out / "replications").iterdir() if p.suffix != ".parquet"]  # no temporary files

    df = run_campaign(campaign_copy, out=out, until=UNTIL, workers=2)
    same_rows(df, serial_long)
    for name, stamp in kept.items():
        p = out / "replications" / name
        assert (p.stat().st_ino, p.stat().st_mtime_ns) == stamp, f"{name} was rewritten"
    assert len(_files(out)) == 40

    # resuming with another horizon, or after the campaign file changed, is refused
    res = subprocess.run(
        [sys.executable, "-m", "factory.cli.campaign", str(campaign_copy), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2
    assert (
        res.stderr == f"error: --until: horizon 2h differs from the 1d6h of {out} (use --until 1d6h or a new --out)\n"
    )
    campaign_copy.write_text(campaign_copy.read_text() + "\n# edited\n")
    res = subprocess.run(
        [sys.executable, "-m", "factory.cli.campaign", str(campaign_copy), "--out", str(out), "--until", UNTIL],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2
    assert res.stderr == f"error: {campaign_copy}:0: campaign file changed since {out} was started (use a new --out)\n"


@pytest.mark.timeout(120)
def test_command_summary(tmp_path: Path, data: Path) -> None:
    out = tmp_path / "out"
    env = {**os.environ, "TERM": "xterm"}
    cmd = [sys.executable, "-m", "factory.cli.campaign", str(data / "basic.toml"), "--out", str(out)]
    res = subprocess.run(
        [*cmd, "--replications", "5", "--progress", "always"],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert res.returncode == 0, res.stderr
    assert "10/10 replications" in res.stderr
    assert "campaign basic: 2 design points, 10 replications (10 ok, 0 failed)" in res.stdout
    assert "servers=2|none" in res.stdout and "paired differences against servers=1|none" in res.stdout
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.columns) == ["point_index", "point", "metric", "mean", "half_width", "low", "high", "n", "std"]
    assert set(summary["metric"]) == {"throughput_per_hour", "parts_out", "down_minutes", "mission"}
    assert (summary["n"] == 5).all()

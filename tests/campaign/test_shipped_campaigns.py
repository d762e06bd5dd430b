"""The shipped campaigns run (small) and report: scenarios/campaigns/*.toml."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pandas as pd
import pytest

from factory.cli import main
from factory.reports.report import load_report, report_tables

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGNS = ROOT / "scenarios" / "campaigns"


@pytest.mark.timeout(300)
def test_robot_roi_reproduces_the_seed_without_downtime(tmp_path: Path) -> None:
    out = tmp_path / "roi"
    rc = main(
        ["campaign", str(CAMPAIGNS / "robot_roi.toml"), "--replications", "2", "--until", "30m", "--out", str(out)]
    )
    assert rc == 0
    rows = pd.concat([pd.read_parquet(f) for f in sorted((out / "replications").glob("*.parquet"))])
    assert len(rows) == 4 and (rows["status"] == "ok").all()
    # half an hour of a robot with 400 h MTBF: no failure for these seeds, so the seed's tables
    assert (rows["down_minutes"] == 0).all()
    by = rows.set_index(["shifts", "replication"])
    for r in (0, 1):
        assert by.loc[(1, r), "roi_percent"] == pytest.approx(float(Fraction(19000, 72000) * 100), rel=1e-15)
        assert by.loc[(2, r), "roi_percent"] == pytest.approx(float(Fraction(47000, 72000) * 100), rel=1e-15)
        assert by.loc[(1, r), "payback_years"] == pytest.approx(72000 / (14 * 2000), rel=1e-15)
    # common random numbers: the shifts only change the valuation, not the run
    assert by.loc[(1, 0), "digest"] == by.loc[(2, 0), "digest"] != by.loc[(1, 1), "digest"]
    tables = report_tables(load_report(out))
    roi = tables["roi"].set_index(["point", "metric"])
    assert roi.loc[("shifts=2|none", "roi_percent"), "mean"] == pytest.approx(float(Fraction(47000, 720)), rel=1e-12)


@pytest.mark.timeout(600)
def test_bandit_faults_runs_small_and_compares_each_fault_set_with_its_twin(tmp_path: Path) -> None:
    """Two replications of 90 minutes (the campaign's warm-up is the line's first hour)."""
    out = tmp_path / "bandit"
    argv = ["campaign", str(CAMPAIGNS / "bandit_faults.toml"), "--replications", "2", "--until", "90m"]
    rc = main([*argv, "--workers", "2", "--out", str(out)])
    assert rc == 0
    report = load_report(out)
    rows = report.replications
    assert len(rows) == 20 and (rows["status"] == "ok").all()
    free = rows[rows["fault_set"] == "none"]
    assert (free["faults_injected"] == 0).all()
    # every fault set changes some run against its fault-free twin (same crew, same seed);
    # faults that start in the warm-up change the run but are not counted in the window
    digests = rows.pivot_table(index=["crew", "replication"], columns="fault_set", values="digest", aggfunc="first")
    for fault_set in ("robots", "feeders", "conveyors", "network"):
        assert (digests[fault_set] != digests["none"]).any(), fault_set
    injected = rows.groupby("fault_set")["faults_injected"].sum()
    assert injected["robots"] > 0 and injected["feeders"] > 0
    loss = report.fault_loss.set_index("point")
    assert len(loss) == 8
    for point, row in loss.iterrows():
        crew = str(point).split("|")[0]
        assert row["fault_free_point"] == f"{crew}|none"
    assert set(report.mission["point"]) == set(rows["point"])

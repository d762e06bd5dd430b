"""The report's tables against their source data, and its error handling.

A small run with failures is saved to a results folder (``factory.run(...).save``);
a synthetic campaign folder is written with the layout of factory/campaign
(``campaign.json`` and ``replications/<point_index>-<replication>.parquet``).
``make_run_folder`` and ``make_campaign_folder`` are shared with test_report_html.py.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from scipy.stats import binomtest

import factory
from factory.cli import main as cli_main
from factory.reports.availability import availability_table
from factory.reports.oee import oee_table
from factory.reports.report import (
    STATE_COLUMNS,
    STATES,
    CampaignReport,
    RunReport,
    clopper_pearson,
    format_tables,
    load_report,
    report_tables,
    write_csv,
)
from factory.reports.statistics import paired_comparison, replications_needed, summarize

ROOT = Path(__file__).resolve().parents[2]

RUN_TOML = """
[scenario]
name = "report-test"
until = "30h"
warmup = "2h"

[[sources]]
name = "in"
part = "widget"
interarrival = { dist = "exponential", mean = "60s" }
to = "m1"

[[stations]]
name = "m1"
servers = 1
process = { dist = "exponential", mean = "40s" }
buffer = 10
to = "m2"
failures = { ttf = { dist = "exponential", mean = "2h" }, ttr = { dist = "exponential", mean = "10m" } }

[[stations]]
name = "m2"
servers = 2
process = { dist = "exponential", mean = "100s" }
buffer = 5
to = "out"
failures = { ttf = { dist = "exponential", mean = "3h" }, ttr = { dist = "exponential", mean = "15m" } }

[[sinks]]
name = "out"
"""

#: (name, factors, fault set, faults) of the synthetic campaign's points; baseline "slow|none".
POINTS = (
    ("slow|none", {"speed": 1.0}, "none", []),
    ("fast|none", {"speed": 1.25}, "none", []),
    ("slow|node", {"speed": 1.0}, "node", [{"kind": "node-crash", "target": "urpp/n3"}]),
    ("fast|node", {"speed": 1.25}, "node", [{"kind": "node-crash", "target": "urpp/n3"}]),
)
REPLICATIONS = 8


def make_run_folder(out: Path) -> Path:
    """Run the two-machine line with failures and save its results into ``out``."""
    result = factory.run(factory.loads_scenario(RUN_TOML), seed=3)
    return result.save(out)


def make_campaign_folder(out: Path) -> Path:
    """A synthetic campaign folder: 4 points x 8 replications, one failed replication."""
    rng = np.random.default_rng(7)
    out.mkdir(parents=True, exist_ok=True)
    manifest = {
        "store_format": 1,
        "campaign": "report-test-campaign",
        "campaign_sha256": "0" * 64,
        "replications": REPLICATIONS,
        "baseline": "slow|none",
        "points": [
            {"index": i, "name": name, "factors": factors, "fault_set": fs, "overrides": [], "faults": faults}
            for i, (name, factors, fs, faults) in enumerate(POINTS)
        ],
    }
    (out / "campaign.json").write_text(json.dumps(manifest, indent=2), encoding="utf-8")
    reps = out / "replications"
    reps.mkdir(exist_ok=True)
    common = rng.normal(0.0, 2.0, REPLICATIONS)  # common random numbers across points
    for i, (name, factors, fs, faults) in enumerate(POINTS):
        for r in range(REPLICATIONS):
            tp = 50.0 * factors["speed"] - (6.0 if faults else 0.0) + common[r] + rng.normal(0.0, 0.5)
            failed = name == "fast|node" and r == 5
            row = {
                "point": name,
                "point_index": i,
                "fault_set": fs,
                "speed": factors["speed"],
                "replication": r,
                "seed": 1000 + r,
                "status": "failed" if failed else "ok",
                "error": "RuntimeError: boom" if failed else "",
                "attempts": 2 if failed else 1,
                "wall_s": 0.5,
                "digest": "" if failed else f"{i:02d}{r:02d}" * 16,
                "throughput_per_hour": np.nan if failed else tp,
                "parts_out": np.nan if failed else round(tp * 10),
                "lead_time_mean_s": np.nan if failed else 300.0 / factors["speed"] + rng.normal(0, 5),
                "wip_mean": np.nan if failed else 4.0 + rng.normal(0, 0.3),
                "down_minutes": np.nan if failed else (30.0 if faults else 0.0) + rng.exponential(5.0),
                "mission": None if failed else bool(rng.random() < (0.6 if faults else 0.95)),
                "roi_percent": np.nan if failed else 20.0 * factors["speed"] + rng.normal(0, 1),
                "payback_years": np.nan if failed else 4.0 / factors["speed"] + rng.normal(0, 0.1),
                "npv": np.nan if failed else 1.0e5 * factors["speed"] + rng.normal(0, 1e3),
            }
            pd.DataFrame([row]).to_parquet(reps / f"{i}-{r}.parquet", index=False)
    return out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_run_folder(tmp_path_factory.mktemp("run"))


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_campaign_folder(tmp_path_factory.mktemp("campaign"))


def _ok_rows(folder: Path) -> pd.DataFrame:
    rows = pd.concat([pd.read_parquet(p) for p in sorted((folder / "replications").glob("*.parquet"))])
    return rows[rows["status"] == "ok"]


# ---------------------------------------------------------------------------- run folder


def test_run_station_shares_equal_stations_csv(run_dir: Path) -> None:
    report = load_report(run_dir)
    assert isinstance(report, RunReport)
    table = report_tables(report)["station_states"].set_index("station")
    stations = pd.read_csv(run_dir / "stations.csv", index_col="station")
    equipment = stations[stations["servers"] > 0]
    assert list(table.index) == list(equipment.index) == ["m1", "m2"]
    for state in STATES:
        np.testing.assert_allclose(table[state], equipment[STATE_COLUMNS[state]].fillna(0.0), rtol=0, atol=0)
    np.testing.assert_allclose(table[list(STATES)].sum(axis=1), 1.0, atol=1e-9)
    assert table.loc["m1", "down-in-repair"] + table.loc["m1", "down-waiting-repair"] > 0


def test_run_kpis_availability_oee_lead_times(run_dir: Path) -> None:
    report = load_report(run_dir)
    assert isinstance(report, RunReport)
    summary = json.loads((run_dir / "summary.json").read_text())
    tables = report_tables(report)
    kpis = tables["kpis"].set_index("kpi")
    assert kpis.loc["throughput_per_hour", "value"] == summary["kpis"]["throughput_per_hour"]
    assert kpis.loc["lead_time_mean_s", "unit"] == "s"
    assert kpis.loc["throughput_per_hour", "unit"] == "1/h"

    events = pd.read_parquet(run_dir / "events.parquet")
    stations = pd.read_csv(run_dir / "stations.csv", index_col="station")
    expected = availability_table(events, stations, summary["until_s"], summary["warmup_s"])
    pd.testing.assert_frame_equal(tables["availability"].set_index("station"), expected, check_names=False)
    assert int(expected["failures"].sum()) > 0
    pd.testing.assert_frame_equal(tables["oee"].set_index("station"), oee_table(stations), check_names=False)

    # lead times: the parts out of the window, as in the KPIs
    assert len(report.lead_times) == summary["kpis"]["parts_out"]
    assert report.lead_times["lead_time_s"].mean() == pytest.approx(summary["kpis"]["lead_time_mean_s"], rel=1e-12)
    # throughput series: the line's rows of timeseries.parquet
    ts = pd.read_parquet(run_dir / "timeseries.parquet")
    line = ts[(ts["entity"] == "line") & (ts["metric"] == "throughput_per_hour")]
    np.testing.assert_allclose(tables["throughput"]["throughput_per_hour"], line["value"])
    assert report.waterfall_station in ("m1", "m2")
    assert report.waterfall["step"].iloc[-1] == "oee"


def test_format_and_write_csv(run_dir: Path, tmp_path: Path) -> None:
    tables = report_tables(load_report(run_dir))
    text = format_tables(tables)
    for name in tables:
        assert f"== {name} ==" in text
    assert "productive [%]" in text and "mttr_s [s]" in text
    paths = write_csv(tables, tmp_path / "csv")
    assert sorted(p.name for p in paths) == sorted(f"{n}.csv" for n in tables)
    back = pd.read_csv(tmp_path / "csv" / "station_states.csv", index_col="station")
    np.testing.assert_allclose(back["productive"], tables["station_states"]["productive"], rtol=1e-9)
    assert not list((tmp_path / "csv").glob(".*tmp"))


# ---------------------------------------------------------------------------- campaign folder


def test_campaign_means_equal_summarize(campaign_dir: Path) -> None:
    report = load_report(campaign_dir)
    assert isinstance(report, CampaignReport)
    assert report.name == "report-test-campaign"
    assert report.baseline == "slow|none"
    assert report.metrics[:5] == ["throughput_per_hour", "parts_out", "lead_time_mean_s", "wip_mean", "down_minutes"]
    ok = _ok_rows(campaign_dir)
    expected = summarize(ok, ["point"], report.metrics).set_index(["point", "metric"])
    got = report_tables(report)["kpi_means"].set_index(["point", "metric"])
    assert set(got.index) == set(expected.index)
    for col in ("mean", "half_width", "low", "high", "n", "std"):
        np.testing.assert_allclose(got.loc[expected.index, col].astype(float), expected[col].astype(float), rtol=1e-12)
    assert got.loc[("fast|node", "throughput_per_hour"), "n"] == REPLICATIONS - 1  # the failed one is left out
    status = report.status.set_index("point")
    assert status.loc["fast|node", "failed"] == 1 and status.loc["slow|none", "ok"] == REPLICATIONS
    assert got.loc[("slow|none", "lead_time_mean_s"), "unit"] == "s"
    # replications for a half width of 5 % of the mean: the t-based formula, from the sample's std
    values = ok.loc[ok["point"] == "slow|none", "wip_mean"].to_numpy(dtype=float)
    row = got.loc[("slow|none", "wip_mean")]
    need = int(row["replications_for_5pct"])
    assert need == replications_needed(values, 0.05 * abs(values.mean()))
    t = stats.t.ppf(0.975, need - 1)
    assert t * values.std(ddof=1) / np.sqrt(need) <= 0.05 * abs(values.mean()) or need == len(values)


def test_campaign_paired_and_fault_loss(campaign_dir: Path) -> None:
    report = load_report(campaign_dir)
    assert isinstance(report, CampaignReport)
    ok = _ok_rows(campaign_dir)
    expected = paired_comparison(ok, baseline="slow|none", metrics=report.metrics).set_index(["point", "metric"])
    got = report.paired.set_index(["point", "metric"])
    for col in ("mean_diff", "half_width", "low", "high"):
        np.testing.assert_allclose(got.loc[expected.index, col].astype(float), expected[col].astype(float), rtol=1e-12)
    assert bool(got.loc[("fast|none", "throughput_per_hour"), "significant"])

    loss = report.fault_loss.set_index("point")
    assert list(loss.index) == ["slow|node", "fast|node"]
    assert loss.loc["slow|node", "fault_free_point"] == "slow|none"
    assert loss.loc["fast|node", "fault_free_point"] == "fast|none"
    pair = ok[ok["point"].isin(["fast|node", "fast|none"])]
    diff = paired_comparison(pair, baseline="fast|none", metrics=["throughput_per_hour"]).iloc[0]
    assert loss.loc["fast|node", "loss_per_hour"] == pytest.approx(-diff["mean_diff"], rel=1e-12)
    assert loss.loc["fast|node", "loss_half_width_per_hour"] == pytest.approx(diff["half_width"], rel=1e-12)
    assert loss.loc["fast|node", "n"] == REPLICATIONS - 1
    base = ok.loc[ok["point"] == "fast|none", "throughput_per_hour"].mean()
    assert loss.loc["fast|node", "loss_percent"] == pytest.approx(100 * -diff["mean_diff"] / base)
    assert 8 < loss.loc["slow|node", "loss_percent"] < 16  # 6 parts/h of 50


def test_campaign_mission_clopper_pearson(campaign_dir: Path) -> None:
    report = load_report(campaign_dir)
    assert isinstance(report, CampaignReport)
    ok = _ok_rows(campaign_dir)
    mission = report.mission.set_index("point")
    assert list(mission.index) == [p[0] for p in POINTS]
    for point, row in mission.iterrows():
        flags = ok.loc[ok["point"] == point, "mission"].astype(bool)
        k, n = int(flags.sum()), len(flags)
        assert (row["successes"], row["n"]) == (k, n)
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
        assert row["low_share"] == pytest.approx(ci.low, abs=1e-12)
        assert row["high_share"] == pytest.approx(ci.high, abs=1e-12)
        assert row["mission_share"] == pytest.approx(k / n)


@pytest.mark.parametrize(("k", "n"), [(0, 1), (0, 10), (1, 10), (5, 10), (9, 10), (10, 10), (17, 40), (999, 1000)])
def test_clopper_pearson_matches_scipy(k: int, n: int) -> None:
    ci = binomtest(k, n).proportion_ci(confidence_level=0.9, method="exact")
    low, high = clopper_pearson(k, n, 0.9)
    assert low == pytest.approx(ci.low, abs=1e-12)
    assert high == pytest.approx(ci.high, abs=1e-12)


def test_campaign_roi_table(campaign_dir: Path) -> None:
    report = load_report(campaign_dir)
    tables = report_tables(report)
    roi = tables["roi"]
    assert set(roi["metric"]) == {"roi_percent", "payback_years", "npv"}
    expected = summarize(_ok_rows(campaign_dir), ["point"], ["roi_percent"]).set_index("point")
    got = roi[roi["metric"] == "roi_percent"].set_index("point")
    np.testing.assert_allclose(got.loc[expected.index, "half_width"], expected["half_width"], rtol=1e-12)
    assert set(tables["points"]["point"]) == {p[0] for p in POINTS}


# ---------------------------------------------------------------------------- bad input


def _one_error_line(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    rc = cli_main(["report", *argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def test_bad_folders_exit_2_with_one_line(
    run_dir: Path, campaign_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "nope"
    assert str(missing) in _one_error_line(capsys, [str(missing)])

    empty = tmp_path / "empty"
    empty.mkdir()
    line = _one_error_line(capsys, [str(empty)])
    assert "summary.json" in line and "campaign.json" in line

    garbled = tmp_path / "garbled"
    garbled.mkdir()
    (garbled / "summary.json").write_text("{not json\n", encoding="utf-8")
    assert "summary.json" in _one_error_line(capsys, [str(garbled)])

    partial = tmp_path / "partial"
    partial.mkdir()
    for f in run_dir.iterdir():
        if f.name != "parts.parquet":
            (partial / f.name).write_bytes(f.read_bytes())
    line = _one_error_line(capsys, [str(partial)])
    assert "parts.parquet" in line and "missing" in line

    (partial / "parts.parquet").write_bytes(b"PAR1 garbage\nmore garbage")
    assert "parts.parquet" in _one_error_line(capsys, [str(partial)])

    no_reps = tmp_path / "no-reps"
    no_reps.mkdir()
    (no_reps / "campaign.json").write_bytes((campaign_dir / "campaign.json").read_bytes())
    assert "replications" in _one_error_line(capsys, [str(no_reps)])


def test_module_command(run_dir: Path, tmp_path: Path) -> None:
    html = tmp_path / "r.html"
    out = subprocess.run(
        [sys.executable, "-m", "factory", "report", str(run_dir), "--html", str(html), "--quiet"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert html.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    bad = subprocess.run(
        [sys.executable, "-m", "factory", "report", str(tmp_path / "missing")],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0 and bad.stderr.startswith("error: ")


@pytest.mark.timeout(120)
def test_the_warmup_suggestion_finds_a_known_transient(tmp_path: Path) -> None:
    """200 parts at t = 0 in front of an M/M/1 queue at load 0.5: the backlog drains at
    1/30 - 1/60 = 1/60 parts/s, about 200 x 60 s = 3.3 h; MSER-5 on the hourly WIP series
    must cut about there, and not in a run without the burst."""
    body = """
[scenario]
name = "burst"
until = "100h"
[results]
interval = "1h"
[[sources]]
name = "burst"
part = "w"
schedule = [{ at = "0s", qty = 200 }]
to = "m1"
[[sources]]
name = "in"
part = "w"
interarrival = { dist = "exponential", mean = "60s" }
to = "m1"
[[stations]]
name = "m1"
process = { dist = "exponential", mean = "30s" }
to = "out"
[[sinks]]
name = "out"
"""
    factory.run(factory.loads_scenario(body), seed=2).save(tmp_path / "burst")
    warm = report_tables(load_report(tmp_path / "burst"))["warmup"].set_index("metric")
    assert 2 * 3600 <= warm.loc["wip_mean", "suggested_warmup_s"] <= 8 * 3600
    steady = body.replace('schedule = [{ at = "0s", qty = 200 }]', 'schedule = [{ at = "0s", qty = 1 }]')
    factory.run(factory.loads_scenario(steady), seed=2).save(tmp_path / "steady")
    calm = report_tables(load_report(tmp_path / "steady"))["warmup"].set_index("metric")
    assert calm.loc["wip_mean", "suggested_warmup_s"] <= 5 * 3600  # at most one batch of 5 intervals

"""RunResult: summary.json content, saved files, atomic writes."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

import factory
from factory.atomic import write_text_atomic, write_with

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def result() -> factory.RunResult:
    return factory.run(ROOT / "scenarios" / "two_machines.toml", seed=4, until="30h", events="summary")


def test_summary_has_the_required_fields(result: factory.RunResult) -> None:
    s = result.summary()
    for key in ("scenario", "seed", "until_s", "digest", "kpis", "events_processed", "wall_s", "provenance"):
        assert key in s
    assert s["scenario"] == "two-machines" and s["seed"] == 4 and s["until_s"] == 30 * 3600.0
    assert s["events_processed"] > 1000 and s["events_logged"] > s["events_processed"] / 2
    prov = s["provenance"]
    assert prov["results_schema"] == factory.RESULTS_SCHEMA_VERSION == s["results_schema"]
    assert prov["versions"]["factory"] == factory.__version__
    assert set(prov["versions"]) >= {"simpy", "numpy", "pandas", "networkx", "pyarrow", "pydantic", "python"}
    import hashlib

    assert (
        prov["scenario_sha256"] == hashlib.sha256((ROOT / "scenarios" / "two_machines.toml").read_bytes()).hexdigest()
    )
    json.dumps(s, allow_nan=False)  # strict JSON: no NaN


def test_saved_files_round_trip(result: factory.RunResult, tmp_path: Path) -> None:
    result.save(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["digest"] == result.digest()
    st = pd.read_csv(tmp_path / "stations.csv", index_col="station")
    assert st.loc["m1", "parts_out"] == result.stations.loc["m1", "parts_out"]
    assert st.loc["m1", "utilization"] == pytest.approx(result.stations.loc["m1", "utilization"], rel=1e-9)
    ts = pd.read_parquet(tmp_path / "timeseries.parquet")
    line = ts[(ts["entity"] == "line") & (ts["metric"] == "parts_out")]
    # the per-interval counts add up to the parts out after the warm-up
    after = line[line["time_s"] > result.warmup_s]
    assert after["value"].sum() == result.kpis["parts_out"]
    states = ts[ts["metric"] == "state"]
    assert set(states["state"]) <= set(factory.sim.STATE_NAMES) and len(states) > 0
    parts = pd.read_parquet(tmp_path / "parts.parquet")
    assert len(parts) == len(result.parts)
    assert not list(tmp_path.glob(".*.tmp")), "no temporary files left behind"


def test_saving_again_replaces_the_files(result: factory.RunResult, tmp_path: Path) -> None:
    result.save(tmp_path)
    other = factory.run(ROOT / "scenarios" / "two_machines.toml", seed=5, until="30h")
    other.save(tmp_path)
    assert json.loads((tmp_path / "summary.json").read_text())["digest"] == other.digest()


def test_a_failed_write_leaves_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "summary.json"
    write_text_atomic(target, "old\n")

    def broken(path: Path) -> None:
        path.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_with(target, broken)
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_states_and_queues_in_the_stations_table(result: factory.RunResult) -> None:
    st = result.stations
    assert list(st.index) == ["in", "m1", "out"]
    m1 = st.loc["m1"]
    assert 0 < m1["utilization"] < 1 and m1["mean_wait_s"] > 0 and m1["mean_queue_len"] > 0
    # Little's law for the queue alone: Lq = lambda_q * Wq (same window, same parts)
    lam = m1["parts_in"] / result.kpis["observed_s"]
    assert m1["mean_queue_len"] == pytest.approx(lam * m1["mean_wait_s"], rel=0.02)

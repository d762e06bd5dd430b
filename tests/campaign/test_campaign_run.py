"""Campaigns give the same rows serially, on a local process pool and on Dask."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from campaign_support import same_rows

from factory.campaign import Task, run_campaign
from factory.campaign.replication import run_replication, task_for
from factory.campaign.runner import MAX_ATTEMPTS, results_frame, run_tasks
from factory.campaign.spec import load_campaign


@pytest.fixture(scope="module")
def serial() -> pd.DataFrame:
    return run_campaign(Path(__file__).parent / "data" / "basic.toml")


@pytest.mark.timeout(60)
def test_serial_table(serial: pd.DataFrame) -> None:
    assert len(serial) == 40
    assert list(serial.columns[:11]) == [
        "point",
        "point_index",
        "fault_set",
        "servers",
        "replication",
        "seed",
        "status",
        "error",
        "attempts",
        "wall_s",
        "digest",
    ]
    assert list(serial.columns[-2:]) == ["down_minutes", "mission"]
    assert (serial["status"] == "ok").all() and (serial["error"] == "").all()
    assert list(serial["point"].unique()) == ["servers=1|none", "servers=2|none"]
    assert serial[["point_index", "replication"]].equals(
        serial[["point_index", "replication"]].sort_values(["point_index", "replication"])
    )
    assert {"throughput_per_hour", "parts_out", "bottleneck"} <= set(serial.columns)
    assert str(serial["mission"].dtype) == "boolean"
    expected = (serial["parts_out"] >= 100) & (serial["down_minutes"] <= 30)
    assert (serial["mission"].astype(bool) == expected).all()
    assert serial.attrs == {"campaign": "basic", "baseline": "servers=1|none"}


@pytest.mark.timeout(60)
def test_common_random_numbers(serial: pd.DataFrame, data: Path) -> None:
    # replication r has seed base + r at every design point
    seeds = serial.pivot(index="replication", columns="point_index", values="seed")
    assert (seeds[0] == seeds[1]).all() and list(seeds[0]) == list(range(1, 21))
    # a factor without effect gives the same digests (and KPIs) at every point
    df = run_campaign(data / "no_effect.toml")
    digests = df.pivot(index="replication", columns="point", values="digest")
    assert digests.nunique(axis=1).eq(1).all()
    assert df.groupby("replication")["parts_out"].nunique().eq(1).all()
    assert df["digest"].nunique() == 4  # but each replication differs


@pytest.mark.timeout(120)
def test_local_pool_equals_serial(serial: pd.DataFrame, data: Path) -> None:
    seen: list[tuple[int, int]] = []
    df = run_campaign(data / "basic.toml", workers=2, progress=lambda d, t: seen.append((d, t)))
    same_rows(df, serial)
    assert seen[0] == (0, 40) and seen[-1] == (40, 40)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


@pytest.mark.timeout(240)
def test_dask_equals_serial(serial: pd.DataFrame, data: Path) -> None:
    import distributed  # a test dependency: CI installs it

    cluster = client = None
    try:
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        )
        client = distributed.Client(cluster)
        df = run_campaign(data / "basic.toml", scheduler=cluster.scheduler_address)
        same_rows(df, serial)
        assert (df["attempts"] == 1).all()
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def failing_tasks(data: Path, n: int) -> list[Task]:
    """Tasks whose warm-up (3 h, set on the scenario) ends after the horizon (2 h):
    valid overrides that make ``factory.run`` raise when the replication runs."""
    campaign = load_campaign(data / "basic.toml")
    bad = 'scenario.warmup="3h"'
    return [
        dataclasses.replace(task_for(campaign, campaign.points[1], r), overrides=(bad,), warmup_s=None)
        for r in range(n)
    ]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("workers", [1, 2])
def test_model_error_is_a_failed_row_not_retried(data: Path, workers: int) -> None:
    campaign = load_campaign(data / "basic.toml")
    good = [task_for(campaign, campaign.points[0], r) for r in range(3)]
    rows: list[dict[str, Any]] = []
    run_tasks([*good, *failing_tasks(data, 3)], rows.append, workers=workers)
    df = results_frame(rows, campaign)
    ok, failed = df[df["point_index"] == 0], df[df["point_index"] == 1]
    assert len(df) == 6 and (ok["status"] == "ok").all()
    assert (failed["status"] == "failed").all() and (failed["attempts"] == 1).all()
    assert failed["error"].str.startswith("ValueError: warmup must be >= 0 and before until").all()
    assert failed["digest"].eq("").all() and failed["mission"].isna().all()
    assert failed["throughput_per_hour"].isna().all()


def crash_on_replication_1(task: Task) -> dict[str, Any]:
    """A worker that dies (like a segfault) on replication 1 and runs the others."""
    if task.replication == 1:
        os._exit(9)
    return run_replication(task)


@pytest.mark.timeout(120)
def test_worker_that_keeps_dying_is_recorded_failed(data: Path) -> None:
    campaign = load_campaign(data / "basic.toml", until="1h")
    tasks = [task_for(campaign, campaign.points[0], r) for r in range(3)]
    rows: list[dict[str, Any]] = []
    run_tasks(tasks, rows.append, workers=2, function=crash_on_replication_1)
    by_rep = {r["replication"]: r for r in rows}
    assert sorted(by_rep) == [0, 1, 2] and len(rows) == 3
    assert by_rep[1]["status"] == "failed"
    assert by_rep[1]["error"] == f"worker crashed {MAX_ATTEMPTS} times"
    assert by_rep[1]["attempts"] == MAX_ATTEMPTS
    assert by_rep[0]["status"] == by_rep[2]["status"] == "ok"
    # an innocent replication that shared the broken pool is charged at most once
    assert by_rep[0]["attempts"] <= 2 and by_rep[2]["attempts"] <= 2


@pytest.mark.timeout(60)
def test_only_selects_one_pair(serial: pd.DataFrame, data: Path) -> None:
    one = run_campaign(data / "basic.toml", only="servers=2|none:3")
    assert len(one) == 1 and one["point_index"].iloc[0] == 1 and one["replication"].iloc[0] == 3
    same_rows(one, serial[(serial["point_index"] == 1) & (serial["replication"] == 3)])
    by_index = run_campaign(data / "basic.toml", only="0:0")
    same_rows(by_index, serial.iloc[[0]])
    whole_point = run_campaign(data / "basic.toml", only="1", replications=20)
    same_rows(whole_point, serial[serial["point_index"] == 1])


@pytest.mark.timeout(60)
def test_fault_sets_are_injected(tmp_path: Path) -> None:
    scenario = Path(__file__).resolve().parents[2] / "scenarios" / "two_machines.toml"
    path = tmp_path / "faults.toml"
    path.write_text(
        f'[campaign]\nname = "f"\nscenario = "{scenario.as_posix()}"\nreplications = 2\nuntil = "2h"\nwarmup = "0s"\n'
        '[[fault_sets]]\nname = "none"\n[[fault_sets]]\nname = "brk"\n'
        'faults = [ { kind = "station-breakdown", target = "cells/m*", every = { dist = "exponential", mean = "30m" },'
        ' duration = "10m" } ]\n'
    )
    df = run_campaign(path)
    assert list(df["point"]) == ["none", "none", "brk", "brk"] and (df["status"] == "ok").all()
    by = df.groupby("fault_set")["down_minutes"].sum()
    assert by["brk"] > by["none"]

"""Fault-campaign measures over replication rows: twins, losses, costs, detection, mission."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from factory.reports.campaign import (
    clopper_pearson,
    detection,
    fault_costs,
    fault_loss,
    fault_twins,
    mission_reliability,
)
from factory.reports.statistics import paired_difference


def _rows() -> pd.DataFrame:
    rng = np.random.default_rng(11)
    luck = rng.normal(0, 2, size=8)  # the replication's luck, shared by the points (CRN)
    out = []
    for crews in (1, 2):
        for fault_set in ("none", "robots"):
            for r in range(8):
                common = luck[r]
                out.append(
                    {
                        "point": f"crews={crews}|{fault_set}",
                        "crews": crews,
                        "fault_set": fault_set,
                        "replication": r,
                        "throughput_per_hour": 60 + common - (6 / crews if fault_set == "robots" else 0),
                        "down_minutes": 10 + abs(common) + (40 / crews if fault_set == "robots" else 0),
                        "annual_downtime_cost": 100 * (10 + (40 / crews if fault_set == "robots" else 0)),
                        "faults_injected": 5 if fault_set == "robots" else 0,
                        "faults_detected": 4 if fault_set == "robots" else 0,
                        "fault_detect_mean_s": 120.0 if fault_set == "robots" else math.nan,
                        "mission": (common > -1) if fault_set == "robots" else True,
                    }
                )
    return pd.DataFrame(out)


ORDER = ["crews=1|none", "crews=1|robots", "crews=2|none", "crews=2|robots"]


def test_twins_share_the_factor_values() -> None:
    assert fault_twins(_rows(), ["crews"], ORDER) == [
        ("crews=1|robots", "crews=1|none"),
        ("crews=2|robots", "crews=2|none"),
    ]


def test_loss_and_costs_are_paired_differences_against_the_twin() -> None:
    rows = _rows()
    loss = fault_loss(rows, ["crews"], ORDER).set_index("point")
    for crews in (1, 2):
        faulty = rows[rows["point"] == f"crews={crews}|robots"]["throughput_per_hour"].to_numpy()
        free = rows[rows["point"] == f"crews={crews}|none"]["throughput_per_hour"].to_numpy()
        ci = paired_difference(free, faulty)
        got = loss.loc[f"crews={crews}|robots"]
        assert got["loss_per_hour"] == pytest.approx(6 / crews, rel=1e-9)  # the common luck cancels
        assert got["loss_per_hour"] == pytest.approx(ci.mean, rel=1e-12)
        assert got["loss_percent"] == pytest.approx(100 * ci.mean / free.mean(), rel=1e-12)
    costs = fault_costs(rows, ["crews"], ORDER).set_index(["point", "metric"])
    assert costs.loc[("crews=2|robots", "annual_downtime_cost"), "change"] == pytest.approx(100 * 20, rel=1e-12)
    extra = costs.loc[("crews=1|robots", "down_minutes")]
    assert extra["change"] == pytest.approx(40.0, rel=1e-9) and extra["half_width"] < 1e-9


def test_detection_counts_and_mission_interval() -> None:
    rows = _rows()
    det = detection(rows, ORDER).set_index("point")
    assert list(det.index) == ["crews=1|robots", "crews=2|robots"]  # points without faults left out
    assert det.loc["crews=1|robots", "injected"] == 40 and det.loc["crews=1|robots", "undetected"] == 8
    assert det.loc["crews=1|robots", "detected_share"] == 0.8
    assert det.loc["crews=1|robots", "detect_mean_s"] == pytest.approx(120.0)
    mission = mission_reliability(rows, ORDER, 0.9).set_index("point")
    k = int(rows[rows["point"] == "crews=1|robots"]["mission"].sum())
    ref = stats.binomtest(k, 8).proportion_ci(confidence_level=0.9, method="exact")
    assert mission.loc["crews=1|robots", "successes"] == k
    assert mission.loc["crews=1|robots", "low_share"] == pytest.approx(ref.low, rel=1e-9, abs=1e-12)
    assert mission.loc["crews=1|robots", "high_share"] == pytest.approx(ref.high, rel=1e-9)
    assert clopper_pearson(8, 8, 0.95)[1] == 1.0

"""Every KPI of summary.json, recomputed from the results folder alone (docs/results.md,
*Recomputing the KPIs*): the flexible cell, the Bandit line, a URPP line (with diagnosis,
and with design faults), a robot cell with ``[economics]`` and a replayed journal of
live injections. Counts and strings must be equal, floats equal to 1e-9 relative, and the
set of KPI names the same. A results folder that lost a row or a column the KPIs read
must not pass."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from support import URPP_PLACER_LINE

import factory
from factory.faults.live import LiveFaultOptions
from factory.reports import READ_COLUMNS, ResultsError, load_report, recompute_kpis, report_tables
from factory.reports.oee import oee_bottleneck
from factory.reports.urpp import URPP_KPIS

ROOT = Path(__file__).resolve().parents[1]

URPP_LINE = """
[scenario]
name = "urpp-line"
until = "40m"
warmup = "10m"
""" + URPP_PLACER_LINE.replace("{controller}", "urpp")


def _flexible(out: Path) -> factory.RunResult:
    faults = [
        {"kind": "station-breakdown", "target": "cells/identify", "at": "10m", "duration": "5m"},  # in the warm-up
        {"kind": "station-breakdown", "target": "cells/feeding_robot", "at": "2h", "duration": "10m"},
        {"kind": "computer-crash", "target": "cim/vision_pc", "at": "3h", "duration": "5m"},
    ]
    return factory.run(ROOT / "scenarios" / "flexible_cell.toml", seed=3, until="8h", faults=faults)


def _bandit(out: Path) -> factory.RunResult:
    # a breakdown the cell controller's status poll reports (a detected fault)
    faults = [{"kind": "station-breakdown", "target": "cells/R02", "at": "70m", "duration": "15m"}]
    return factory.run(ROOT / "scenarios" / "bandit.toml", seed=3, until="2h", faults=faults)


def _urpp_diagnosis(out: Path) -> factory.RunResult:
    scn = factory.loads_scenario(URPP_LINE.format(urpp="diagnosis = {}"))
    fault = {
        "kind": "urpp-node",
        "target": "urpp/node/1",
        "at": "20m",
        "duration": "1h",
        "params": {"persistence": "permanent"},
    }
    return factory.run(scn, seed=5, faults=[fault])


def _urpp_design(out: Path) -> factory.RunResult:
    return factory.run(factory.loads_scenario(URPP_LINE.format(urpp="design_fault_probability = 0.2")), seed=5)


def _economics(out: Path) -> factory.RunResult:
    return factory.run(ROOT / "scenarios" / "robot_cell.toml", seed=3, until="100h")


def _replay(out: Path) -> factory.RunResult:
    journal = out.parent / f"{out.name}-journal.jsonl"
    fault = {"kind": "station-breakdown", "target": "cells/m1", "duration": "20m", "name": "live-1"}
    lines = [{"journal": 1, "poll_s": 60.0}, {"t_s": 43200.0, "k": 720, "fault": fault}]
    journal.write_text("".join(json.dumps(line) + "\n" for line in lines), encoding="utf-8")
    return factory.run(
        ROOT / "scenarios" / "two_machines.toml", seed=3, until="20h", live=LiveFaultOptions(replay=journal)
    )


#: case -> (run, KPIs its summary.json must have: each family of KPIs is recomputed somewhere)
CASES: dict[str, tuple[Callable[[Path], factory.RunResult], tuple[str, ...]]] = {
    "flexible_cell": (_flexible, ("faults_injected", "line_capacity_per_hour", "line_oee", "messages_sent")),
    "bandit": (_bandit, ("orders_late", "pagers_per_hour", "dpmo", "fault_detect_mean_s", "bottleneck")),
    "urpp_diagnosis": (_urpp_diagnosis, URPP_KPIS),
    "urpp_design": (_urpp_design, URPP_KPIS),
    "economics": (_economics, ("roi_percent", "npv", "irr", "annual_downtime_cost", "down_minutes")),
    "replay": (_replay, ("injections_applied", "injections_malformed", "injections_target_refused")),
}


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Path]:
    """``folder(case)``: the saved results of a case (each run once)."""
    made: dict[str, Path] = {}

    def get(case: str) -> Path:
        if case not in made:
            out = tmp_path_factory.mktemp(case)
            CASES[case][0](out).save(out)
            made[case] = out
        return made[case]

    return get


def _summary_kpis(folder: Path) -> dict[str, Any]:
    kpis: dict[str, Any] = json.loads((folder / "summary.json").read_text(encoding="utf-8"))["kpis"]
    return kpis


def mismatches(saved: dict[str, Any], recomputed: dict[str, Any]) -> list[str]:
    """What differs: KPI names, counts and strings exactly, floats beyond 1e-9 relative
    (summary.json's null is a NaN)."""
    out = [f"{k}: not recomputed" for k in saved if k not in recomputed]
    out += [f"{k}: not in summary.json" for k in recomputed if k not in saved]
    for key in saved.keys() & recomputed.keys():
        s, r = saved[key], recomputed[key]
        if s is None:
            ok = r is None or (isinstance(r, float) and math.isnan(r))
        elif isinstance(s, bool) or not isinstance(s, float):  # counts and strings: exactly, same type
            ok = type(r) is type(s) and r == s
        else:
            ok = isinstance(r, float) and math.isclose(r, s, rel_tol=1e-9, abs_tol=0.0)
        if not ok:
            out.append(f"{key}: summary.json {s!r}, recomputed {r!r}")
    return sorted(out)


@pytest.mark.timeout(600)
@pytest.mark.parametrize("case", sorted(CASES))
def test_every_kpi_of_summary_json_is_recomputed_from_the_folder(case: str, folder: Callable[[str], Path]) -> None:
    out = folder(case)
    saved = _summary_kpis(out)
    missing = [k for k in CASES[case][1] if k not in saved]
    assert not missing, f"the case does not exercise {missing}"
    assert mismatches(saved, recompute_kpis(out)) == []


@pytest.mark.timeout(600)
def test_the_urpp_cases_exercise_every_record_and_outcome(folder: Callable[[str], Path]) -> None:
    diag = _summary_kpis(folder("urpp_diagnosis"))
    assert diag["urpp_detections"] >= 1 and diag["urpp_reconfigurations"] >= 1
    assert diag["urpp_cycles"] > 0 and math.isfinite(diag["urpp_detection_latency_mean_s"])
    design = _summary_kpis(folder("urpp_design"))
    assert design["urpp_no_majority"] > 0 and design["urpp_agreed_correct"] > 0
    # cycles of the warm-up are in the table but not in the KPIs
    table = pd.read_parquet(folder("urpp_design") / "urpp.parquet")
    cycles = table[table["record"] == "cycle"]
    assert len(cycles) > design["urpp_cycles"] == int((cycles["time_s"] >= 600.0).sum())
    bandit = _summary_kpis(folder("bandit"))
    assert bandit["faults_detected"] >= 1 and bandit["orders_placed"] > 0


def _copy(src: Path, out: Path) -> Path:
    out.mkdir()
    for f in src.iterdir():
        (out / f.name).write_bytes(f.read_bytes())
    return out


@pytest.mark.timeout(600)
def test_a_report_of_a_urpp_run_shows_the_recomputed_urpp_kpis(folder: Callable[[str], Path], tmp_path: Path) -> None:
    out = _copy(folder("urpp_diagnosis"), tmp_path / "run")
    recomputed = recompute_kpis(out)
    # the report computes its KPIs from the tables (urpp.parquet), not from summary.json's copy
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    summary["kpis"] = {}
    (out / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    kpis = report_tables(load_report(out))["kpis"].set_index("kpi")["value"]
    assert set(URPP_KPIS) <= set(kpis.index) and kpis["urpp_cycles"] > 0
    assert [kpis[k] for k in URPP_KPIS] == pytest.approx([recomputed[k] for k in URPP_KPIS], rel=0, nan_ok=True)
    assert list(kpis.index) == list(_summary_kpis(folder("urpp_diagnosis")))


# -- a folder that lost something does not pass ------------------------------------------------


def _read(path: Path) -> pd.DataFrame:
    if path.suffix == ".parquet":
        return pd.read_parquet(path)
    try:
        return pd.read_csv(path, dtype={"station": str, "order_id": str})
    except pd.errors.EmptyDataError:  # a table without rows or columns (orders.csv without orders)
        return pd.DataFrame()


def _write(path: Path, table: pd.DataFrame) -> None:
    if path.suffix == ".parquet":
        table.to_parquet(path, index=False)
    else:
        table.to_csv(path, index=False)


def _row_that_counts(name: str, table: pd.DataFrame, warmup_s: float) -> int:
    """A row of ``name`` that some KPI counts (its position)."""
    if name == "parts.parquet":
        rows = table.index[(table["fate"] == "out") & (table["left_s"] >= warmup_s)]
    elif name == "timeseries.parquet":
        rows = table.index[(table["entity"] == "line") & (table["metric"] == "wip_mean")]
        rows = rows[-1:]
    elif name == "stations.csv":
        rows = table.index[table["down_share"].fillna(0.0) > 0]  # down_minutes counts it
        if not len(rows):  # else the station that rates the line (line_oee)
            rows = table.index[table["station"] == oee_bottleneck(table.set_index("station"))]
    elif name == "messages.parquet":
        rows = table.index[table["sent_s"] >= warmup_s]
    elif name == "faults.csv":
        rows = table.index[table["start_s"] >= warmup_s]
    elif name == "orders.csv":
        rows = table.index[table["placed_s"] >= warmup_s]
    elif name == "capacity.csv":
        rows = table.index[table["time_per_unit_s"] == table["time_per_unit_s"].max()]
    elif name == "urpp.parquet":
        rows = table.index[(table["record"] == "cycle") & (table["time_s"] >= warmup_s)]
    else:  # pragma: no cover - a new table needs its rule here
        raise AssertionError(f"no rule for {name}")
    assert len(rows), f"{name}: no row that counts"
    return int(table.index.get_loc(rows[0]))


def _damaged_is_caught(out: Path, saved: dict[str, Any]) -> bool:
    try:
        return mismatches(saved, recompute_kpis(out)) != []
    except ResultsError:
        return True


@pytest.mark.timeout(600)
@pytest.mark.parametrize("case", ["bandit", "urpp_diagnosis", "flexible_cell", "replay"])
def test_a_folder_that_lost_a_row_or_a_column_fails(case: str, folder: Callable[[str], Path], tmp_path: Path) -> None:
    src = folder(case)
    saved = _summary_kpis(src)
    warmup_s = json.loads((src / "summary.json").read_text(encoding="utf-8"))["warmup_s"]
    tried = []
    for name, columns in READ_COLUMNS.items():
        if not (src / name).is_file():
            continue
        original = _read(src / name)
        if original.empty:
            continue
        damaged = [original.drop(index=original.index[_row_that_counts(name, original, warmup_s)])]
        damaged += [original.drop(columns=[c]) for c in columns]
        for table in damaged:
            out = _copy(src, tmp_path / f"{name}-{len(tried)}")
            _write(out / name, table)
            assert _damaged_is_caught(out, saved), f"{name} without {set(original.columns) - set(table.columns)}"
            tried.append(name)
    journal = src / "injections.jsonl"
    if journal.is_file():
        out = _copy(src, tmp_path / "journal")
        (out / journal.name).write_text("\n".join(journal.read_text().splitlines()[:-1]) + "\n")
        assert _damaged_is_caught(out, saved)
        tried.append(journal.name)
    assert len(set(tried)) >= 6


def test_a_folder_without_the_run_facts_is_refused(folder: Callable[[str], Path], tmp_path: Path) -> None:
    src = folder("economics")
    for key in ("economics", "live", "warmup_s"):
        out = _copy(src, tmp_path / key)
        summary = json.loads((src / "summary.json").read_text(encoding="utf-8"))
        del summary[key]
        (out / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
        with pytest.raises(ResultsError, match=key):
            recompute_kpis(out)
    # economics null: no economics KPIs, and the comparison says which
    out = _copy(src, tmp_path / "no-economics")
    summary = json.loads((src / "summary.json").read_text(encoding="utf-8"))
    summary["economics"] = None
    (out / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    assert "roi_percent: not recomputed" in mismatches(_summary_kpis(src), recompute_kpis(out))

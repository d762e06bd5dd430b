"""Every shipped scenario validates and runs; the docs match the code."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

import factory
from factory.reports import SHARE_COLUMNS
from factory.scenario.docgen import update_file

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))


def test_there_are_scenarios() -> None:
    assert {p.name for p in SCENARIOS} >= {
        "flexible_cell.toml",
        "two_machines.toml",
        "robot_line.toml",
    }


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_scenario_runs_and_balances(path: Path) -> None:
    scn = factory.load_scenario(path)
    res = factory.run(scn, seed=2, until=min(scn.meta.until, 8 * 3600.0) if scn.meta.warmup < 8 * 3600 else None)
    k = res.kpis
    assert k["parts_out"] > 0
    assert k["wip_start"] + k["parts_in"] == k["parts_out"] + k["parts_scrapped"] + k["parts_consumed"] + k["wip_end"]
    eq = res.stations[res.stations["servers"] > 0]
    shares = eq[list(SHARE_COLUMNS)].sum(axis=1)
    assert (shares - 1).abs().max() < 1e-9


def test_flexible_cell_is_the_seed_workcell() -> None:
    scn = factory.load_scenario(ROOT / "scenarios" / "flexible_cell.toml")
    kinds = [cfg.kind for _, _, cfg in scn.nodes()]
    assert kinds.count("conveyor") == 3
    assert {"vision", "magazine", "bowl_feeder"} <= set(kinds) and kinds.count("robot") == 2
    robot = next(c for c in scn.stations if c.name == "assembly_robot")
    assert {p.from_ for p in robot.picks} == {"magazine", "bowl"}
    # every assumed number is marked in the file
    text = (ROOT / "scenarios" / "flexible_cell.toml").read_text()
    assert text.count("ASSUMPTION") >= 8 and text.count("SOURCE") >= 4


def test_flexible_cell_runs_long_without_deadlock() -> None:
    res = factory.run(ROOT / "scenarios" / "flexible_cell.toml", seed=3, until="300h", events="none")
    # kits arrive at 48/h; the cell is ~60 % loaded, some arrivals wait at the AS/RS
    assert 40 < res.kpis["throughput_per_hour"] < 48.5
    assert res.kpis["wip_end"] < 60


def test_scenario_reference_is_up_to_date() -> None:
    assert update_file(ROOT / "docs" / "scenarios.md", check=True), (
        "docs/scenarios.md is out of date: python -m factory.scenario.docgen docs/scenarios.md"
    )


def test_docs_examples_are_valid(tmp_path: Path) -> None:
    text = (ROOT / "docs" / "scenarios.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, re.S)
    full = [b for b in blocks if b.startswith("[scenario]")]
    assert full, "the first example is a complete scenario"
    factory.loads_scenario(full[0])
    # the failure and template fragments, completed with a source and a sink
    frag = next(b for b in blocks if "[templates.robot]" in b)
    head = '[scenario]\nname = "x"\nuntil = "1h"\n[[sources]]\nname = "in"\npart = "p"\ninterarrival = "30s"\nto = "R01"\n[[sinks]]\nname = "test"\n'
    scn = factory.loads_scenario(head + frag)
    assert [c.name for c in scn.stations][:2] == ["R01", "R02"] and len(scn.stations) == 27
    frag = next(b for b in blocks if "[crews.maint]" in b)
    head = '[scenario]\nname = "x"\nuntil = "1h"\n[[sources]]\nname = "in"\npart = "p"\ninterarrival = "30s"\nto = "press"\n[[sinks]]\nname = "out"\n'
    factory.loads_scenario(head + frag)


def test_results_doc_lists_every_column(tmp_path: Path) -> None:
    res = factory.run(ROOT / "scenarios" / "flexible_cell.toml", seed=1, until="2h", events="full")
    res.save(tmp_path)
    doc = (ROOT / "docs" / "results.md").read_text()
    documented = set(re.findall(r"`([a-z_0-9.]+)`", doc))
    summary = res.summary()
    missing = [k for k in summary if k not in documented]
    missing += [k for k in summary["kpis"] if k not in documented]
    stations = pd.read_csv(tmp_path / "stations.csv")
    missing += [c for c in stations.columns if c not in documented]
    for name in ("timeseries", "events", "parts"):
        df = pd.read_parquet(tmp_path / f"{name}.parquet")
        missing += [c for c in df.columns if c not in documented]
    missing += [k for k in res.events["kind"].unique() if k not in documented]
    missing += [m for m in res.timeseries["metric"].unique() if m not in documented]
    assert not missing, f"undocumented in docs/results.md: {missing}"


def test_readme_commands_match_ci() -> None:
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    commands = re.findall(r"```sh\n(.*?)\n```", readme, re.S)
    assert commands[1].strip() == ci.strip()
    assert "factory run scenarios/flexible_cell.toml" in commands[0]


def test_readme_examples_name_valid_scenarios_and_overrides(capsys) -> None:
    # every `factory run/validate` line of the README loads, with its --set overrides
    import shlex

    from factory.cli import main

    readme = (ROOT / "README.md").read_text()
    checked = 0
    for block in re.findall(r"```sh\n(.*?)\n```", readme, re.S):
        for line in block.splitlines():
            words = shlex.split(line.split("#", 1)[0].split("&&")[-1])
            if len(words) < 3 or words[0].rsplit("/", 1)[-1] != "factory" or words[1] not in ("run", "validate"):
                continue
            args = ["validate", str(ROOT / words[2])]
            for i, w in enumerate(words):
                if w == "--set":
                    args += ["--set", words[i + 1]]
            assert main(args) == 0, line
            checked += 1
    capsys.readouterr()
    assert checked >= 6

"""Provenance covers every input: a scenario records each file it reads (path, sha256 of the
bytes parsed) and ``inputs_sha256`` over them, beside ``scenario_sha256`` of the TOML alone."""

from __future__ import annotations

import csv
import hashlib
import json
import pathlib
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import factory
from factory.agents import hello_of
from factory.provenance import Input, inputs_sha256, version_changes, versions
from factory.scenario import load, loads

ROOT = Path(__file__).resolve().parents[2]
PRODUCT_FILES = ("bom.csv", "machine_files.csv", "process_plan.csv", "variants.toml")


@pytest.fixture
def bandit(tmp_path: Path) -> Path:
    """A copy of the Bandit scenario and its product folder; returns the scenario file."""
    shutil.copy(ROOT / "scenarios" / "bandit.toml", tmp_path / "bandit.toml")
    shutil.copytree(ROOT / "scenarios" / "bandit", tmp_path / "bandit")
    return tmp_path / "bandit.toml"


def ppm_column(bom: Path) -> list[float]:
    """The supplier_ppm column of a BOM, read with the csv module (not the loader)."""
    with bom.open(newline="", encoding="utf-8") as fh:
        return [float(row["supplier_ppm"] or 0) for row in csv.DictReader(fh)]


def add_ppm(bom: Path, part: str, extra: float) -> None:
    """Add ``extra`` ppm to the line of ``part`` (rewrites the CSV, quoting as it was)."""
    with bom.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    col = rows[0].index("supplier_ppm")
    (line,) = [r for r in rows[1:] if r[0] == part]
    line[col] = f"{float(line[col]) + extra:g}"
    with bom.open("w", newline="", encoding="utf-8") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)


def documented_sha256(inputs: dict[str, str]) -> str:
    """inputs_sha256 as docs/results.md defines it, written out again."""
    text = "".join(f"{path}\0{digest}\n" for path, digest in sorted(inputs.items()))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def test_bandit_records_its_four_product_files(bandit: Path) -> None:
    scn = load(bandit)
    files = {
        f"bandit/{n}": hashlib.sha256((bandit.parent / "bandit" / n).read_bytes()).hexdigest() for n in PRODUCT_FILES
    }
    assert {i.path: i.sha256 for i in scn.inputs} == files
    assert [i.path for i in scn.inputs] == sorted(files)
    assert scn.inputs_sha256 == documented_sha256(files)
    assert scn.sha256 == hashlib.sha256(bandit.read_bytes()).hexdigest()  # the TOML alone


def test_more_ppm_on_one_bom_line_changes_the_inputs_not_the_scenario_hash(bandit: Path) -> None:
    bom = bandit.parent / "bandit" / "bom.csv"
    before = load(bandit)
    assert sum(ppm_column(bom)) == 21600 == sum(b.supplier_ppm for b in before.product.bom)  # type: ignore[union-attr]
    add_ppm(bom, "RES-10K", 5000)
    after = load(bandit)
    assert sum(ppm_column(bom)) == 26600 == sum(b.supplier_ppm for b in after.product.bom)  # type: ignore[union-attr]
    assert after.sha256 == before.sha256
    assert after.inputs_sha256 != before.inputs_sha256
    old, new = ({i.path: i.sha256 for i in s.inputs} for s in (before, after))
    assert {p for p in old if old[p] != new[p]} == {"bandit/bom.csv"}
    assert new["bandit/bom.csv"] == hashlib.sha256(bom.read_bytes()).hexdigest()
    assert after.inputs_sha256 == documented_sha256(new)


def test_each_product_file_is_read_once(bandit: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The hash is of the bytes parsed: one read per file, none of it a second read for hashing."""
    reads: list[str] = []
    real = pathlib.Path.read_bytes
    real_text = pathlib.Path.read_text

    def read_bytes(self: Path) -> bytes:
        reads.append(self.name)
        return real(self)

    def read_text(self: Path, *args: object, **kwargs: object) -> str:
        reads.append(self.name)
        return real_text(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(pathlib.Path, "read_bytes", read_bytes)
    monkeypatch.setattr(pathlib.Path, "read_text", read_text)
    load(bandit)
    assert sorted(reads) == sorted(["bandit.toml", *PRODUCT_FILES])


def test_run_results_carry_the_inputs(bandit: Path, tmp_path: Path) -> None:
    res = factory.run(bandit, until="2m", warmup="0s", events="none")
    prov = res.provenance
    scn = load(bandit)
    assert prov["inputs"] == [{"path": i.path, "sha256": i.sha256} for i in scn.inputs]
    assert prov["inputs_sha256"] == scn.inputs_sha256 and prov["scenario_sha256"] == scn.sha256
    assert prov["results_schema"] == factory.RESULTS_SCHEMA_VERSION == 2
    res.save(tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["provenance"]["inputs"] == prov["inputs"]
    assert summary["provenance"]["inputs_sha256"] == documented_sha256({i.path: i.sha256 for i in scn.inputs})
    assert summary["results_schema"] == 2


def test_in_memory_scenarios_have_no_inputs_unless_they_point_at_files(
    bandit: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scn = loads((ROOT / "scenarios" / "two_machines.toml").read_text())
    assert scn.inputs == () and scn.inputs_sha256 == hashlib.sha256(b"").hexdigest()
    # an in-memory scenario's product folder is relative to the current folder
    monkeypatch.chdir(bandit.parent)
    mem = loads(bandit.read_text())
    assert mem.path == "<memory>"
    assert mem.inputs == load(bandit).inputs


def test_paths_are_relative_to_the_scenario_folder_and_normalised(bandit: Path) -> None:
    sub = bandit.parent / "lines"
    sub.mkdir()
    text = bandit.read_text()
    assert '\ndir = "bandit"\n' in text
    (sub / "b.toml").write_text(text.replace('\ndir = "bandit"\n', '\ndir = "./../bandit/"\n'))
    scn = load(sub / "b.toml")
    assert [i.path for i in scn.inputs] == [f"../bandit/{n}" for n in PRODUCT_FILES]
    assert scn.inputs == tuple(Input(f"../{i.path}", i.sha256) for i in load(bandit).inputs)


def test_the_loader_opens_no_file_it_does_not_record() -> None:
    """Every shipped scenario, loaded under an audit hook (in a fresh process): the files
    opened are the scenario and its recorded inputs, nothing else."""
    script = r"""
import json, sys
from pathlib import Path
from factory.scenario import load
paths = sorted(Path("scenarios").glob("*.toml"))
for p in paths:
    load(p)  # imports, registries and caches first
opened = []
sys.addaudithook(lambda ev, args: opened.append(str(args[0])) if ev == "open" and isinstance(args[0], str) else None)
out = {}
for p in paths:
    opened.clear()
    scn = load(p)
    out[str(p)] = {"opened": sorted(set(opened)), "inputs": [i.path for i in scn.inputs]}
print(json.dumps(out))
"""
    res = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    found = json.loads(res.stdout)
    assert len(found) == len(list((ROOT / "scenarios").glob("*.toml"))) >= 6
    for scenario, seen in found.items():
        folder = Path(scenario).parent
        assert seen["opened"] == sorted([scenario, *(str(folder / p) for p in seen["inputs"])]), scenario
    assert found["scenarios/bandit.toml"]["inputs"] == [f"bandit/{n}" for n in PRODUCT_FILES]


def test_agents_are_told_the_inputs_hash(bandit: Path) -> None:
    scn = load(bandit)
    assert hello_of(scn, 1, [])["inputs_sha256"] == scn.inputs_sha256


def test_version_changes_name_old_and_new() -> None:
    now = versions()
    assert set(now) >= {"factory", "python", "numpy", "simpy", "pandas", "pydantic"}
    assert now["factory"] == factory.__version__
    assert version_changes(now, dict(now)) == []
    assert version_changes({**now, "numpy": "0.1"}, now) == [f"numpy 0.1 -> {now['numpy']}"]
    assert version_changes({"a": "1"}, {"b": "2"}) == ["a 1 -> none", "b none -> 2"]
    assert inputs_sha256([Input("b", "2"), Input("a", "1")]) == documented_sha256({"a": "1", "b": "2"})

"""A campaign store refuses to mix models: a resume whose inputs, versions or store format
differ from the manifest's exits 2 with one line naming what differs."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from factory.campaign import run_campaign
from factory.campaign.store import MANIFEST, STORE_FORMAT
from factory.cli import main
from factory.provenance import inputs_sha256, versions
from factory.scenario import load

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def campaign(tmp_path: Path) -> Path:
    """A short campaign (1 replication of 2 min) over a copy of the Bandit line, whose two
    design points read different BOMs (a factor points the second at bom_b.csv)."""
    shutil.copy(ROOT / "scenarios" / "bandit.toml", tmp_path / "bandit.toml")
    shutil.copytree(ROOT / "scenarios" / "bandit", tmp_path / "bandit")
    shutil.copy(tmp_path / "bandit" / "bom.csv", tmp_path / "bandit" / "bom_b.csv")
    path = tmp_path / "c.toml"
    path.write_text(
        '[campaign]\nname = "prov"\nscenario = "bandit.toml"\nreplications = 1\nuntil = "2m"\nwarmup = "0s"\n\n'
        '[[factors]]\nname = "bom"\nkey = "product.bom"\nvalues = ["bom.csv", "bom_b.csv"]\n',
        encoding="utf-8",
    )
    return path


def add_ppm(bom: Path, part: str, extra: float) -> None:
    with bom.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    col = rows[0].index("supplier_ppm")
    (line,) = [r for r in rows[1:] if r[0] == part]
    line[col] = f"{float(line[col]) + extra:g}"
    with bom.open("w", newline="", encoding="utf-8") as fh:
        csv.writer(fh, lineterminator="\n").writerows(rows)


def resume(campaign: Path, out: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[int, str]:
    code = main(["campaign", str(campaign), "--out", str(out), "--progress", "never", *extra])
    return code, capsys.readouterr().err


#: One replication of one hour of the two-machine example (no inputs): the manifest checks only.
SHORT = ("--only", "0:0", "--until", "1h")


def test_resume_after_a_bom_line_changed_exits_2_naming_the_file(
    campaign: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    run_campaign(campaign, out=out)
    # the manifest: every file either design point reads, their hash, the versions
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["store_format"] == STORE_FORMAT == 2
    a = load(campaign.parent / "bandit.toml")
    b = load(campaign.parent / "bandit.toml", ["product.bom='bom_b.csv'"])
    union = sorted({*a.inputs, *b.inputs})
    assert {"bandit/bom.csv", "bandit/bom_b.csv"} <= {i.path for i in union} and len(union) == 5
    assert manifest["inputs"] == [i.as_dict() for i in union]
    assert manifest["inputs_sha256"] == inputs_sha256(union)
    assert manifest["versions"] == versions()
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "replications").iterdir()}
    assert len(stamps) == 2
    # unchanged: the resume reads everything back and runs nothing
    assert resume(campaign, out, capsys) == (0, "")
    assert {p.name: p.stat().st_mtime_ns for p in (out / "replications").iterdir()} == stamps
    # one BOM line with 5000 ppm more: another model; the resume is refused, naming the file
    bom = campaign.parent / "bandit" / "bom.csv"
    add_ppm(bom, "RES-10K", 5000)
    code, err = resume(campaign, out, capsys)
    assert code == 2
    assert err == f"error: {bom}:0: input bandit/bom.csv changed since {out} was started (use a new --out)\n"
    assert {p.name: p.stat().st_mtime_ns for p in (out / "replications").iterdir()} == stamps


def test_a_file_only_one_design_point_reads_is_covered(
    campaign: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    run_campaign(campaign, out=out, only="bom=bom.csv|none")
    bom_b = campaign.parent / "bandit" / "bom_b.csv"
    add_ppm(bom_b, "RES-10K", 5000)
    code, err = resume(campaign, out, capsys)
    assert code == 2
    assert err == f"error: {bom_b}:0: input bandit/bom_b.csv changed since {out} was started (use a new --out)\n"


def test_resume_under_other_versions_exits_2_naming_them(
    data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert resume(data / "basic.toml", out, capsys, *SHORT) == (0, "")
    mpath = out / MANIFEST
    manifest = json.loads(mpath.read_text())
    now = versions()
    manifest["versions"].update(numpy="1.0.0", factory="0.0.1")
    mpath.write_text(json.dumps(manifest, indent=2))
    code, err = resume(data / "basic.toml", out, capsys, *SHORT)
    assert code == 2
    assert err == (
        f"error: {mpath}:0: {out} was started under other versions: factory 0.0.1 -> {now['factory']}, "
        f"numpy 1.0.0 -> {now['numpy']} (resume under those versions, or use a new --out)\n"
    )


@pytest.mark.parametrize(
    ("found", "message"),
    [
        (1, "store format 1 (expected 2): started by an older factory, which did not record the inputs and versions"),
        (None, "no store format (expected 2): started by an older factory"),
        (3, "store format 3 (expected 2): started by a newer factory (use it, or a new --out)"),
    ],
)
def test_a_store_of_another_format_exits_2(
    data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], found: int | None, message: str
) -> None:
    out = tmp_path / "out"
    assert resume(data / "basic.toml", out, capsys, *SHORT) == (0, "")
    mpath = out / MANIFEST
    manifest = json.loads(mpath.read_text())
    if found is None:
        del manifest["store_format"]
    else:
        manifest["store_format"] = found
    if found == 1:  # as format 1 wrote it
        for key in ("inputs", "inputs_sha256", "versions"):
            del manifest[key]
    mpath.write_text(json.dumps(manifest, indent=2))
    code, err = resume(data / "basic.toml", out, capsys, *SHORT)
    assert code == 2
    assert err.startswith(f"error: {mpath}:0: {message}") and err.count("\n") == 1, err

"""Product data files (BOM, variants, process plan, machine files) are validated like
scenarios: one line naming the file, the line and the column, exit code 2."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

import factory
from factory.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def bandit(tmp_path: Path) -> Path:
    shutil.copy(ROOT / "scenarios" / "bandit.toml", tmp_path / "bandit.toml")
    shutil.copytree(ROOT / "scenarios" / "bandit", tmp_path / "bandit")
    return tmp_path


def edit(path: Path, change: Callable[[list[str]], None]) -> None:
    lines = path.read_text(encoding="utf-8").splitlines()
    change(lines)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def line_of(path: Path, start: str) -> int:
    return next(i for i, ln in enumerate(path.read_text().splitlines(), 1) if ln.startswith(start))


def replace_in(lines: list[str], start: str, old: str, new: str) -> None:
    i = next(i for i, ln in enumerate(lines) if ln.startswith(start))
    assert old in lines[i]
    lines[i] = lines[i].replace(old, new, 1)


def validate(bandit: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["validate", str(bandit / "bandit.toml")])
    err = capsys.readouterr().err.strip()
    return code, err


def test_the_shipped_product_data_load(bandit: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert validate(bandit, capsys)[0] == 0
    scn = factory.load_scenario(bandit / "bandit.toml")
    assert scn.product is not None
    assert len(scn.product.variants()) == 32
    assert {scn.product.parts_per_unit(v) for v in scn.product.variants()} == {130}


@pytest.mark.parametrize(
    ("file", "start", "old", "new", "field", "message"),
    [
        ("bom.csv", "RES-10K,", ",4,tape", ",four,tape", "qty", "got 'four' (expected a whole number >= 1)"),
        ("bom.csv", "RES-10K,", ",tape,", ",reel,", "presentation", "got 'reel' (expected one of:"),
        ("bom.csv", "RES-10K,", "place-R01", "place-R99", "operation", "place-R99"),
        ("bom.csv", "RES-10K,", ",no,", ",maybe,", "key", "got 'maybe' (expected yes or no)"),
        ("bom.csv", "RES-10K,", ",,30", ",band=Z,30", "options", "'Z'"),
        ("bom.csv", "RES-10K,", ",,30", ",,-5", "supplier_ppm", "got '-5' (expected a number >= 0)"),
        ("machine_files.csv", "R01,R01-SMT", ",4.0,", ",slow,", "load_s", "got 'slow' (expected a number >= 0)"),
        ("process_plan.csv", "30,rftest", "RF-{band}", "RF-{colour}", "program", "colour"),
    ],
)
def test_a_bad_value_is_one_line_with_file_line_and_column(
    bandit: Path,
    capsys: pytest.CaptureFixture[str],
    file: str,
    start: str,
    old: str,
    new: str,
    field: str,
    message: str,
) -> None:
    path = bandit / "bandit" / file
    line = line_of(path, start)
    edit(path, lambda lines: replace_in(lines, start, old, new))
    code, err = validate(bandit, capsys)
    assert code == 2
    assert "\n" not in err and "Traceback" not in err
    assert err.startswith(f"error: {path}:{line}: {field}: "), err
    assert message in err


def test_a_program_missing_from_the_machine_files_is_an_error_not_a_default(
    bandit: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    files = bandit / "bandit" / "machine_files.csv"
    edit(files, lambda lines: lines.remove(next(ln for ln in lines if ln.startswith("rftest,RF-C,"))))
    plan = bandit / "bandit" / "process_plan.csv"
    code, err = validate(bandit, capsys)
    assert code == 2
    assert err.startswith(f"error: {plan}:{line_of(plan, '30,rftest')}: program: program 'RF-C' for 'rftest'")
    assert "a missing program is an error" in err


def test_option_shares_must_sum_to_one(bandit: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = bandit / "bandit" / "variants.toml"
    line = line_of(path, "mix = [0.4, 0.3, 0.2, 0.1]")
    edit(path, lambda lines: replace_in(lines, "mix = [0.4, 0.3, 0.2, 0.1]", "0.1]", "0.2]"))
    code, err = validate(bandit, capsys)
    assert code == 2
    assert err == f"error: {path}:{line}: options.band.mix: shares sum to 1.1 (expected 1)"


def test_a_missing_column_is_named(bandit: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = bandit / "bandit" / "bom.csv"
    edit(path, lambda lines: [lines.__setitem__(i, ",".join(ln.split(",")[:-1])) for i, ln in enumerate(lines[:1])])
    code, err = validate(bandit, capsys)
    assert code == 2
    assert f"{path}:1: supplier_ppm: missing column" in err

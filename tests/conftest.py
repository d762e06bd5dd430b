"""Shared fixtures: the repository root and runners for scenario text."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

import factory

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def root() -> Path:
    return ROOT


def _scenario(body: str, until: str = "10h", warmup: str = "0s", name: str = "test") -> factory.Scenario:
    head = f'[scenario]\nname = "{name}"\nuntil = "{until}"\nwarmup = "{warmup}"\n'
    return factory.loads_scenario(head + body)


@pytest.fixture
def scenario() -> Callable[..., factory.Scenario]:
    """``scenario(body, until="10h", warmup="0s")``: a scenario from TOML tables."""
    return _scenario


@pytest.fixture
def run_toml() -> Callable[..., factory.RunResult]:
    """``run_toml(body, until=..., warmup=..., seed=..., events=...)``: run TOML tables."""

    def run(body: str, until: str = "10h", warmup: str = "0s", **kw: Any) -> factory.RunResult:
        kw.setdefault("events", "full")
        return factory.run(_scenario(body, until, warmup), **kw)

    return run


@pytest.fixture
def data() -> Path:
    """The data files of the campaign tests (tests/campaign/data)."""
    return ROOT / "tests" / "campaign" / "data"


@pytest.fixture
def campaign_copy(tmp_path: Path) -> Path:
    """tests/campaign/data/basic.toml in tmp_path, its scenario path made absolute (so it can be edited)."""
    scenario = (ROOT / "scenarios" / "two_machines.toml").as_posix()
    text = (ROOT / "tests" / "campaign" / "data" / "basic.toml").read_text()
    path = tmp_path / "basic.toml"
    path.write_text(text.replace("../../../scenarios/two_machines.toml", scenario))
    return path

"""The shipped scenarios' digests, pinned: a change that claims to change no behaviour
(moves, splits, refactors) must leave every one of them as it is.

A change that is meant to change the model regenerates the table on purpose and says
so in its commit::

    python tests/test_pinned_digests.py --write
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

import factory

ROOT = Path(__file__).resolve().parents[1]
TABLE = Path(__file__).with_name("data") / "pinned_digests.json"

#: scenario file -> (seed, horizon): short horizons keep the test fast; each still runs
#: every kind of station, computer and fault of its scenario.
CASES: dict[str, tuple[int, str]] = {
    "scenarios/two_machines.toml": (3, "100h"),
    "scenarios/flexible_cell.toml": (3, "8h"),
    "scenarios/robot_line.toml": (3, "8h"),
    "scenarios/robot_cell.toml": (3, "100h"),
    "scenarios/drilling_cell.toml": (3, "100h"),
    "scenarios/bandit.toml": (3, "2h"),
}


def _measure(path: str) -> dict[str, object]:
    seed, until = CASES[path]
    res = factory.run(ROOT / path, seed=seed, until=until)
    return {"digest": res.digest(), "parts_out": int(res.kpis["parts_out"]), "events": res.events_processed}


@pytest.mark.timeout(300)
@pytest.mark.parametrize("path", sorted(CASES))
def test_shipped_scenario_digest_is_pinned(path: str) -> None:
    pinned = json.loads(TABLE.read_text(encoding="utf-8"))
    assert path in pinned, f"{path} has no pinned digest: run python {Path(__file__).name} --write"
    assert _measure(path) == pinned[path]


def test_every_shipped_scenario_is_pinned() -> None:
    shipped = {str(p.relative_to(ROOT)) for p in (ROOT / "scenarios").glob("*.toml")}
    assert shipped == set(CASES)


if __name__ == "__main__":  # pragma: no cover - the regeneration command
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_pinned_digests.py --write")
    table = {path: _measure(path) for path in sorted(CASES)}
    TABLE.write_text(json.dumps(table, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {TABLE}")

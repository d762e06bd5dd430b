"""What a run holds in memory does not grow with its horizon (issue 15, item 1).

The recorder and the bus hand the rows of the large tables (parts, components, events,
messages, the time series) to the results' Parquet writers every ``flush_rows`` rows.
With a small flush size, a run 10x longer (6 h against 36 min) holds no more rows than the short one (at most
the flush size and the messages in flight), and the tables it writes are the same rows as
a run that flushed nothing before its end: nothing lost, nothing reordered.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
import pytest

import factory
from factory.scenario.build import Model

FLEX = Path(__file__).resolve().parents[1] / "scenarios" / "flexible_cell.toml"
TABLES = ("parts", "events", "components", "messages", "timeseries")
FLUSH = 200


def _run(until: str, flush_rows: int | None) -> tuple[factory.RunResult, dict[str, int]]:
    """Run the flexible cell to ``until``, streaming every ``flush_rows`` rows (None: the
    default size, larger than these runs); the most rows each holder held at a progress mark."""
    held: dict[str, int] = {}
    models: list[Model] = []

    def on_model(model: Model) -> None:
        models.append(model)
        if flush_rows is not None:
            rec = model.sim.recorder
            rec.stream(rec.sinks, flush_rows=flush_rows)
            assert model.bus is not None and model.bus.records.sink is not None
            model.bus.records.stream(model.bus.records.sink, flush_rows=flush_rows)

    def progress(now: float, until: float) -> None:
        model = models[0]
        rec = model.sim.recorder
        bus = model.bus
        counts = {
            "parts": len(rec.parts.id),
            "components": len(rec.components.time_s),
            "events": len(rec.kept),
            "series": len(rec.series["time_s"]),
            "messages": len(bus.records) if bus is not None else 0,
        }
        for key, n in counts.items():
            held[key] = max(held.get(key, 0), n)

    res = factory.run(FLEX, until=until, warmup="10m", on_model=on_model, progress=progress)
    return res, held


@pytest.fixture(scope="module")
def runs() -> dict[str, Any]:
    short, held_short = _run("36m", FLUSH)
    long, held_long = _run("6h", FLUSH)
    reference, _ = _run("6h", None)
    yield {"short": short, "long": long, "reference": reference, "held_short": held_short, "held_long": held_long}
    for res in (short, long, reference):
        res.close()


def test_held_rows_do_not_grow_with_the_horizon(runs: dict[str, Any]) -> None:
    long = runs["long"]
    assert long.rows("events") > 10 * FLUSH and long.rows("parts") > 3 * FLUSH  # the flushes did happen
    assert long.rows("messages") > 3 * FLUSH
    for key, n in runs["held_long"].items():
        bound = 2 * FLUSH if key == "messages" else FLUSH  # messages: the finished ones, and those in flight
        assert n <= bound, f"{key}: {n} rows held at 6 h (flush size {FLUSH})"
        assert n <= max(2 * runs["held_short"][key], bound), key


def test_streamed_tables_are_the_rows_of_an_unflushed_run(runs: dict[str, Any]) -> None:
    long, ref = runs["long"], runs["reference"]
    assert long.digest() == ref.digest()
    for name in TABLES:
        pd.testing.assert_frame_equal(getattr(long, name), getattr(ref, name), check_exact=True, obj=name)
    assert long.kpis.keys() == ref.kpis.keys()
    assert {k: v for k, v in long.kpis.items() if v == v} == {k: v for k, v in ref.kpis.items() if v == v}


def test_a_closed_result_keeps_what_it_read_and_removes_its_folder(tmp_path: Path) -> None:
    with factory.run(FLEX, until="36m", warmup="10m") as res:
        folder = res._folder
        assert folder is not None and folder.path.is_dir()
        parts = res.parts
    assert not folder.path.exists()
    assert res.parts is parts
    with pytest.raises(ValueError, match="closed"):
        _ = res.events
    with pytest.raises(ValueError, match="closed"):
        res.save(tmp_path / "out")
    assert not (tmp_path / "out" / "summary.json").exists()  # no half-written results folder


def test_a_saved_result_reads_the_saved_folder(tmp_path: Path) -> None:
    res = factory.run(FLEX, until="36m", warmup="10m")
    temp = res._folder.path if res._folder is not None else None
    out = res.save(tmp_path / "out")
    assert temp is not None and not temp.exists()
    assert (out / "summary.json").is_file()
    events = pd.read_parquet(out / "events.parquet")
    pd.testing.assert_frame_equal(res.events, events)
    again = res.save(tmp_path / "again")
    pd.testing.assert_frame_equal(pd.read_parquet(again / "messages.parquet"), res.messages)
    res.close()
    assert out.is_dir() and (out / "parts.parquet").is_file()  # close leaves a saved folder alone

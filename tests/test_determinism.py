"""Same scenario and seed -> same digest: across runs, processes and options."""

from __future__ import annotations

import subprocess
import sys

import pytest

import factory

SCENARIO = """
[scenario]
name = "det"
until = "20h"
warmup = "1h"
[crews.c]
size = 1
[[sources]]
name = "in"
part = { a = 0.6, b = 0.4 }
interarrival = { dist = "exponential", mean = "70s" }
to = "m1"
[[stations]]
name = "m1"
servers = 2
process = { dist = "lognormal", mean = "100s", sd = "40s" }
buffer = 4
setup = { dist = "uniform", low = "5s", high = "15s" }
failures = { ttf = { dist = "weibull", shape = 1.5, scale = "3h" }, ttr = { dist = "exponential", mean = "10m" }, crew = "c" }
to = { m2 = 0.7, m3 = 0.3 }
[[stations]]
name = "m2"
process = { dist = "triangular", low = "20s", mode = "50s", high = "90s" }
buffer = 2
to = "out"
[[stations]]
name = "m3"
process = { dist = "normal", mean = "60s", sd = "10s" }
failures = { ttf = { dist = "exponential", mean = "2h" }, ttr = "5m", crew = "c", clock = "busy", policy = "scrap" }
to = "out"
[[sinks]]
name = "out"
"""


def digest(seed: int, **kw) -> str:
    return factory.run(factory.loads_scenario(SCENARIO), seed=seed, **kw).digest()


def test_same_seed_same_digest_in_one_process() -> None:
    assert digest(5) == digest(5)


def test_different_seed_different_digest() -> None:
    assert digest(5) != digest(6)


def test_digest_does_not_depend_on_what_is_kept_or_on_progress() -> None:
    ref = digest(5, events="full")
    assert digest(5, events="none") == ref
    assert digest(5, events="summary") == ref
    assert digest(5, progress=lambda now, until: None) == ref


def test_two_simulations_in_one_process_do_not_interfere() -> None:
    scn = factory.loads_scenario(SCENARIO)
    a, b = factory.Simulation(5), factory.Simulation(5)
    ma, mb = factory.build(scn, a), factory.build(scn, b)
    assert ma.nodes.keys() == mb.nodes.keys()
    for t in (3600.0, 7200.0, 72000.0):  # interleave them
        a.run(t)
        b.run(t)
    a.finish()
    b.finish()
    assert a.recorder.digest() == b.recorder.digest() == digest(5, warmup="0s")


@pytest.mark.timeout(120)
def test_same_digest_in_another_process(tmp_path) -> None:
    path = tmp_path / "det.toml"
    path.write_text(SCENARIO)
    code = f"import factory; print(factory.run({str(path)!r}, seed=5).digest())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=100, check=True)
    assert out.stdout.strip() == digest(5)


def test_adding_a_station_leaves_other_streams_alone() -> None:
    # common random numbers: a new, unconnected line must not change m1's draws
    extra = (
        SCENARIO
        + """
[[sources]]
name = "in2"
part = "z"
interarrival = "30s"
to = "other"
[[stations]]
name = "other"
process = { dist = "exponential", mean = "20s" }
to = "out"
"""
    )

    def m1_starts(text: str) -> list[float]:
        res = factory.run(factory.loads_scenario(text), seed=5, events="full")
        e = res.events
        return e.loc[(e["kind"] == "start") & e["entity"].str.startswith("cells/m1/"), "time_s"].tolist()

    assert m1_starts(SCENARIO) == m1_starts(extra)


def test_digest_recomputed_from_the_documented_canonical_log(tmp_path) -> None:
    import hashlib

    import pandas as pd

    res = factory.run(factory.loads_scenario(SCENARIO), seed=5, events="full")
    res.save(tmp_path)
    ev = pd.read_parquet(tmp_path / "events.parquet")
    assert len(ev) == res.events_logged
    times = hashlib.sha256(ev["time_s"].to_numpy("<f8").tobytes()).digest()
    lines = "".join(
        f"{k}\t{e}\t{p}\t{i}\n" for k, e, p, i in ev[["kind", "entity", "part", "info"]].itertuples(index=False)
    )
    assert hashlib.sha256(times + hashlib.sha256(lines.encode()).digest()).hexdigest() == res.digest()

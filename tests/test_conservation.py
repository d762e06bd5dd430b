"""Conservation of parts, exactly, over the observation window [warmup, until].

For every scenario and seed:

    wip_start + parts_in == parts_out + parts_scrapped + parts_consumed + wip_end

and every KPI count equals the count taken directly from the per-part table
``res.parts`` (one row per part: id, type, origin, entered_s, left_s, fate,
where), and from the per-station table. Parts dropped by a source with
``on_full = "drop"`` never enter the system: they appear only in ``parts_lost``
(fate ``lost``, no entry time), never in parts_in, WIP or any exit count.

Scenarios: a plain line with finite buffers and blocking, a line with a defect
rate and a vision station that scraps (and one that sends rejects to rework in a
loop), an assembly with a bill of materials, a dropping source, failures with
policy ``scrap`` (both clocks, with a repair crew), and a mixed model with all of
these and probability routing. Each runs with and without a warm-up.

Every run also passes :func:`check_little` (the exact WIP identity and Little's
law with all departures).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from support import check_little

import factory
from factory.reports import wip_integral_from_parts

FATES = {"out", "scrap", "consume", "lost", "wip"}

HEADER = """
[scenario]
name = "{name}"
until = "40h"
warmup = "2h"
"""

PLAIN = """
[[sources]]
name = "in"
part = "w"
interarrival = { dist = "exponential", mean = "60s" }
to = "m1"
[[stations]]
name = "m1"
buffer = 3
process = { dist = "exponential", mean = "50s" }
to = "m2"
[[stations]]
name = "m2"
buffer = 1
process = { dist = "exponential", mean = "55s" }
to = "m3"
[[stations]]
name = "m3"
servers = 2
buffer = 0
process = { dist = "lognormal", mean = "100s", sd = "40s" }
to = "out"
[[sinks]]
name = "out"
"""

VISION_SCRAP = """
[[sources]]
name = "in"
part = "w"
interarrival = { dist = "exponential", mean = "60s" }
to = "m1"
[[stations]]
name = "m1"
buffer = 4
defect_rate = 0.05
process = { dist = "exponential", mean = "45s" }
to = "insp"
[[stations]]
name = "insp"
kind = "vision"
buffer = 2
process = "2s"
recognition = 0.98
miss = 0.1
false_reject = 0.01
to = "out"
[[sinks]]
name = "out"
"""

VISION_REWORK = """
[[sources]]
name = "in"
part = "w"
interarrival = { dist = "exponential", mean = "60s" }
to = "m1"
[[stations]]
name = "m1"
defect_rate = 0.1
process = { dist = "exponential", mean = "40s" }
to = "insp"
[[stations]]
name = "insp"
kind = "vision"
process = { dist = "uniform", low = "1s", high = "3s" }
recognition = 0.95
miss = 0.3
false_reject = 0.02
reject_to = "rework"
to = "out"
[[stations]]
name = "rework"
defect_rate = 0.2
process = { dist = "exponential", mean = "120s" }
to = "insp"
[[sinks]]
name = "out"
"""

ASSEMBLY = """
[[sources]]
name = "bases"
part = "base"
interarrival = { dist = "exponential", mean = "60s" }
to = "asm"
[[sources]]
name = "screws"
part = "screw"
interarrival = { dist = "exponential", mean = "14s" }
to = "asm"
[[stations]]
name = "asm"
kind = "assembly"
bom = { base = 1, screw = 4 }
buffer = 5
process = { dist = "exponential", mean = "40s" }
to = "out"
[[sinks]]
name = "out"
"""

DROP = """
[[sources]]
name = "in"
part = "w"
interarrival = { dist = "exponential", mean = "30s" }
to = "m1"
on_full = "drop"
[[stations]]
name = "m1"
buffer = 2
process = { dist = "exponential", mean = "40s" }
to = "m2"
[[stations]]
name = "m2"
buffer = 1
process = { dist = "exponential", mean = "35s" }
to = "out"
[[sinks]]
name = "out"
"""

FAILURES_SCRAP = """
[crews.fitters]
size = 1
[[sources]]
name = "in"
part = "w"
interarrival = { dist = "exponential", mean = "60s" }
to = "m1"
[[stations]]
name = "m1"
buffer = 5
process = { dist = "exponential", mean = "40s" }
failures = { ttf = { dist = "exponential", mean = "10m" }, ttr = { dist = "exponential", mean = "1m" }, clock = "always", policy = "scrap" }
to = "m2"
[[stations]]
name = "m2"
servers = 2
buffer = 2
process = { dist = "exponential", mean = "70s" }
failures = [
  { name = "jam", ttf = { dist = "exponential", mean = "5m" }, ttr = { dist = "exponential", mean = "30s" }, clock = "busy", policy = "scrap", crew = "fitters" },
  { name = "drift", ttf = { dist = "exponential", mean = "30m" }, ttr = { dist = "fixed", value = "2m" }, clock = "always", policy = "restart", crew = "fitters" },
]
to = "out"
[[sinks]]
name = "out"
"""

MIXED = """
[crews.fitters]
size = 1
[[sources]]
name = "bodies"
part = "body"
interarrival = { dist = "exponential", mean = "50s" }
to = "split"
on_full = "drop"
[[sources]]
name = "pins"
part = "pin"
interarrival = { dist = "exponential", mean = "20s" }
to = "asm"
[[stations]]
name = "split"
buffer = 1
process = { dist = "exponential", mean = "10s" }
to = { ma = 0.6, mb = 0.4 }
[[stations]]
name = "ma"
buffer = 2
defect_rate = 0.08
process = { dist = "exponential", mean = "60s" }
failures = { ttf = { dist = "exponential", mean = "15m" }, ttr = { dist = "exponential", mean = "2m" }, policy = "scrap", crew = "fitters" }
to = "asm"
[[stations]]
name = "mb"
buffer = 2
process = { dist = "triangular", low = "40s", mode = "80s", high = "120s" }
failures = { ttf = { dist = "exponential", mean = "20m" }, ttr = { dist = "exponential", mean = "3m" }, clock = "busy", policy = "resume", crew = "fitters" }
to = "asm"
[[stations]]
name = "asm"
kind = "assembly"
bom = { body = 1, pin = 2 }
buffer = 3
process = { dist = "exponential", mean = "30s" }
to = "insp"
[[stations]]
name = "insp"
kind = "vision"
process = "3s"
recognition = 0.99
miss = 0.2
false_reject = 0.01
to = "out"
[[sinks]]
name = "out"
"""

SCENARIOS = {
    "plain-line": PLAIN,
    "vision-scrap": VISION_SCRAP,
    "vision-rework-loop": VISION_REWORK,
    "assembly-bom": ASSEMBLY,
    "source-drop": DROP,
    "failures-scrap": FAILURES_SCRAP,
    "mixed": MIXED,
}

#: (seed, warmup) combinations every scenario runs with.
RUNS = [(1, "2h"), (2, "0s"), (3, "7h13m")]


def load(name: str) -> factory.Scenario:
    return factory.loads_scenario(HEADER.format(name=name) + SCENARIOS[name])


def counts_from_parts(parts: pd.DataFrame, warmup_s: float) -> dict[str, int]:
    """The KPI counts recomputed from the per-part table."""
    entered = parts["entered_s"].to_numpy(float)
    left = parts["left_s"].to_numpy(float)
    fate = parts["fate"].to_numpy()
    lost = fate == "lost"
    # NaN compares False, so parts still inside (left NaN) are not "left in the window".
    left_in_window = left >= warmup_s
    return {
        "parts_in": int((~lost & (entered >= warmup_s)).sum()),
        "parts_out": int(((fate == "out") & left_in_window).sum()),
        "parts_scrapped": int(((fate == "scrap") & left_in_window).sum()),
        "parts_consumed": int(((fate == "consume") & left_in_window).sum()),
        "parts_lost": int((lost & left_in_window).sum()),
        "wip_end": int((fate == "wip").sum()),
        "wip_start": int((~lost & (entered < warmup_s) & ((fate == "wip") | left_in_window)).sum()),
    }


def check_conservation(res: factory.RunResult) -> None:
    k = res.kpis
    p = res.parts
    t0, t1 = res.warmup_s, res.until_s

    # -- the parts table is well formed ------------------------------------
    assert p["id"].is_unique
    assert set(p["fate"]) <= FATES
    entered = p["entered_s"].to_numpy(float)
    left = p["left_s"].to_numpy(float)
    fate = p["fate"].to_numpy()
    lost = fate == "lost"
    wip = fate == "wip"
    assert (np.isnan(entered) == lost).all(), "exactly the lost parts have no entry time"
    assert (np.isnan(left) == wip).all(), "exactly the parts still inside have no exit time"
    ok = ~lost & ~wip
    assert (left[ok] >= entered[ok]).all() and (left[~wip] <= t1).all() and (entered[~lost] <= t1).all()
    assert (p.loc[wip, "where"] == "").all()

    # -- where parts leave ---------------------------------------------------
    kinds = res.stations["kind"]
    paths = {kind: {f"cells/{n}" for n in kinds.index[kinds == kind]} for kind in set(kinds)}
    stations = {f"cells/{n}" for n in kinds.index[~kinds.isin(["source", "sink"])]}
    assert set(p.loc[fate == "out", "where"]) <= paths.get("sink", set())
    assert set(p.loc[fate == "scrap", "where"]) <= stations
    assert set(p.loc[fate == "consume", "where"]) <= paths.get("assembly", set())
    assert set(p.loc[lost, "where"]) <= paths["source"]
    assert (p.loc[lost, "where"] == p.loc[lost, "origin"]).all(), "a part is lost at its own source"

    # -- KPI counts == counts from the parts table -------------------------
    direct = counts_from_parts(p, t0)
    for key, value in direct.items():
        assert k[key] == value, (key, k[key], value)
    if t0 == 0:
        assert k["wip_start"] == 0

    # -- conservation, exactly -----------------------------------------------
    assert k["wip_start"] + k["parts_in"] == (
        k["parts_out"] + k["parts_scrapped"] + k["parts_consumed"] + k["wip_end"]
    ), k

    # -- dropped parts: only in parts_lost -----------------------------------
    lost_ids = set(p.loc[lost, "id"])
    assert lost_ids.isdisjoint(p.loc[~lost, "id"])
    src = res.stations[kinds == "source"]
    assert int(src["parts_lost"].sum()) == k["parts_lost"]
    # What the sources handed on after the warm-up is exactly parts_in (lost excluded).
    assert int(src["parts_out"].sum()) == k["parts_in"]
    by_origin = p[~lost & (p["entered_s"] >= t0)].groupby("origin").size()
    for name, row in src.iterrows():
        assert by_origin.get(f"cells/{name}", 0) == row["parts_out"]
    # Lost parts do not count in the WIP integral (they never entered).
    assert wip_integral_from_parts(p[~lost], t0, t1) == wip_integral_from_parts(p, t0, t1)

    # -- station table agrees ------------------------------------------------
    sinks = res.stations[kinds == "sink"]
    assert int(sinks["parts_in"].sum()) == k["parts_out"]
    assert int(res.stations["parts_scrapped"].sum()) == k["parts_scrapped"]
    scrap_where = p[(fate == "scrap") & (left >= t0)].groupby("where").size()
    for name, row in res.stations.iterrows():
        assert scrap_where.get(f"cells/{name}", 0) == row["parts_scrapped"], name

    # -- time-series WIP ends where the parts table says ----------------------
    assert k["wip_end"] == len(p[wip])


@pytest.mark.parametrize(("seed", "warmup"), RUNS)
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_conservation(name: str, seed: int, warmup: str) -> None:
    res = factory.run(load(name), seed=seed, warmup=warmup, events="summary")
    k = res.kpis
    check_conservation(res)
    check_little(res)
    # Each scenario really exercises what it is meant to.
    assert k["parts_out"] > 100
    if name in ("vision-scrap", "failures-scrap", "mixed"):
        assert k["parts_scrapped"] > 0
    else:
        assert k["parts_scrapped"] == 0
    if name in ("assembly-bom", "mixed"):
        assert k["parts_consumed"] > 0
    else:
        assert k["parts_consumed"] == 0
    if name in ("source-drop", "mixed"):
        assert k["parts_lost"] > 0
    else:
        assert k["parts_lost"] == 0
    if name == "plain-line":
        assert res.stations.loc["m1", "blocked_share"] > 0  # finite buffers do block


@pytest.mark.parametrize(("seed", "warmup"), RUNS)
def test_assembly_consumes_whole_kits(seed: int, warmup: str) -> None:
    """Every assembly consumes exactly its BOM (4 screws), and parts_consumed counts
    exactly the components of the kits taken in the window."""
    res = factory.run(load("assembly-bom"), seed=seed, warmup=warmup, events="summary")
    ev = res.events
    cons = ev[ev["kind"] == "consume"]
    p = res.parts.set_index("id")
    assert (p.loc[cons["part"], "type"] == "screw").all()
    assert (p.loc[cons["part"], "fate"] == "consume").all()
    per_kit = cons.groupby("info").size()
    assert (per_kit == 4).all()
    bases = cons["info"].astype(int).unique()
    assert (p.loc[bases, "type"] == "base").all()
    in_window = cons[cons["time_s"] >= res.warmup_s]
    assert res.kpis["parts_consumed"] == len(in_window) == 4 * in_window["info"].nunique()
    # A base consumed its screws once, at one instant.
    assert (cons.groupby("info")["time_s"].nunique() == 1).all()


def test_vision_reject_share() -> None:
    """Statistical check of the vision outcome model (not conservation, but the
    scrap counts above depend on it): P(reject) = (1 - r) + r (d (1 - miss) +
    (1 - d) false_reject) with defect rate d, recognition r. Binomial SE,
    |share - p| < 4 SE, over 4 runs of 40 h pooled (~9 500 inspections)."""
    r, d, miss, fr = 0.98, 0.05, 0.1, 0.01
    p_rej = (1 - r) + r * (d * (1 - miss) + (1 - d) * fr)
    n_rej = n_all = 0
    for seed in (11, 12, 13, 14):
        res = factory.run(load("vision-scrap"), seed=seed, events="none")
        check_conservation(res)
        row = res.stations.loc["insp"]
        outcomes = {
            o: int(row[f"inspect_{o}"]) for o in ("passed", "unrecognised", "detected", "escaped", "false_reject")
        }
        rejected = outcomes["unrecognised"] + outcomes["detected"] + outcomes["false_reject"]
        assert rejected == row["parts_scrapped"]
        n_rej += rejected
        n_all += sum(outcomes.values())
    share = n_rej / n_all
    se = math.sqrt(p_rej * (1 - p_rej) / n_all)
    print(f"vision reject share {share:.4f} +- {se:.4f}, theory {p_rej:.4f}")
    assert abs(share - p_rej) < 4 * se

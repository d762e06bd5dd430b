"""Vision outcomes, manual stations with operator pools, sources and routing."""

from __future__ import annotations

import math

import pytest


def binom_ok(count: int, n: int, p: float) -> bool:
    """Count within 4 standard deviations of a binomial(n, p)."""
    return abs(count - n * p) <= 4 * math.sqrt(n * p * (1 - p)) + 1e-9


def test_vision_outcome_probabilities(run_toml) -> None:
    d, r, m, f = 0.1, 0.95, 0.2, 0.05
    res = run_toml(
        f"""
[[sources]]
name = "in"
part = "p"
interarrival = "1s"
to = "make"
[[stations]]
name = "make"
process = "0.5s"
defect_rate = {d}
to = "cam"
[[stations]]
name = "cam"
kind = "vision"
process = "0.1s"
recognition = {r}
miss = {m}
false_reject = {f}
reject_to = "rework"
to = "out"
[[sinks]]
name = "out"
[[sinks]]
name = "rework"
""",
        until="20000s",
        seed=4,
        events="none",
    )
    row = res.stations.loc["cam"]
    n = int(
        row[
            [
                "inspect_passed",
                "inspect_unrecognised",
                "inspect_detected",
                "inspect_escaped",
                "inspect_false_reject",
            ]
        ].sum()
    )
    assert n == row["parts_in"] or abs(n - row["parts_in"]) <= 1
    assert binom_ok(int(row["inspect_unrecognised"]), n, 1 - r)
    assert binom_ok(int(row["inspect_detected"]), n, r * d * (1 - m))
    assert binom_ok(int(row["inspect_escaped"]), n, r * d * m)
    assert binom_ok(int(row["inspect_false_reject"]), n, r * (1 - d) * f)
    assert binom_ok(int(row["inspect_passed"]), n, r * (1 - d) * (1 - f))
    # rejected parts went to the rework sink, the rest to out
    rejected = int(row["inspect_unrecognised"] + row["inspect_detected"] + row["inspect_false_reject"])
    assert abs(res.stations.loc["rework", "parts_in"] - rejected) <= 1


def test_vision_without_reject_route_scraps(run_toml) -> None:
    res = run_toml(
        """
[[sources]]
name = "in"
part = "p"
interarrival = "1s"
to = "cam"
[[stations]]
name = "cam"
kind = "vision"
process = "0.1s"
recognition = 0.5
to = "out"
[[sinks]]
name = "out"
""",
        until="4000s",
        seed=2,
    )
    assert binom_ok(res.kpis["parts_scrapped"], 4000, 0.5)
    reasons = set(res.events.loc[res.events["kind"] == "scrap", "info"])
    assert reasons == {"rejected:unrecognised"}


@pytest.mark.parametrize(("operators", "per_hour"), [(1, 360), (2, 720)])
def test_manual_stations_share_one_operator_pool(run_toml, operators: int, per_hour: int) -> None:
    # a manual station with two workplaces of 10 s each, fed without limit; with one
    # operator only one workplace works at a time
    res = run_toml(
        f"""
[operators.crew]
size = {operators}
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
to = "a"
[[stations]]
name = "a"
kind = "manual"
servers = 2
operators = "crew"
process = "10s"
buffer = 0
to = "out"
[[sinks]]
name = "out"
""",
        until="10h",
        warmup="1h",
        seed=1,
        events="none",
    )
    assert res.kpis["throughput_per_hour"] == pytest.approx(per_hour, rel=0.01)


def test_operator_pool_calendar_puts_its_stations_off_shift(run_toml) -> None:
    res = run_toml(
        """
[calendars.day]
work = [["8h", "16h"]]
[operators.crew]
size = 1
calendar = "day"
[[sources]]
name = "in"
part = "p"
interarrival = "1e-6s"
to = "a"
[[stations]]
name = "a"
kind = "manual"
operators = "crew"
process = "59s"
buffer = 0
to = "out"
[[sinks]]
name = "out"
""",
        until="2d",
        events="none",
    )
    assert res.stations.loc["a", "off_shift_share"] == pytest.approx(2 / 3)
    # 16 working hours of 59 s jobs; the job cut by the end of day 1 resumes on day 2
    assert res.kpis["parts_out"] == 16 * 3600 // 59


def test_schedule_limit_and_batch(run_toml) -> None:
    res = run_toml(
        """
[[sources]]
name = "orders"
part = "x"
schedule = [{ at = "10s", qty = 2 }, { at = "30s", part = "y" }]
period = "100s"
to = "out"
[[sources]]
name = "limited"
part = "z"
interarrival = "5s"
batch = 3
limit = 7
to = "out"
[[sinks]]
name = "out"
""",
        until="250s",
    )
    p = res.parts
    xy = p[p["origin"] == "cells/orders"].sort_values("entered_s")
    assert xy["entered_s"].tolist() == [10, 10, 30, 110, 110, 130, 210, 210, 230]
    assert xy["type"].tolist() == ["x", "x", "y"] * 3
    z = p[p["origin"] == "cells/limited"]
    assert len(z) == 7
    assert sorted(z["entered_s"].tolist()) == [5, 5, 5, 10, 10, 10, 15]


def test_part_mix_and_kit_lists(run_toml) -> None:
    res = run_toml(
        """
[[sources]]
name = "mix"
part = { a = 0.25, b = 0.75 }
interarrival = "1s"
to = "out"
[[sources]]
name = "kit"
part = ["h", "b", "c"]
batch = 3
interarrival = "10s"
to = "out"
[[sinks]]
name = "out"
""",
        until="8000s",
        seed=9,
        events="none",
    )
    p = res.parts
    mix = p[p["origin"] == "cells/mix"]
    assert binom_ok(int((mix["type"] == "a").sum()), len(mix), 0.25)
    kit = p[p["origin"] == "cells/kit"].sort_values("id")
    assert kit["type"].tolist()[:6] == ["h", "b", "c", "h", "b", "c"]


def test_blocked_source_holds_its_part_and_drop_counts_lost(run_toml) -> None:
    body = """
[[sources]]
name = "in"
part = "p"
interarrival = "1s"
first = "0s"
to = "m"
{on_full}
[[stations]]
name = "m"
process = "4s"
buffer = 1
to = "out"
[[sinks]]
name = "out"
"""
    blocked = run_toml(body.format(on_full=""), until="400.5s")
    # the machine limits the line to one part per 4 s; the source waits: blocked
    # 2-4 s, then (next part 1 s after the held one left) 5-8 s, 9-12 s, ...
    assert blocked.kpis["parts_lost"] == 0
    assert blocked.kpis["parts_out"] == 100
    assert blocked.stations.loc["in", "blocked_share"] == pytest.approx(0.75, abs=0.01)
    dropped = run_toml(body.format(on_full='on_full = "drop"'), until="400.5s")
    assert dropped.kpis["parts_out"] == 100
    # 401 arrivals (0..400): each 4 s the machine frees one place, three of every
    # four arrivals find the queue full
    assert dropped.kpis["parts_lost"] + dropped.kpis["parts_in"] == 401
    assert dropped.kpis["parts_lost"] == pytest.approx(300, abs=2)
    lost = dropped.parts[dropped.parts["fate"] == "lost"]
    assert lost["entered_s"].isna().all()


def test_probability_and_part_type_routing(run_toml) -> None:
    res = run_toml(
        """
[[sources]]
name = "in"
part = { a = 0.5, b = 0.5 }
interarrival = "1s"
to = "split"
[[stations]]
name = "split"
process = "0.1s"
to = { by_part = { a = "A", "*" = "rest" } }
[[stations]]
name = "rest"
process = "0.1s"
to = { B1 = 0.2, B2 = 0.8 }
[[sinks]]
name = "A"
[[sinks]]
name = "B1"
[[sinks]]
name = "B2"
""",
        until="10000s",
        seed=21,
        events="none",
    )
    p = res.parts[res.parts["fate"] == "out"]
    assert set(p.loc[p["where"] == "cells/A", "type"]) == {"a"}
    b = p[p["type"] == "b"]
    assert set(b["where"]) == {"cells/B1", "cells/B2"}
    assert binom_ok(int((b["where"] == "cells/B1").sum()), len(b), 0.2)

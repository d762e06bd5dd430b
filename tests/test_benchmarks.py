"""The benchmark scripts' parts that can be checked without timing anything.

The reference line of ``benchmarks/bandit_vs_simpy.py`` is checked against its
arrival rate (parts out over a short horizon against the Poisson mean count),
the memory probe of ``memory_horizon.py`` against a child that holds a known
amount of memory (and its guard against one that holds too much), and
``run_all.py``'s reading of the ``RESULT`` lines against sample output. No
timing is asserted.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))

import bandit_vs_simpy  # noqa: E402
import bench_result  # noqa: E402
import memory_horizon  # noqa: E402
import run_all  # noqa: E402
import startup  # noqa: E402


@pytest.mark.parametrize("seed", [1, 2])
def test_reference_line_parts_out_follow_the_arrival_rate(seed: int) -> None:
    hours = 20.0
    wall_s, parts = bandit_vs_simpy.reference_line(hours, seed=seed)
    mean = bandit_vs_simpy.expected_parts(hours)
    assert mean == pytest.approx(1440.0)
    # Arrivals ~ Poisson(mean): sd sqrt(mean) = 38. Parts out = arrivals - parts still in the
    # line; ten M/M/1 stations at load 0.8 hold about 4 each in steady state (a few dozen in all;
    # 200 leaves a wide margin for the fluctuations of 10 queues near saturation).
    sd = math.sqrt(mean)
    assert mean - 5 * sd - 200 <= parts <= mean + 5 * sd
    assert wall_s > 0


def test_reference_line_depends_on_the_seed_only() -> None:
    a = bandit_vs_simpy.reference_line(2.0, seed=5)[1]
    assert bandit_vs_simpy.reference_line(2.0, seed=5)[1] == a
    counts = {bandit_vs_simpy.reference_line(2.0, seed=s)[1] for s in range(6, 12)}
    assert len(counts) > 1


def test_memory_probe_sees_a_childs_peak_and_kills_it_above_the_guard() -> None:
    hold = [sys.executable, "-c", "import time; b = b'x' * (80 * 2**20); time.sleep(0.6)"]
    peak = memory_horizon.measure("hold 80 MiB", hold, max_rss_mib=4000)
    assert peak.rc == 0 and not peak.over
    assert 80 <= peak.mib < 400
    killed = memory_horizon.measure("hold 80 MiB", hold, max_rss_mib=40)
    assert killed.over and math.isnan(killed.mib) and killed.text() == "over 40 MiB"
    failed = memory_horizon.measure("fail", [sys.executable, "-c", "raise SystemExit(3)"], max_rss_mib=4000)
    assert failed.rc == 3 and math.isnan(failed.mib) and "exit code 3" in failed.note()


def test_horizon_hours() -> None:
    assert [memory_horizon.horizon_hours(t) for t in ("8h", "30d", "90m", "7200")] == [8.0, 720.0, 1.5, 2.0]


SAMPLE = """python   3.11.7 (CPython) /x/python
rep 1/1: bandit  12.01 s, reference  16.20 s

ratio Bandit / reference (best): 0.74 (meets target <= 0.75)
RESULT [{"benchmark": "bandit_vs_simpy", "measure": "Bandit 8h / reference 600 h", "value": 0.741, "unit": "x", "target": 0.75, "better": "lower", "note": ""}]
RESULT [{"benchmark": "memory_horizon", "measure": "bandit peak 720h", "value": null, "unit": "MiB", "target": 500, "better": "lower", "note": "killed above the guard"}, {"benchmark": "campaign_workers", "measure": "speed-up", "value": 1.7, "unit": "x", "target": 1.8, "better": "higher"}, {"benchmark": "urpp_network", "measure": "hops/s", "value": 75012.4, "unit": "1/s", "target": null}]
"""


def test_run_all_reads_results_and_prints_one_table() -> None:
    rs = bench_result.parse(SAMPLE)
    assert [(r.benchmark, r.met()) for r in rs] == [
        ("bandit_vs_simpy", True),
        ("memory_horizon", False),
        ("campaign_workers", False),
        ("urpp_network", None),
    ]
    table = run_all.format_table(rs).splitlines()
    assert table[0].split() == ["benchmark", "measure", "value", "target", "met?"]
    assert len(table) == 2 + len(rs)
    assert table[2].split()[-3:] == ["<=", "0.75", "yes"]
    assert "killed above the guard" in table[3] and " - " in table[3]
    assert table[4].split()[-3:] == [">=", "1.8", "no"]
    assert "75,012 1/s" in table[5] and table[5].rstrip().endswith("-")
    # emit's line reads back as it was written, a missing value included
    assert bench_result.dumps(bench_result.parse(bench_result.line(rs))) == bench_result.dumps(rs)


def test_every_benchmark_run_all_knows_prints_a_result_line() -> None:
    scripts = {p.stem for p in BENCH.glob("*.py")} - {"bench_result", "run_all"}
    assert set(run_all.BENCHMARKS) == scripts
    for name in run_all.BENCHMARKS:
        text = (BENCH / f"{name}.py").read_text(encoding="utf-8")
        assert "add_json_arg(parser)" in text and "emit(" in text, name
    assert set(startup.TARGETS_S) <= set(startup.commands())


def test_bench_result_doctest() -> None:
    import doctest

    assert doctest.testmod(bench_result).failed == 0

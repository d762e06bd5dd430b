"""``factory urpp latency``: the load table from the command line."""

from __future__ import annotations

import json

import pytest

from factory.cli import main
from factory.cli.urpp import parse_range


def test_latency_table_as_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["urpp", "latency", "--ports", "8", "--load", "0.05:0.25:0.1", "--slots", "200", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["offered_load"] for r in rows] == [0.05, 0.15, 0.25]
    for r in rows:  # below saturation the network carries what is offered, and loses nothing
        assert r["accepted_throughput"] == pytest.approx(r["offered_load"], rel=0.15)
        assert r["lost"] == 0
    cut = [r["cut_through_fraction"] for r in rows]
    assert cut[0] > cut[1] > cut[2]  # more load, fewer hops cut through
    lat = [r["latency_mean_s"] for r in rows]
    assert lat[0] < lat[1] < lat[2]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--load", "0.5:0.1:0.1"], "--load: got '0.5:0.1:0.1'"),
        (["--load", "a,b"], "--load: got 'a,b'"),
        (["--ports", "12"], "--ports: got 12 (expected a power of 2"),
        (["--load", "1.5"], "--load: got '1.5' (expected loads in (0, 1])"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(capsys: pytest.CaptureFixture[str], argv: list[str], message: str) -> None:
    assert main(["urpp", "latency", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {message}")


def test_ranges() -> None:
    assert parse_range("0.05:0.6:0.05")[-1] == 0.6 and len(parse_range("0.05:0.6:0.05")) == 12
    assert parse_range("0.1,0.3") == [0.1, 0.3]


MISSION = """
[scenario]
name = "urpp-mission"
until = "30m"
[[sources]]
name = "boards"
part = "board"
interarrival = "30s"
to = "r1"
[[stations]]
name = "r1"
kind = "placer"
index = "2s"
cycle = "1s"
places = [{{ part = "A", qty = 3 }}]
feeders = [{{ part = "A", capacity = 1000000 }}]
controller = "urpp"
to = "out"
[[sinks]]
name = "out"
[urpp]
n_ports = 16
versions = 3
design_fault_probability = {q}
"""


@pytest.mark.timeout(300)
@pytest.mark.parametrize("q", [0.02, 0.0])
def test_mission_reliability_against_the_n_version_formula(
    tmp_path, capsys: pytest.CaptureFixture[str], q: float
) -> None:
    path = tmp_path / "mission.toml"
    path.write_text(MISSION.format(q=q))
    assert main(["urpp", "reliability", str(path), "--missions", "30", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["missions"] == 30 and out["cycles_per_mission"] > 50
    # the simulated missions (the URPP model deciding every cycle) cover the analytic value
    assert out["reliability_low95"] <= out["analytic_reliability"] <= out["reliability_high95"]
    if q == 0.0:
        assert out["reliability"] == 1.0 and out["failure_upper95_rule_of_three"] == pytest.approx(3 / 30)
    else:
        assert out["reliability"] < 1.0 and out["failure_upper95_rule_of_three"] is None


def test_reliability_needs_a_urpp_table(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "plain.toml"
    path.write_text(MISSION.format(q=0.0).replace('controller = "urpp"\n', "").split("[urpp]")[0])
    assert main(["urpp", "reliability", str(path)]) == 2
    assert "no [urpp] table" in capsys.readouterr().err

"""Campaign files: the format, design points, and one-line errors for bad files."""

from __future__ import annotations

from pathlib import Path

import pytest
from campaign_support import SCENARIO

from factory.campaign import CampaignError, load_campaign
from factory.campaign.docgen import update_file
from factory.campaign.spec import render_value
from factory.cli.campaign import _standalone
from factory.scenario import ScenarioError, parse_override

ROOT = Path(__file__).resolve().parents[2]

HEAD = f'[campaign]\nname = "c"\nscenario = "{SCENARIO.as_posix()}"\nreplications = 2\nuntil = "1h"\nwarmup = "0s"\n'


def _write(tmp_path: Path, body: str, head: str = HEAD) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(head + body)
    return path


@pytest.mark.timeout(60)
def test_design_points_names_and_order(tmp_path: Path) -> None:
    body = (
        '[[factors]]\nname = "servers"\nkey = "stations.m1.servers"\nvalues = [1, 2]\n'
        '[[factors]]\nname = "proc"\nkey = "stations.m1.process"\nvalues = ["40s", { dist = "fixed", value = 45 }]\n'
    )
    c = load_campaign(_write(tmp_path, body))
    assert [p.name for p in c.points] == [
        "servers=1,proc=40s|none",
        'servers=1,proc={ dist = "fixed", value = 45 }|none',
        "servers=2,proc=40s|none",
        'servers=2,proc={ dist = "fixed", value = 45 }|none',
    ]
    assert c.points[3].overrides == ("stations.m1.servers=2", 'stations.m1.process={ dist = "fixed", value = 45 }')
    assert c.baseline == c.points[0].name and c.seed == 0  # the scenario's seed
    assert [c.seed_of(r) for r in range(2)] == [0, 1]
    assert c.point("2") is c.points[2] and c.point("servers=2,proc=40s|none") is c.points[2]
    assert [(p.index, r) for p, r in c.select("servers=2,proc=40s|none:1")] == [(2, 1)]


@pytest.mark.timeout(60)
@pytest.mark.parametrize("value", [1, -2.5, 1e-7, 'x"y', True, [1, "a"], {"dist": "fixed", "value": 3}])
def test_render_value_round_trips(value: object) -> None:
    assert parse_override(f"k={render_value(value)}")[1] == value


CASES = [
    ('[campaign]\nname = "c"\n', "", "1: campaign.scenario: missing (a required key)"),
    (
        HEAD.replace("replications = 2", "replicatons = 2"),
        "",
        "4: campaign.replicatons: unknown key (expected one of: baseline, name, replications, scenario, seed, until, warmup)",
    ),
    (
        HEAD.replace("replications = 2", "replications = 0"),
        "",
        "4: campaign.replications: got 0 (expected a whole number >= 1)",
    ),
    (
        HEAD.replace('until = "1h"', 'until = "1 hour"'),
        "",
        "5: campaign.until: got '1 hour' (expected a duration such as '90s', '5m', '2h', '1d', '1h30m' or seconds)",
    ),
    (
        HEAD.replace('warmup = "0s"', 'warmup = "2h"'),
        "",
        "6: campaign.warmup: warm-up 2h is not before until 1h (expected warmup < until)",
    ),
    (
        HEAD.replace(SCENARIO.as_posix(), "nowhere.toml"),
        "",
        "3: campaign.scenario: no such file '{dir}/nowhere.toml' (expected a scenario .toml file)",
    ),
    (
        HEAD,
        "[report]\nx = 1\n",
        "7: report: unknown key (expected one of: campaign, factors, fault_sets, mission)",
    ),
    (
        HEAD,
        '[[factors]]\nname = "n"\nkey = "stations.m1.servers"\nvalues = [1,\n  0]\n',
        "11: factors[0].values[1]: stations.m1.servers=0 is rejected by the scenario: stations[0].servers: got 0 (expected a whole number >= 1)",
    ),
    (
        HEAD,
        '[[factors]]\nname = "n"\nkey = "stations.m9.servers"\nvalues = [1]\n',
        "10: factors[0].values[0]: stations.m9.servers=1 is rejected by the scenario: stations.m9: no table named 'm9' (expected one of: m1)",
    ),
    (
        HEAD,
        '[[factors]]\nname = "n"\nkey = "stations.m1.servers"\nvalues = [1]\n[[factors]]\nname = "n"\nkey = "stations.m1.buffer"\nvalues = [2]\n',
        "12: factors[1].name: duplicate factor name 'n' (first at factors[0])",
    ),
    (
        HEAD,
        '[[factors]]\nname = "seed"\nkey = "stations.m1.servers"\nvalues = [1]\n',
        "8: factors[0].name: 'seed' is a column of the results (expected another name)",
    ),
    (
        HEAD,
        '[[factors]]\nname = "n"\nkey = "stations.m1.servers"\nvalues = [1, 1]\n',
        "10: factors[0].values[1]: duplicate value 1 (first at values[0])",
    ),
    (
        HEAD,
        '[[fault_sets]]\nname = "a"\n[[fault_sets]]\nname = "a"\n',
        "10: fault_sets[1].name: duplicate fault set name 'a' (first at fault_sets[0])",
    ),
    (
        HEAD,
        '[mission]\nrequire = [ { kpi = "parts_out" } ]\n',
        "8: mission.require[0]: no bound (expected min, max or both)",
    ),
    (
        HEAD,
        '[mission]\nrequire = [ { kpi = "parts_out", min = "many" } ]\n',
        "8: mission.require[0].min: got 'many' (expected a number)",
    ),
    (
        HEAD,
        "[campaign.extra]\n",
        "7: campaign.extra: unknown key (expected one of: baseline, name, replications, scenario, seed, until, warmup)",
    ),
    (HEAD + 'baseline = "zz"\n', "", "7: campaign.baseline: no design point 'zz' (expected one of: none)"),
    # the bounds (docs/campaigns.md): counts and horizons are bounded, numbers finite
    (
        HEAD.replace("replications = 2", "replications = 10001"),
        "",
        "4: campaign.replications: got 10001 (expected a whole number <= 10000)",
    ),
    (
        HEAD.replace('until = "1h"', 'until = "40000d"'),
        "",
        "5: campaign.until: got '40000d' (expected a duration of at most 100 years)",
    ),
    (
        HEAD + "seed = 10000000000000000000\n",
        "",
        "7: campaign.seed: got 10000000000000000000 (expected a whole number <= 9223372036854765807)",
    ),
    (
        HEAD,
        '[[factors]]\nname = "a"\nkey = "stations.m1.servers"\nvalues = [' + ", ".join(map(str, range(1, 102))) + "]\n"
        '[[factors]]\nname = "b"\nkey = "stations.m1.buffer"\nvalues = [' + ", ".join(map(str, range(1, 101))) + "]\n",
        "7: factors: 10100 design points (factor values x fault sets; expected at most 10,000)",
    ),
    (
        HEAD,
        '[mission]\nrequire = [ { kpi = "parts_out", max = inf } ]\n',
        "8: mission.require[0].max: got inf (expected a finite number)",
    ),
    (
        HEAD,
        '[mission]\nrequire = [ { kpi = "parts_out", max = 1e300 } ]\n',
        "8: mission.require[0].max: got 1e+300 (expected a value <= 1000000000000000)",
    ),
    # faults are validated as a scenario's [[faults]] are: the key at fault is named
    (
        HEAD,
        '[[fault_sets]]\nname = "f"\nfaults = [\n  { kind = "station-breakdown", target = "cells/m1", at = "1h",'
        ' duration = "5m", colour = 1 },\n]\n',
        "10: fault_sets[0].faults[0].colour: unknown key (expected one of: at, count, duration, every, kind, name,"
        " params, target, trigger)",
    ),
    (
        HEAD,
        '[[fault_sets]]\nname = "f"\nfaults = [\n  { kind = "station-breakdown", target = "cells/m1", duration = "5m" },\n]\n',
        "10: fault_sets[0].faults[0].at: no start given (expected `at`, `every` or `trigger`)",
    ),
    (
        HEAD,
        '[[fault_sets]]\nname = "f"\nfaults = [\n  { kind = "station-breakdown", target = "cells/m1", at = "1h",'
        ' duration = "5m", params = { x = 1 } },\n]\n',
        "10: fault_sets[0].faults[0].params.x: unknown key (expected one of: crew, policy, server)",
    ),
    (
        HEAD,
        '[[fault_sets]]\nname = "f"\nfaults = 3\n',
        "9: fault_sets[0].faults: got 3 (expected a list of fault tables)",
    ),
    (
        HEAD,
        '[[factors]]\nname = "n"\nkey = "stations..[x"\nvalues = [1]\n',
        "9: factors[0].key: malformed key path (expected names separated by dots, [index])",
    ),
    (
        HEAD.replace('name = "c"', "name = c"),
        "",
        "2: campaign: malformed TOML: invalid value at column 8 (expected valid TOML)",
    ),
]


@pytest.mark.timeout(60)
@pytest.mark.parametrize(("head", "body", "expected"), CASES)
def test_bad_campaign_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], head: str, body: str, expected: str
) -> None:
    path = _write(tmp_path, body, head)
    with pytest.raises(CampaignError) as err:
        load_campaign(path)
    assert isinstance(err.value, ScenarioError)
    line = f"{path}:" + expected.replace("{dir}", str(tmp_path))
    assert str(err.value) == line
    assert _standalone([str(path), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == f"error: {line}\n"
    assert not (tmp_path / "out").exists()  # nothing half-written


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--only", "7:0"], "--only: no design point '7' (expected an index 0..0 or one of: none)"),
        (["--only", "0:5"], "--only: replication 5 out of range (expected 0..1)"),
        (
            ["--until", "soon"],
            "--until: got 'soon' (expected a duration such as '90s', '5m', '2h', '1d', '1h30m' or seconds)",
        ),
        (["--replications", "0"], "--replications: got 0 (expected a whole number >= 1)"),
        (["--replications", "10001"], "--replications: got 10001 (expected at most 10000)"),
        (["--until", "40000d"], "--until: got '40000d' (expected a duration of at most 100 years)"),
        (["--workers", "0"], "--workers: got 0 (expected a whole number >= 1)"),
        (["--scheduler", "localhost"], "--scheduler: got 'localhost' (expected an address such as tcp://HOST:PORT)"),
    ],
)
def test_bad_arguments(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], expected: str) -> None:
    path = _write(tmp_path, "")
    assert _standalone([str(path), "--out", str(tmp_path / "out"), *args]) == 2
    assert capsys.readouterr().err == f"error: {expected}\n"
    assert not (tmp_path / "out").exists()


@pytest.mark.timeout(60)
def test_fault_sets_are_validated(tmp_path: Path) -> None:
    body = '[[fault_sets]]\nname = "f"\nfaults = [\n  { kind = "no-such-kind", target = "cells/m1", duration = "5m" },\n]\n'
    with pytest.raises(CampaignError) as err:
        load_campaign(_write(tmp_path, body))
    assert str(err.value).startswith(
        f"{tmp_path / 'c.toml'}:10: fault_sets[0].faults[0].kind: unknown fault kind 'no-such-kind'"
    )


@pytest.mark.timeout(60)
def test_fault_targets_must_exist_in_the_scenario(tmp_path: Path) -> None:
    body = (
        '[[fault_sets]]\nname = "f"\nfaults = [\n'
        '  { kind = "station-breakdown", target = "cells/robot*", at = "1h", duration = "5m" },\n]\n'
    )
    with pytest.raises(CampaignError) as err:
        load_campaign(_write(tmp_path, body))
    assert str(err.value).startswith(
        f"{tmp_path / 'c.toml'}:10: fault_sets[0].faults[0].target: 'cells/robot*' matches no station"
    )


def test_campaign_reference_is_up_to_date() -> None:
    """docs/campaigns.md's key reference and bounds are generated from the campaign file's models."""
    assert update_file(ROOT / "docs" / "campaigns.md", check=True), (
        "docs/campaigns.md is out of date: python -m factory.campaign.docgen docs/campaigns.md"
    )

"""docs/bandit.md matches the scenario: its capacity table, bottleneck, line capacity and the 42 computers
(where the inspection results go, which cells send status reports to whom and how often);
docs/network.md lists every message type, which of them are acknowledged and who gets the quality results.

Only the scenario is loaded; nothing is simulated.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from pathlib import Path

import pytest

import factory
from factory.cim.computers import ComputerConfig
from factory.network.messages import MESSAGE_TYPES
from factory.scenario.capacity import capacity_table, line_capacity
from factory.scenario.schema import Scenario

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "bandit.md"
NETWORK_DOC = ROOT / "docs" / "network.md"
SCENARIO = ROOT / "scenarios" / "bandit.toml"

#: Relative tolerance for the numbers the doc rounds.
REL = 0.005


def _cells(line: str) -> list[str]:
    return [c.strip().strip("`").strip("*").strip() for c in line.strip().strip("|").split("|")]


def table_after(text: str, heading: str) -> list[dict[str, str]]:
    """The rows of the first Markdown table after the line ``heading``, keyed by its header cells."""
    lines = text.splitlines()
    try:
        start = lines.index(heading)
    except ValueError:
        raise AssertionError(f"no heading {heading!r}") from None
    i = start + 1
    while i < len(lines) and not lines[i].startswith("|"):
        if lines[i].startswith("#"):
            raise AssertionError(f"no table under {heading!r} before the next heading")
        i += 1
    block = []
    while i < len(lines) and lines[i].startswith("|"):
        block.append(lines[i])
        i += 1
    assert len(block) >= 3, f"the table under {heading!r} has no rows"
    header = _cells(block[0])
    assert set(block[1].replace("|", "").strip()) <= set("-: "), "the second line of a table is its rule"
    return [dict(zip(header, _cells(line), strict=True)) for line in block[2:]]


def section(text: str, heading: str) -> str:
    """The text from ``heading`` to the next heading of the same or a higher level."""
    level = heading.split()[0]
    lines = text.splitlines()
    start = lines.index(heading)
    out = []
    for line in lines[start + 1 :]:
        if line.startswith("#") and len(line.split()[0]) <= len(level) and set(line.split()[0]) == {"#"}:
            break
        out.append(line)
    return "\n".join(out)


def kind_of(cfg: ComputerConfig) -> str:
    """The computer's ``kind`` (each kind's configuration declares it)."""
    return str(getattr(cfg, "kind", ""))


@pytest.fixture(scope="module")
def doc() -> str:
    return DOC.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def scn() -> Scenario:
    return factory.load_scenario(SCENARIO)


def test_capacity_table_matches_capacity_table(doc: str, scn: Scenario) -> None:
    rows = table_after(doc, "## Capacity")
    want = {r["station"]: r for r in capacity_table(scn)}
    got = {r["station"]: r for r in rows}
    assert len(got) == len(rows), "a station is listed twice"
    assert set(got) == set(want), (
        f"missing: {sorted(set(want) - set(got))}, not in capacity_table: {sorted(set(got) - set(want))}"
    )
    assert [r["station"] for r in rows] == list(want), "the rows follow capacity_table's order"
    for name, row in got.items():
        w = want[name]
        t = float(row["time per unit (s)"])
        c = float(row["capacity (units/h)"])
        assert math.isclose(t, w["time_per_unit_s"], rel_tol=REL), (name, t, w["time_per_unit_s"])
        assert math.isclose(c, w["capacity_per_hour"], rel_tol=REL), (name, c, w["capacity_per_hour"])
        if "servers" in row:
            assert int(row["servers"]) == w["servers"], name
        if "kind" in row:
            assert row["kind"] == w["kind"], name


def test_bottleneck_and_line_capacity(doc: str, scn: Scenario) -> None:
    text = section(doc, "## Capacity")
    named = re.findall(r"\*\*Bottleneck: `?([\w-]+(?:\.[\w-]+)*)`?\.?\*\*", text)
    assert len(named) == 1, "the capacity section names one bottleneck as **Bottleneck: <station>.**"
    worst = min(capacity_table(scn), key=lambda r: r["capacity_per_hour"])
    assert named[0] == worst["station"]
    quoted = re.findall(r"\*\*Line capacity: ([\d.]+) pagers/h\*\*", text)
    assert len(quoted) == 1, "the capacity section quotes **Line capacity: <n> pagers/h**"
    capacity, bottleneck = line_capacity(scn)
    assert bottleneck == named[0]
    assert math.isclose(float(quoted[0]), capacity, rel_tol=REL), (quoted[0], capacity)


def test_order_load_is_about_70_percent_of_capacity(scn: Scenario) -> None:
    hq = next(c for c in scn.computers if kind_of(c) == "order-entry")
    per_hour = 3600.0 / hq.interarrival.mean  # type: ignore[attr-defined]
    capacity, _ = line_capacity(scn)
    assert per_hour == pytest.approx(80.0)
    assert 0.65 < per_hour / capacity < 0.75


def test_computers_table_lists_the_42_computers(doc: str, scn: Scenario) -> None:
    rows = table_after(doc, "### The 42 computers")
    names = [r["computer"] for r in rows]
    want = [c.name for c in scn.computers]
    assert len(want) == 42
    assert len(names) == 42 and len(set(names)) == 42, "42 different computers"
    assert set(names) == set(want), (
        f"missing: {sorted(set(want) - set(names))}, not in the scenario: {sorted(set(names) - set(want))}"
    )
    by_name = {c.name: c for c in scn.computers}
    for row in rows:
        cfg = by_name[row["computer"]]
        assert row["kind"] == kind_of(cfg), row["computer"]
        assert row["area"] == (cfg.area or "backbone"), row["computer"]
        assert row["model"] == cfg.model, row["computer"]
        controls = [] if row["controls"] in ("-", "") else [d.strip() for d in row["controls"].split(",")]
        assert controls == list(cfg.controls), row["computer"]
        assert (row["crashes"] != "no") == (cfg.crashes is not None), row["computer"]


def test_count_per_kind(doc: str, scn: Scenario) -> None:
    rows = table_after(doc, "Computers by kind:")
    counts = {r["kind"]: int(r["count"]) for r in rows if r["kind"] != "total"}
    assert counts == dict(Counter(kind_of(c) for c in scn.computers))
    total = next(r for r in rows if r["kind"] == "total")
    assert int(total["count"]) == len(scn.computers) == 42


def test_network_doc_lists_every_message_type_and_the_acknowledged_ones() -> None:
    rows = table_after(NETWORK_DOC.read_text(encoding="utf-8"), "## Messages")
    types = [r["type"] for r in rows]
    assert len(types) == len(set(types)), "a message type is listed twice"
    assert set(types) == set(MESSAGE_TYPES), (
        f"missing: {sorted(set(MESSAGE_TYPES) - set(types))}, not registered: {sorted(set(types) - set(MESSAGE_TYPES))}"
    )
    assert {r["ack"] for r in rows} <= {"yes", ""}, "the ack column says yes or nothing"
    acked = {r["type"] for r in rows if r["ack"] == "yes"}
    assert acked == {t for t, cls in MESSAGE_TYPES.items() if cls.ACK}
    assert all(r["in the Bandit line"] for r in rows), "every type says who sends it to whom in the Bandit line"


def test_bandit_doc_names_the_acknowledged_commands(doc: str) -> None:
    text = " ".join(section(doc, "## The control system").split())
    found = re.findall(r"Commands \(([^)]*)\) are acknowledged", text)
    assert len(found) == 1, "the control system section lists the commands as 'Commands (...) are acknowledged'"
    named = set(re.findall(r"`([\w-]+)`", found[0]))
    assert named == {t for t, cls in MESSAGE_TYPES.items() if cls.ACK}


def test_inspection_results_go_where_the_scenario_sends_them(doc: str, scn: Scenario) -> None:
    rows = {r["computer"]: r for r in table_after(doc, "### The 42 computers")}
    inspect = [c for c in scn.computers if kind_of(c) == "inspect"]
    assert len(inspect) == 9
    for cfg in inspect:
        said = re.search(r"each result to ([\w, -]+)$", rows[cfg.name]["sends / receives"])
        assert said, f"{cfg.name}: the row says 'each result to <computers>'"
        assert [d.strip() for d in said.group(1).split(",")] == list(cfg.reports_to), cfg.name  # type: ignore[attr-defined]
    dests = {d for cfg in inspect for d in cfg.reports_to}  # type: ignore[attr-defined]
    net = {r["type"]: r for r in table_after(NETWORK_DOC.read_text(encoding="utf-8"), "## Messages")}
    named = set(re.findall(r"`([\w-]+)`", net["quality-result"]["in the Bandit line"].split("->", 1)[1]))
    assert named == dests, "docs/network.md names the computers that get the quality results"


def test_cell_status_reports_match_the_scenario(doc: str, scn: Scenario) -> None:
    rows = {r["computer"]: r for r in table_after(doc, "### The 42 computers")}
    by_name = {c.name: c for c in scn.computers}
    reporting = 0
    for cfg in scn.computers:
        if kind_of(cfg) != "cell":
            continue
        every = getattr(cfg, "status_every", None)
        reporting += every is not None
        text = rows[cfg.name]["sends / receives"]
        like = re.match(r"as `([\w-]+)`", text)
        if like:  # "as `c-f1`, without the start": the same reports to the same area
            ref = by_name[like.group(1)]
            assert getattr(ref, "status_every", None) == every, cfg.name
            assert getattr(ref, "reports_to", None) == getattr(cfg, "reports_to", None), cfg.name
            text = rows[ref.name]["sends / receives"]
        said = re.search(r"status to ([\w-]+) every (\d+) min", text)
        if every is None:
            assert said is None, f"{cfg.name} sends no status reports"
        else:
            assert said, f"{cfg.name}: the row says 'status to <area> every <n> min'"
            assert said.group(1) == getattr(cfg, "reports_to", None), cfg.name
            assert int(said.group(2)) * 60 == every, cfg.name
    assert reporting == 12
    text = " ".join(section(doc, "## The control system").split())
    assert "Every 5 min each of the 12 cell controllers" in text

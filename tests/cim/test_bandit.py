"""The Bandit line under its CIM hierarchy: capacity, lead times, backlog, genealogy,
material conservation, quality against the defect model, crashes and link cuts.

Every run here is the real scenario (scenarios/bandit.toml), 8 simulated hours
unless said otherwise, seed 1; overrides change one thing at a time.
"""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path
from statistics import NormalDist

import numpy as np
import pandas as pd
import pytest

import factory
from factory.reports.orders import sigma_level
from factory.scenario.capacity import variant_mix

ROOT = Path(__file__).resolve().parents[2]
BANDIT = ROOT / "scenarios" / "bandit.toml"

pytestmark = pytest.mark.timeout(300)


def run(*overrides: str, seed: int = 1, until: str = "8h", events: str = "summary") -> factory.RunResult:
    return factory.run(factory.load_scenario(BANDIT, list(overrides)), seed=seed, until=until, events=events)


@pytest.fixture(scope="module")
def nominal(tmp_path_factory: pytest.TempPathFactory) -> tuple[factory.RunResult, Path]:
    res = run()
    out = tmp_path_factory.mktemp("bandit")
    res.save(out)
    return res, out


@pytest.fixture(scope="module")
def overload() -> factory.RunResult:
    # orders every 25 s on average: 144/h against a capacity of 112/h
    return run("computers.hq.interarrival.mean=25s", events="none")


def orders_series(res: factory.RunResult, metric: str) -> pd.Series:
    ts = res.timeseries
    rows = ts[(ts["entity"] == "orders") & (ts["metric"] == metric)]
    return pd.Series(rows["value"].to_numpy(), index=rows["time_s"].to_numpy())


# -- the model and its capacity ------------------------------------------------
def test_the_model_block_and_kpis_of_summary_json(nominal: tuple[factory.RunResult, Path]) -> None:
    res, out = nominal
    summary = json.loads((out / "summary.json").read_text())
    model = summary["model"]
    assert model["robots"] == 27
    assert model["parts_per_unit"] == 130
    assert model["controllers"] == 42
    assert model["vision_stations"] == 6
    assert model["pretest_stations"] == 6
    for key in (
        "order_to_ship_p50_s",
        "order_to_ship_p95_s",
        "order_to_ship_max_s",
        "orders_late",
        "pagers_per_hour",
        "dpmo",
        "sigma_level",
        "line_capacity_per_hour",
    ):
        assert key in summary["kpis"], key
    # the scenario says which computer is which: 42 of them, each with a role
    kinds = res.computers["kind"].value_counts().to_dict()
    assert sum(kinds.values()) == 42
    assert kinds["cell"] == 15 and kinds["area"] == 4 and kinds["inspect"] == 9 and kinds["pretest"] == 6


def test_the_capacity_follows_from_the_bottleneck_operation(nominal: tuple[factory.RunResult, Path]) -> None:
    # rftest: triangular(75, 90, 120) s on 3 positions, plus the band program (2 s) loaded
    # whenever two consecutive orders are for different bands
    res, _ = nominal
    scn = factory.load_scenario(BANDIT)
    assert scn.product is not None
    bands = {}
    for variant, p in variant_mix(scn.product).items():
        band = variant.split("-")[-1]
        bands[band] = bands.get(band, 0.0) + p
    changeover = (1.0 - sum(p * p for p in bands.values())) * 2.0
    per_unit = ((75 + 90 + 120) / 3 + changeover) / 3
    assert res.kpis["bottleneck"] == "rftest"
    assert res.kpis["line_capacity_per_hour"] == pytest.approx(3600.0 / per_unit, rel=1e-9)
    assert set(res.capacity["station"]) >= {"rftest", "oven", "R01", "asrs", "pt-rx"}


def test_a_saturated_line_runs_at_its_calculated_capacity(overload: factory.RunResult) -> None:
    k = overload.kpis
    assert k["pagers_per_hour"] == pytest.approx(k["line_capacity_per_hour"], rel=0.05)
    # and it is the bottleneck that is saturated, not something else
    assert overload.stations.loc["rftest", "utilization"] > 0.95
    busiest = overload.stations.drop(index="rftest")["utilization"].max()
    assert busiest < overload.stations.loc["rftest", "utilization"]


# -- lead times and the order book ------------------------------------------------
def test_nominal_load_ships_orders_in_about_an_hour(nominal: tuple[factory.RunResult, Path]) -> None:
    res, _ = nominal
    k = res.kpis
    load = 3600.0 / 45.0 / k["line_capacity_per_hour"]
    assert 0.65 < load < 0.75  # "nominal order load is 70 % of capacity"
    assert k["pagers_per_hour"] == pytest.approx(80.0, rel=0.08)
    assert 45 * 60 < k["order_to_ship_p50_s"] < 75 * 60
    assert k["order_to_ship_p95_s"] < 2 * 3600
    assert k["orders_late"] <= 0.01 * k["orders_shipped"]
    # the backlog stays level: open orders at the end of hour 2 and hour 8
    open_ = orders_series(res, "open")
    assert abs(open_.loc[8 * 3600.0] - open_.loc[2 * 3600.0]) < 25


def test_over_capacity_the_backlog_grows_and_orders_are_late(overload: factory.RunResult) -> None:
    k = overload.kpis
    open_ = orders_series(overload, "open")
    hourly = open_.loc[[h * 3600.0 for h in range(2, 9)]].to_numpy()
    assert (np.diff(hourly) > 0).all()
    growth = (hourly[-1] - hourly[0]) / 6.0
    # orders come at 144/h, pagers leave at the capacity: the book grows by the difference
    # (the Poisson count of 6 h of orders has a standard deviation of about 5/h)
    assert growth == pytest.approx(144.0 - k["line_capacity_per_hour"], abs=12.0)
    assert k["orders_late"] > 100
    assert k["orders_open_late"] > 0 and k["orders_shipped_late"] > 0
    assert k["order_to_ship_p95_s"] > 2 * 3600
    late = orders_series(overload, "open_late").to_numpy()
    assert late[-1] > late[len(late) // 2] >= 0 and late[-1] > 0


def test_the_cli_shows_the_order_book(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from factory.cli import main

    code = main(["run", str(BANDIT), "--until", "3h", "--set", "computers.hq.interarrival.mean=20s"])
    text = capsys.readouterr().out
    assert code == 0
    assert "order backlog" in text and "late orders" in text and "order-to-ship" in text
    assert "pagers/h" in text and "bottleneck rftest" in text
    assert "control system: 42 computers" in text
    assert "operation-start" in text and "work-order-release" in text


# -- traceability -----------------------------------------------------------------
def test_every_shipped_pager_has_130_parts_in_its_genealogy(nominal: tuple[factory.RunResult, Path]) -> None:
    res, out = nominal
    with sqlite3.connect(out / "mes.sqlite") as db:
        shipped = db.execute("SELECT serial FROM work_orders WHERE status = 'shipped'").fetchall()
        per_serial = dict(
            db.execute(
                "SELECT g.serial, SUM(g.qty) FROM genealogy g JOIN work_orders w ON g.work_order = w.work_order "
                "WHERE w.status = 'shipped' GROUP BY g.serial"
            ).fetchall()
        )
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert {"work_orders", "inventory_transactions", "genealogy", "machine_files"} <= tables
    # the MES knows of every pager that physically left the line
    assert len(shipped) == int((res.parts["fate"] == "out").sum()) > 500
    assert set(per_serial) == {s for (s,) in shipped}
    assert set(per_serial.values()) == {130}


def test_the_genealogy_is_what_the_operations_consumed(nominal: tuple[factory.RunResult, Path]) -> None:
    # the MES hears of consumption over the bus; the components table records what the
    # simulated robots took: per part number and fate of the unit, they must agree
    res, out = nominal
    comp = res.components[res.components["fate"] == "placed"]
    fate = res.parts.set_index("id")["fate"]
    order = res.parts.set_index("id")["order"]
    placed = comp.assign(unit=comp["into"].map(fate), order=comp["into"].map(order))
    with sqlite3.connect(out / "mes.sqlite") as db:
        gen = pd.read_sql(
            "SELECT g.part_number, g.qty, g.lot, w.status, w.order_id FROM genealogy g "
            "JOIN work_orders w ON g.work_order = w.work_order",
            db,
        )
    for unit, status in (("out", "shipped"), ("scrap", "scrapped")):
        sim_side = placed[placed["unit"] == unit].groupby(["part_number", "lot"])["qty"].sum()
        mes_side = gen[gen["status"] == status].groupby(["part_number", "lot"])["qty"].sum()
        assert len(sim_side) > 0
        pd.testing.assert_series_equal(sim_side.sort_index(), mes_side.sort_index(), check_names=False)
    # every scrapped pager is a scrapped work order in the MES, with its parts under its own serial
    scrapped_units = res.parts[(res.parts["fate"] == "scrap") & (res.parts["left_s"] < 8 * 3600.0 - 60.0)]
    with sqlite3.connect(out / "mes.sqlite") as db:
        n_scrapped_wo = db.execute("SELECT COUNT(*) FROM work_orders WHERE status = 'scrapped'").fetchone()[0]
    assert n_scrapped_wo == len(scrapped_units) > 0


def test_inventory_consumed_equals_parts_in_pagers_plus_loose_scrap(nominal: tuple[factory.RunResult, Path]) -> None:
    res, _ = nominal
    feeders = res.feeders
    # each feeder balances: what came in was taken, sent back, or is still there
    assert (feeders["received"] == feeders["taken"] + feeders["returned"] + feeders["level"]).all()
    comp = res.components
    fate = res.parts.set_index("id")["fate"]
    placed = comp[comp["fate"] == "placed"]
    unit_fate = placed["into"].map(fate)
    by_fate = placed.groupby(unit_fate)["qty"].sum()
    loose = comp.loc[comp["fate"] == "scrapped", "qty"].sum()
    pretested_stock = feeders.loc[feeders["pretested"], "level"].sum()
    in_test = sum(int(v) for v in res.stations.get("pretest_in_test", pd.Series(dtype=float)).fillna(0))
    consumed = feeders.loc[~feeders["pretested"], "taken"].sum()
    assert by_fate.get("out", 0) > 70_000 and by_fate.get("scrap", 0) > 0 and loose > 0
    assert consumed == (
        by_fate.get("out", 0) + by_fate.get("scrap", 0) + by_fate.get("wip", 0) + loose + pretested_stock + in_test
    )
    # the shipped pagers hold 130 parts each
    units = placed.groupby("into")["qty"].sum()
    shipped = res.parts.loc[res.parts["fate"] == "out", "id"]
    assert set(units.loc[shipped]) == {130}
    # what went back to stores at refills is in the components table, lot by lot
    returned = comp.loc[comp["fate"] == "returned", "qty"].sum()
    assert returned == feeders["returned"].sum()


def test_a_scrapped_pager_is_rebuilt_under_a_new_serial() -> None:
    # many defects, half of them unrepairable: the shop floor must rebuild every scrapped order
    res = run("stations.oven.defect_rate=0.05", "templates.rework.repair_yield=0.5", until="5h")
    orders = res.orders
    scrap = res.parts[res.parts["fate"] == "scrap"]
    assert len(scrap) >= 5
    # each scrap reaches the shop floor over the bus within seconds; one in the last
    # minute may still be on its way
    recent = int((scrap["left_s"] > 5 * 3600.0 - 60.0).sum())
    assert len(scrap) - recent <= orders["rebuilds"].sum() <= len(scrap)
    # every order ships at most once, and an order shipped has the serial of its last work order
    shipped = res.parts[(res.parts["fate"] == "out")]
    assert shipped["order"].is_unique
    rebuilt = orders[orders["rebuilds"] > 0]
    assert (rebuilt["work_order"] != rebuilt["order_id"].str.replace("ORD", "WO")).all()
    done = rebuilt[rebuilt["order_id"].isin(shipped["order"])]
    assert len(done) > 0 and (done["status"] == "shipped").all()
    assert (done["released_s"] > done["placed_s"]).all()


# -- quality -------------------------------------------------------------------------
def expected_defects_per_pager(scn: factory.Scenario, placement_ppm: float) -> tuple[float, int]:
    """(defects made per pager, opportunities per pager) from the scenario's defect model."""
    assert scn.product is not None
    product = scn.product
    mix = variant_mix(product)
    ppm = {b.part_number: b.supplier_ppm for b in product.bom}
    # a pretested component reaches the robot defective with P(bad | passed its pretest)
    passed_bad: dict[str, float] = {}
    for _, _, cfg in scn.nodes():
        if getattr(cfg, "kind", "") == "pretest":
            for supply in cfg.supplies:  # type: ignore[attr-defined]
                q = ppm[supply.part] / 1e6
                good = (1 - q) * (1 - cfg.false_reject)  # type: ignore[attr-defined]
                bad = q * cfg.miss  # type: ignore[attr-defined]
                passed_bad[supply.part] = bad / (good + bad)
    defects = 0.0
    for variant, p in mix.items():
        for step in product.plan:
            for pn, qty in product.items(step.operation, variant):
                q = passed_bad.get(pn, ppm[pn] / 1e6)
                defects += p * qty * (q + placement_ppm / 1e6)
    base = next(b for b in product.bom if b.presentation == "pallet")
    defects += base.supplier_ppm / 1e6 + 0.0062  # the board, and one bad joint in the oven
    return defects, 129 + 1 + 310


def test_dpmo_matches_the_defect_model_when_nothing_is_caught() -> None:
    # no inspection catches anything: every defect made is shipped, and the outgoing DPMO
    # must equal the one computed from the BOM's supplier ppm, the placement ppm, the
    # pretests and the oven
    overrides = (
        "templates.robot.placement_ppm=2000",
        "templates.vision.miss=1.0",
        "templates.vision.false_reject=0.0",
        "stations.rftest.miss=1.0",
        "stations.rftest.false_reject=0.0",
        "stations.final-test.miss=1.0",
        "stations.final-test.false_reject=0.0",
    )
    res = run(*overrides, events="none")
    k = res.kpis
    per_pager, opportunities = expected_defects_per_pager(factory.load_scenario(BANDIT), 2000)
    shipped = k["opportunities_shipped"] / opportunities
    assert shipped == k["orders_shipped"]
    expected_dpmo = per_pager / opportunities * 1e6
    # Poisson count of defects: 4 standard errors
    n_expected = per_pager * shipped
    tol = 4 * math.sqrt(n_expected) / n_expected
    assert k["dpmo"] == pytest.approx(expected_dpmo, rel=tol)
    assert k["dpmo_first_pass"] == k["dpmo"]
    assert k["sigma_level"] == pytest.approx(NormalDist().inv_cdf(1 - k["dpmo"] / 1e6) + 1.5)
    assert k["dpmo_upper95"] > k["dpmo"]


def test_inspection_removes_defects_and_the_sigma_level_is_five_plus(
    nominal: tuple[factory.RunResult, Path],
) -> None:
    res, _ = nominal
    k = res.kpis
    # the defect model at the nominal 20 ppm: first-pass DPMO near it; vision, tests and
    # rework take them out again before shipping
    per_pager, opportunities = expected_defects_per_pager(factory.load_scenario(BANDIT), 20)
    n_expected = per_pager * k["opportunities_shipped"] / opportunities
    assert k["defects_made_shipped"] == pytest.approx(n_expected, abs=4 * math.sqrt(n_expected))
    assert k["defects_shipped"] < k["defects_made_shipped"]
    assert k["sigma_level_first_pass"] > 5.0  # the seed: "5-plus sigma"
    assert k["sigma_level_lower95"] > 5.0
    assert sigma_level(233) == pytest.approx(5.0, abs=0.01) and sigma_level(3.4) == pytest.approx(6.0, abs=0.01)


# -- computers and the network --------------------------------------------------------
def status_reports(res: factory.RunResult, cell: str, area: str) -> int:
    ev = res.events
    mine = (ev["kind"] == "deliver") & (ev["entity"] == f"cim/{area}")
    return int((mine & ev["info"].str.startswith(f"status-report cim/{cell}#")).sum())


def test_cell_controllers_report_their_devices_status_to_the_area(nominal: tuple[factory.RunResult, Path]) -> None:
    res, _ = nominal
    # every 5 minutes, from each of the 12 cell controllers, to its area controller
    assert status_reports(res, "c-f2", "front") == 8 * 12 - 1
    assert status_reports(res, "c-transport", "middle") == 8 * 12 - 1
    per_type = res.messages[res.messages["type"] == "status-report"]
    assert set(per_type["dest"]) == {"cim/kitting", "cim/front", "cim/middle", "cim/back", "cim/supervisor"}


def test_a_cell_controller_crash_stops_its_robots_and_delays_but_loses_nothing(
    nominal: tuple[factory.RunResult, Path],
) -> None:
    base, _ = nominal
    res = run('computers.c-f2.crashes={ ttf = "3h", ttr = "10m" }')
    comp = res.computers.set_index("computer")
    assert comp.loc["c-f2", "crashes"] == 2
    assert comp.loc["c-f2", "down_s"] == pytest.approx(1200.0)
    # while it was down it read no status and reported none
    assert 8 * 12 - 1 - 4 <= status_reports(res, "c-f2", "front") < 8 * 12 - 1
    # its robots were down for the crash (failure mode controller:c-f2), the others not
    for robot in ("R04", "R05", "R06"):
        assert res.stations.loc[robot, "down_share"] >= 1200.0 / 25200.0 - 1e-9
    assert res.stations.loc["R07", "down_share"] < 0.01
    # the area controller gave up on the dispatches sent during the crash and sent them
    # again when c-f2 came back; nothing is left undelivered and no order is lost
    assert comp.loc["front", "given_up"] > 0 and comp.loc["front", "resent"] > 0
    assert (comp["undelivered"] == 0).all()
    k, k0 = res.kpis, base.kpis
    assert k["orders_placed"] == k0["orders_placed"]
    assert k["pagers_per_hour"] == pytest.approx(k0["pagers_per_hour"], rel=0.05)
    assert k["order_to_ship_p95_s"] > k0["order_to_ship_p95_s"]


def test_a_shop_floor_crash_delays_orders_but_none_is_lost(nominal: tuple[factory.RunResult, Path]) -> None:
    base, _ = nominal
    res = run('computers.mrp.crashes={ ttf = "3h", ttr = "10m" }')
    comp = res.computers.set_index("computer")
    assert comp.loc["mrp", "crashes"] == 2
    # orders placed while the plant host was down reach it when it is back
    assert comp.loc["hq", "resent"] > 0
    assert res.kpis["orders_placed"] == base.kpis["orders_placed"]
    assert len(res.orders) == len(base.orders)
    assert (comp["undelivered"] == 0).all()


def test_cutting_an_area_uplink_delays_or_drops_only_the_messages_routed_over_it() -> None:
    link = "network/front-backbone"
    res = run(f'network.outages=[{{ link = "{link}", at = "3h", duration = "10m" }}]', until="4h")
    scn = factory.load_scenario(BANDIT)
    area = {f"cim/{c.name}": c.area for c in scn.computers}
    msgs = res.messages
    crosses = msgs["source"].map(area).eq("front") != msgs["dest"].map(area).eq("front")
    t0, t1 = 3 * 3600.0, 3 * 3600.0 + 600.0
    during = (msgs["sent_s"] >= t0) & (msgs["sent_s"] < t1)
    hit = msgs[crosses & during]
    assert len(hit) > 100
    # each either waited for the restore or was dropped at the cut link (buffer of 64)
    delivered = hit[hit["status"] == "delivered"]
    assert (delivered["delivered_s"] >= t1).all()
    dropped = msgs[msgs["status"] == "dropped"]
    assert len(dropped) > 0 and (dropped["link"] == link).all()
    assert set(dropped.index) <= set(hit.index)
    # the rest of the plant network did not notice
    other = msgs[~crosses & during & (msgs["status"] == "delivered")]
    assert len(other) > 100 and other["latency_s"].max() < 0.05
    # commands lost on the link were retried and got through
    comp = res.computers.set_index("computer")
    assert comp["retries"].sum() > 0


def test_same_seed_same_digest_different_seed_different() -> None:
    a = run(until="2h", events="none").digest()
    b = run(until="2h", events="none").digest()
    c = run(until="2h", events="none", seed=2).digest()
    assert a == b != c


def test_the_mes_database_is_a_temporary_file_until_saved(tmp_path: Path) -> None:
    import gc

    res = run(until="2h", events="none")
    temp = Path(str(res.mes_path))
    assert temp.exists() and temp.parent == Path(__import__("tempfile").gettempdir())
    res.save(tmp_path)
    assert not temp.exists() and (tmp_path / "mes.sqlite").exists()
    with sqlite3.connect(tmp_path / "mes.sqlite") as db:
        assert db.execute("SELECT COUNT(*) FROM work_orders").fetchone()[0] > 0
    # a result that is never saved does not leave its database behind
    other = run(until="2h", events="none")
    temp = Path(str(other.mes_path))
    assert temp.exists()
    del other
    gc.collect()
    assert not temp.exists()


def test_an_area_sees_a_silent_cell_and_the_robots_down_in_its_cells() -> None:
    from factory.cim.area import AreaController
    from factory.scenario.build import build
    from factory.sim import Simulation

    scn = factory.load_scenario(
        BANDIT,
        [
            'computers.c-f2.crashes={ ttf = "3h", ttr = "30m" }',
            'stations.R01.failures=[{ ttf = "3h", ttr = "30m", crew = "maint" }]',
        ],
    )
    sim = Simulation(seed=1)
    model = build(scn, sim)
    front = model.computers["front"]
    assert isinstance(front, AreaController)
    sim.run(3 * 3600.0 + 20 * 60.0)  # 20 minutes into the crash of c-f2 and the failure of R01
    counts = front.status_counts()
    assert counts["cells_silent"] == 1  # c-f2 has said nothing for 20 minutes
    assert counts["cells_reporting"] == 3
    assert counts["servers_down"] == 1  # R01, reported by c-f1
    sim.run(3 * 3600.0 + 50 * 60.0)  # both back
    counts = front.status_counts()
    assert counts["cells_silent"] == 0 and counts["servers_down"] == 0 and counts["cells_reporting"] == 4

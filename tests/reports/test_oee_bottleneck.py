"""OEE, bottleneck detection and observed availability against theory and construction.

* Bottleneck (active-period method): in a serial line fed by a Poisson source the
  station with the largest load has the longest busy periods (for an M/M/1 queue
  the mean busy period is E[S] / (1 - rho): 60 s, 300 s and 84 s for 30 s, 50 s
  and 35 s at 60 s interarrival), so it must be named, by a clear margin, in any
  order; the same when the extra load comes from breakdowns (20 min repairs)
  instead of a slower process.
* OEE of one station with exponential failures on an ``always`` clock: the
  availability is MTTF / (MTTF + MTTR); with the resume policy every part takes
  exactly its process time, so the productive share is lambda E[S] and the
  performance (productive time at the ideal speed over run time) is
  lambda E[S] / A; an inspection that rejects a part with probability p gives
  quality 1 - p. Losses and OEE sum to 1 by construction.
* Availability table: MTBF and MTTR against the configured means; the failure
  count against the fail events; the availability against the stations table's
  own state accounting (a second implementation).
* State intervals: per server they tile the window; per station and state they
  give the stations table's shares.

Statistical method (as in tests/support.py): R independent replications with
fixed seeds; a check asserts |mean - theory| < 4 SE and that the SE is below a
stated share of the theory value.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from support import assert_theory

import factory
from factory.reports.availability import availability_table
from factory.reports.bottleneck import active_periods, bottleneck, bottleneck_shares, state_intervals
from factory.reports.oee import SIX_BIG_LOSSES, line_oee, oee_bottleneck, oee_table, oee_waterfall

SOURCE = """
[[sources]]
name = "in"
part = "w"
interarrival = { dist = "exponential", mean = "60s" }
to = "m1"
"""


def _line(process_s: list[float], *, buffer: int | None = None, failures: dict[int, str] | None = None) -> str:
    """source (60 s) -> m1 -> m2 -> ... -> out, exponential process times."""
    body = SOURCE
    for i, p in enumerate(process_s, start=1):
        nxt = f"m{i + 1}" if i < len(process_s) else "out"
        body += f'\n[[stations]]\nname = "m{i}"\nprocess = {{ dist = "exponential", mean = "{p}s" }}\nto = "{nxt}"\n'
        if buffer is not None:
            body += f"buffer = {buffer}\n"
        if failures and i in failures:
            body += f"failures = {failures[i]}\n"
    return body + '\n[[sinks]]\nname = "out"\n'


def _run(body: str, seed: int, until: str = "2d", warmup: str = "2h") -> factory.RunResult:
    scn = factory.loads_scenario(f'[scenario]\nname = "t"\nuntil = "{until}"\nwarmup = "{warmup}"\n' + body)
    return factory.run(scn, seed=seed)


def _assert_clear_bottleneck(res: factory.RunResult, expected: str) -> pd.DataFrame:
    shares = bottleneck_shares(res.events, res.until_s, res.warmup_s)
    assert bottleneck(res.events, res.until_s, res.warmup_s) == expected, shares
    others = shares["total_share"].drop(expected)
    # clear margin: the bottleneck holds the flow up over half the window, 1.5 times longer than any other
    # station (over seeds the ratio is 2-7 for the process-time lines, 1.7-5 for the failure lines)
    assert shares.loc[expected, "total_share"] > 1.5 * others.max(), shares
    assert shares.loc[expected, "total_share"] > 0.5, shares
    # construction: shares are within [0, 1], total = sole + shifting, the sole shares never overlap
    assert ((shares >= 0) & (shares <= 1 + 1e-12)).all().all()
    np.testing.assert_allclose(shares["total_share"], shares["sole_share"] + shares["shifting_share"], atol=1e-12)
    assert shares["sole_share"].sum() <= 1 + 1e-12
    return shares


# ---------------------------------------------------------------------------
# bottleneck
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("buffer", [None, 3])
@pytest.mark.parametrize("process_s", [[30, 50, 35], [50, 35, 30], [35, 30, 50]])
def test_bottleneck_by_process_time(process_s: list[float], buffer: int | None) -> None:
    res = _run(_line(process_s, buffer=buffer), seed=11)
    expected = f"m{process_s.index(50) + 1}"
    _assert_clear_bottleneck(res, expected)
    # the capacity bottleneck of factory.run and the most active station agree; line OEE is rated at it
    assert res.kpis["bottleneck"] == expected
    assert oee_bottleneck(res.stations) == expected
    lo = line_oee(res.stations, res.kpis, {expected: 50.0})
    assert lo == line_oee(res.stations, res.kpis, {expected: 50.0}, station=expected)
    made = res.stations.loc[expected, ["parts_out", "parts_scrapped"]].sum()
    span = res.until_s - res.warmup_s
    # construction: no downtime, setup, scrap or shifts, so OEE = ideal x parts made / window
    assert lo["oee"] == pytest.approx(50.0 * made / span, rel=1e-12)
    assert lo["output_oee"] == pytest.approx(50.0 * res.kpis["parts_out"] / span, rel=1e-12)
    assert lo["availability"] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("where", [1, 2, 3])
def test_bottleneck_by_failures(where: int) -> None:
    # three equal machines (30 s, rho = 1/2); one fails every hour for 20 min (A = 3/4, so it is
    # working or down 2/3 of the time against 1/2): its active periods (working or down, a 20 min repair
    # and the backlog after it) are far longer than the others' busy periods (60 s on average)
    fails = '{ ttf = { dist = "exponential", mean = "1h" }, ttr = { dist = "exponential", mean = "20m" } }'
    res = _run(_line([30, 30, 30], failures={where: fails}), seed=5, until="5d")
    _assert_clear_bottleneck(res, f"m{where}")


def _events(rows: list[tuple[float, str, str]]) -> pd.DataFrame:
    rows = sorted(rows, key=lambda r: r[0])
    return pd.DataFrame(
        {
            "time_s": [r[0] for r in rows],
            "kind": "state",
            "entity": [r[1] for r in rows],
            "part": -1,
            "info": [r[2] for r in rows],
        }
    )


def test_active_periods_multi_server_rule() -> None:
    # station p has two servers; it is active only while both are (server 0: [0, 6), server 1: [4, 10))
    ev = _events(
        [
            (0.0, "cells/p/0", "productive"),
            (6.0, "cells/p/0", "blocked"),
            (4.0, "cells/p/1", "setup"),
            (5.0, "cells/p/1", "productive"),  # setup -> productive: still active, one period
            (10.0, "cells/p/1", "starved"),
            (1.0, "cells/in", "blocked"),  # a source's state: not a station
        ]
    )
    ap = active_periods(ev, until_s=12.0)
    assert ap[["station", "start_s", "end_s", "length_s"]].to_numpy().tolist() == [["p", 4.0, 6.0, 2.0]]
    # clipped to the window, keeping the full length
    ap = active_periods(ev, until_s=12.0, warmup_s=5.0)
    assert ap[["start_s", "end_s", "length_s"]].to_numpy().tolist() == [[5.0, 6.0, 2.0]]
    # down counts as active, off-shift does not
    ev2 = _events(
        [(0.0, "cells/q/0", "down-in-repair"), (3.0, "cells/q/0", "off-shift"), (5.0, "cells/q/0", "productive")]
    )
    assert active_periods(ev2, until_s=8.0)[["start_s", "end_s"]].to_numpy().tolist() == [[0.0, 3.0], [5.0, 8.0]]


def test_shifting_bottleneck_by_construction() -> None:
    # a active [0, 12), b active [8, 18), c active [20, 22): a sole [0, 8), a and b shifting [8, 12),
    # b sole [12, 18), nobody [18, 20), c sole [20, 22), nobody [22, 25)
    ev = _events(
        [
            (0.0, "cells/a/0", "productive"),
            (12.0, "cells/a/0", "starved"),
            (8.0, "cells/b/0", "productive"),
            (18.0, "cells/b/0", "blocked"),
            (20.0, "cells/c/0", "productive"),
            (22.0, "cells/c/0", "starved"),
        ]
    )
    sh = bottleneck_shares(ev, until_s=25.0)
    expected = {"a": (8.0, 4.0), "b": (6.0, 4.0), "c": (2.0, 0.0)}
    for name, (sole, shift) in expected.items():
        assert sh.loc[name, "sole_share"] == pytest.approx(sole / 25.0, abs=1e-12)
        assert sh.loc[name, "shifting_share"] == pytest.approx(shift / 25.0, abs=1e-12)
    assert bottleneck(ev, until_s=25.0) == "a"
    # in the window [10, 25) the overlap is [10, 12); the ranking still uses the whole periods
    sh = bottleneck_shares(ev, until_s=25.0, warmup_s=10.0)
    assert sh.loc["a", "sole_share"] == pytest.approx(0.0, abs=1e-12)
    assert sh.loc["a", "shifting_share"] == pytest.approx(2.0 / 15.0, abs=1e-12)
    assert sh.loc["b", "sole_share"] == pytest.approx(6.0 / 15.0, abs=1e-12)
    assert bottleneck(ev, until_s=25.0, warmup_s=10.0) == "b"
    with pytest.raises(ValueError, match="empty"):
        bottleneck_shares(ev.iloc[0:0], until_s=25.0)


# ---------------------------------------------------------------------------
# OEE and availability against theory
# ---------------------------------------------------------------------------
MTTF_S, MTTR_S, PROCESS_S, INTERARRIVAL_S, P_REJECT = 1200.0, 120.0, 30.0, 60.0, 0.05

ONE_STATION = f"""
[[sources]]
name = "in"
part = "w"
interarrival = {{ dist = "exponential", mean = "{INTERARRIVAL_S}s" }}
to = "v"

[[stations]]
name = "v"
kind = "vision"
process = {{ dist = "exponential", mean = "{PROCESS_S}s" }}
recognition = {1.0 - P_REJECT}
to = "out"
failures = {{ ttf = {{ dist = "exponential", mean = "{MTTF_S}s" }}, ttr = {{ dist = "exponential", mean = "{MTTR_S}s" }}, clock = "always" }}

[[sinks]]
name = "out"
"""


@pytest.fixture(scope="module")
def one_station_runs() -> list[factory.RunResult]:
    return [_run(ONE_STATION, seed=s, until="3d", warmup="2h") for s in range(1, 7)]


def test_oee_single_station_theory(one_station_runs: list[factory.RunResult]) -> None:
    a_theory = MTTF_S / (MTTF_S + MTTR_S)
    rows = [oee_table(r.stations, {"v": PROCESS_S}, observed_s=r.kpis["observed_s"]).loc["v"] for r in one_station_runs]
    assert_theory("availability", [r["availability"] for r in rows], a_theory, max_rel_se=0.01)
    assert_theory("performance", [r["performance"] for r in rows], PROCESS_S / INTERARRIVAL_S / a_theory, 0.02)
    assert_theory("quality", [r["quality"] for r in rows], 1.0 - P_REJECT, max_rel_se=0.005)
    assert_theory("speed factor", [r["speed_factor"] for r in rows], 1.0, max_rel_se=0.02)
    assert_theory("oee", [r["oee"] for r in rows], PROCESS_S / INTERARRIVAL_S * (1.0 - P_REJECT), 0.02)
    for r in rows:
        # construction: the factors multiply to the OEE, the losses and OEE sum to 1
        assert r["availability"] * r["performance"] * r["quality"] == pytest.approx(r["oee"], rel=1e-12)
        assert float(r[list(SIX_BIG_LOSSES)].sum() + r["oee"]) == pytest.approx(1.0, abs=1e-12)
        assert r["planned_share"] == 1.0 and r["setup_adjustments"] == 0.0 and r["startup_rejects"] == 0.0


def test_availability_table_theory(one_station_runs: list[factory.RunResult]) -> None:
    tables = [availability_table(r.events, r.stations, r.until_s, r.warmup_s) for r in one_station_runs]
    assert [list(t.index) for t in tables] == [["v"]] * len(tables)  # equipment only
    assert_theory("mtbf", [t.loc["v", "mtbf_s"] for t in tables], MTTF_S, max_rel_se=0.05)
    assert_theory("mttr", [t.loc["v", "mttr_s"] for t in tables], MTTR_S, max_rel_se=0.05)
    assert_theory("availability", [t.loc["v", "availability"] for t in tables], MTTF_S / (MTTF_S + MTTR_S), 0.01)


def test_availability_table_by_construction() -> None:
    # window [10, 40): m1/0 fails at 5 (repaired at 15), at 20 (repaired at 26) and at 38 (not repaired);
    # m1/1 waits for a crew [12, 14) then is repaired [14, 18); m2 never fails; "in" is a source
    rows = [
        (5.0, "fail", "cells/m1/0", "jam"),
        (5.0, "state", "cells/m1/0", "down-in-repair"),
        (12.0, "fail", "cells/m1/1", "jam"),
        (12.0, "state", "cells/m1/1", "down-waiting-repair"),
        (14.0, "state", "cells/m1/1", "down-in-repair"),
        (15.0, "repair", "cells/m1/0", "jam"),
        (15.0, "state", "cells/m1/0", "productive"),
        (18.0, "repair", "cells/m1/1", "jam"),
        (18.0, "state", "cells/m1/1", "productive"),
        (20.0, "fail", "cells/m1/0", "jam"),
        (20.0, "state", "cells/m1/0", "down-in-repair"),
        (26.0, "repair", "cells/m1/0", "jam"),
        (26.0, "state", "cells/m1/0", "starved"),
        (30.0, "state", "cells/in", "blocked"),
        (38.0, "fail", "cells/m1/0", "jam"),
        (38.0, "state", "cells/m1/0", "down-in-repair"),
    ]
    ev = pd.DataFrame(rows, columns=["time_s", "kind", "entity", "info"]).assign(part=-1)
    st = pd.DataFrame(
        {"kind": ["source", "machine", "machine"], "servers": [0, 2, 1]},
        index=pd.Index(["in", "m1", "m2"], name="station"),
    )
    tab = availability_table(ev, st, until_s=40.0, warmup_s=10.0)
    assert list(tab.index) == ["m1", "m2"]
    down = (15 - 10) + (26 - 20) + (40 - 38) + (18 - 12)
    assert tab.loc["m1", "failures"] == 3  # at 12, 20 and 38
    assert tab.loc["m1", "downtime_s"] == pytest.approx(down, abs=1e-12)
    assert tab.loc["m1", "uptime_s"] == pytest.approx(2 * 30 - down, abs=1e-12)
    assert tab.loc["m1", "availability"] == pytest.approx((2 * 30 - down) / 60, abs=1e-12)
    assert tab.loc["m1", "mtbf_s"] == pytest.approx((2 * 30 - down) / 3, abs=1e-12)
    # repairs of failures begun in the window and finished by its end: 12 -> 18 (crew wait included), 20 -> 26
    assert tab.loc["m1", "mttr_s"] == pytest.approx((6 + 6) / 2, abs=1e-12)
    assert tab.loc["m2", "failures"] == 0 and tab.loc["m2", "availability"] == 1.0
    assert np.isnan(tab.loc["m2", "mtbf_s"]) and np.isnan(tab.loc["m2", "mttr_s"])
    # servers start starved: with no warm-up m1/1 is starved over [0, 12)
    iv = state_intervals(ev, until_s=40.0)
    first = iv[iv["server"] == "cells/m1/1"].iloc[0]
    assert (first["state"], first["start_s"], first["end_s"]) == ("starved", 0.0, 12.0)
    with pytest.raises(ValueError, match="empty"):
        availability_table(ev.iloc[0:0], st, until_s=40.0)


CONSTRUCTION = """
[calendars.day]
work = [["0h", "16h"]]

[crews.fix]
size = 1

[[sources]]
name = "in"
part = { a = 0.5, b = 0.5 }
interarrival = { dist = "exponential", mean = "50s" }
to = "m1"

[[stations]]
name = "m1"
servers = 2
process = { dist = "exponential", mean = "70s" }
setup = "20s"
buffer = 4
to = "m2"
failures = { ttf = { dist = "exponential", mean = "1h" }, ttr = { dist = "exponential", mean = "15m" }, crew = "fix" }
maintenance = { every = "8h", duration = "30m" }

[[stations]]
name = "m2"
process = { dist = "exponential", mean = "40s" }
buffer = 2
calendar = "day"
to = "t"
failures = [
  { name = "jam", ttf = { dist = "exponential", mean = "40m" }, ttr = { dist = "exponential", mean = "3m" }, clock = "busy", crew = "fix" },
  { name = "crash", ttf = { dist = "exponential", mean = "5h" }, ttr = { dist = "exponential", mean = "30m" }, policy = "scrap" },
]

[[stations]]
name = "t"
kind = "vision"
process = "20s"
recognition = 0.9
to = "out"

[[sinks]]
name = "out"
"""


@pytest.fixture(scope="module")
def busy_run() -> factory.RunResult:
    return _run(CONSTRUCTION, seed=3, until="2d", warmup="3h")


def test_availability_table_construction(
    busy_run: factory.RunResult, one_station_runs: list[factory.RunResult]
) -> None:
    for res in [busy_run, *one_station_runs]:
        st = res.stations
        tab = availability_table(res.events, st, res.until_s, res.warmup_s)
        ev = res.events
        in_window = (ev["time_s"] >= res.warmup_s) & (ev["time_s"] < res.until_s)
        for name in tab.index:
            fails = ev[(ev["kind"] == "fail") & in_window & ev["entity"].str.startswith(f"cells/{name}/")]
            assert tab.loc[name, "failures"] == len(fails)
            # second implementation: the servers' own state accounting in the stations table
            assert tab.loc[name, "availability"] == pytest.approx(1.0 - st.loc[name, "down_share"], abs=1e-9)
            span = st.loc[name, "servers"] * (res.until_s - res.warmup_s)
            assert tab.loc[name, "uptime_s"] + tab.loc[name, "downtime_s"] == pytest.approx(span, rel=1e-12)
            if len(fails):
                assert tab.loc[name, "mtbf_s"] == pytest.approx(tab.loc[name, "uptime_s"] / len(fails), rel=1e-12)
            else:
                assert np.isnan(tab.loc[name, "mtbf_s"]) and np.isnan(tab.loc[name, "mttr_s"])
    tab = availability_table(busy_run.events, busy_run.stations, busy_run.until_s, busy_run.warmup_s)
    assert list(tab.index) == ["m1", "m2", "t"]
    assert (tab.loc[["m1", "m2"], "failures"] > 5).all() and tab.loc["t", "failures"] == 0
    # m1 waits for its crew: the identity above holds with down-waiting time in the downtime
    assert busy_run.stations.loc["m1", "down_waiting_share"] > 0


def test_oee_conservation_and_waterfall(busy_run: factory.RunResult) -> None:
    st = busy_run.stations
    assert (st.loc["m1", ["setup_share", "scheduled_down_share", "blocked_share"]] > 0).all()
    assert st.loc["m2", "off_shift_share"] > 0 and st.loc["m2", "parts_scrapped"] > 0
    cycles = {"m1": 70.0, "m2": 40.0, "t": 20.0}
    for ideal in (None, cycles):
        tab = oee_table(st, ideal, observed_s=busy_run.kpis["observed_s"])
        assert list(tab.index) == ["m1", "m2", "t"]
        total = tab[list(SIX_BIG_LOSSES)].sum(axis=1) + tab["oee"]
        np.testing.assert_allclose(total.to_numpy(), 1.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            tab["availability"] * tab["performance"] * tab["quality"], tab["oee"], rtol=1e-12, atol=0
        )
        planned = 1.0 - st.loc[tab.index, "off_shift_share"] - st.loc[tab.index, "scheduled_down_share"]
        np.testing.assert_allclose(tab["planned_share"], planned, rtol=0, atol=1e-15)
        made = st.loc[tab.index, "parts_out"] + st.loc[tab.index, "parts_scrapped"]
        np.testing.assert_allclose(tab["quality"], st.loc[tab.index, "parts_out"] / made, rtol=1e-12)
        np.testing.assert_allclose(tab["breakdowns"], st.loc[tab.index, "down_share"] / planned, rtol=1e-12)
        for name in tab.index:
            wf = oee_waterfall(tab.loc[name])
            assert wf["step"].tolist() == ["planned", *SIX_BIG_LOSSES, "oee"]
            assert wf["end"].iloc[-2] == pytest.approx(tab.loc[name, "oee"], abs=1e-12)
            np.testing.assert_allclose(wf["start"].iloc[2:-1].to_numpy(), wf["end"].iloc[1:-2].to_numpy())
            np.testing.assert_allclose((wf["end"] - wf["start"]).to_numpy(), wf["value"].to_numpy(), atol=1e-15)
    with pytest.raises(ValueError, match="observed_s"):
        oee_table(st, cycles)
    # the vision station's rejects are its quality loss: quality = 1 - recognition failures
    tab = oee_table(st)
    assert tab.loc["t", "quality"] == pytest.approx(0.9, abs=4 * np.sqrt(0.09 / st.loc["t", "parts_in"]))


# ---------------------------------------------------------------------------
# state intervals
# ---------------------------------------------------------------------------
def test_state_intervals_tile_the_window(
    busy_run: factory.RunResult, one_station_runs: list[factory.RunResult]
) -> None:
    for res in [busy_run, one_station_runs[0]]:
        span = res.until_s - res.warmup_s
        iv = state_intervals(res.events, res.until_s, res.warmup_s)
        assert list(iv.columns) == ["station", "server", "state", "start_s", "end_s"]
        assert (iv["start_s"] >= res.warmup_s).all() and (iv["end_s"] <= res.until_s).all()
        assert (iv["end_s"] > iv["start_s"]).all()
        length = iv["end_s"] - iv["start_s"]
        per_server = length.groupby(iv["server"]).sum()
        np.testing.assert_allclose(per_server.to_numpy(), span, rtol=0, atol=1e-9)
        # consecutive intervals of a server touch: no gap, no overlap
        for _, g in iv.groupby("server"):
            np.testing.assert_array_equal(g["start_s"].to_numpy()[1:], g["end_s"].to_numpy()[:-1])
        # no source, and every equipment server is there
        st = res.stations
        eq = st[st["servers"] > 0]
        assert per_server.index.str.match(r"^cells/[^/]+/\d+$").all()
        assert sorted(iv["station"].unique()) == sorted(eq.index)
        # per station and state: the stations table's shares (its own accounting)
        share = length.groupby([iv["station"], iv["state"]]).sum().unstack(fill_value=0.0)
        share = share.div(eq["servers"] * span, axis=0)
        cols = {"productive": "utilization", "setup": "setup_share", "starved": "starved_share"}
        cols |= {"blocked": "blocked_share", "scheduled-down": "scheduled_down_share", "off-shift": "off_shift_share"}
        cols |= {"down-waiting-repair": "down_waiting_share", "down-in-repair": "down_repair_share"}
        for state, col in cols.items():
            got = share[state] if state in share.columns else pd.Series(0.0, index=share.index)
            np.testing.assert_allclose(got.loc[eq.index].to_numpy(), eq[col].to_numpy(dtype=float), atol=1e-9)

"""``factory.run`` and :class:`RunResult`: build, run, and compute the KPIs.

>>> import factory
>>> scn = factory.loads_scenario('''
... [scenario]
... name = "one"
... until = "10h"
... [[sources]]
... name = "in"
... part = "w"
... interarrival = { dist = "exponential", mean = "60s" }
... to = "m1"
... [[stations]]
... name = "m1"
... process = { dist = "exponential", mean = "30s" }
... to = "out"
... [[sinks]]
... name = "out"
... ''')
>>> res = factory.run(scn, seed=1)
>>> res.kpis["parts_out"] > 0, len(res.digest())
(True, 64)
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import json
import math
import os
import platform
import shutil
import tempfile
import time
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ._version import __version__
from .atomic import write_text_atomic, write_with
from .cells.feeders import FEEDER_COLUMNS
from .faults.injector import FAULT_COLUMNS
from .faults.spec import FaultSpec
from .reports.economics import RobotInvestment
from .reports.kpis import MESSAGE_COLUMNS, fault_kpis, line_kpis, message_kpis, message_summary, station_table
from .reports.oee import line_oee
from .reports.orders import order_backlog, order_kpis, quality_kpis
from .scenario.build import Model, build
from .scenario.capacity import capacity_table
from .scenario.check import check_faults, interval_error
from .scenario.economics import EconomicsConfig
from .scenario.errors import ScenarioError, format_path
from .scenario.loader import load
from .scenario.schema import Scenario
from .sim.recorder import EVENT_LEVELS
from .sim.simulation import Simulation
from .sim.timeparse import parse_duration

__all__ = ["BUSES", "RESULTS_SCHEMA_VERSION", "RunResult", "default_interval", "down_minutes", "economics_kpis", "run"]

#: Version of the layout of saved results (docs/results.md).
RESULTS_SCHEMA_VERSION = 1

_DEPENDENCIES = ("simpy", "numpy", "pandas", "networkx", "pyarrow", "pydantic", "scipy", "eclipse-zenoh")

EVENT_COLUMNS = ("time_s", "kind", "entity", "part", "info")

#: The message buses ``run`` knows.
BUSES = ("local", "zenoh")


def default_interval(until_s: float) -> float:
    """The default time-series interval: 1 h; ``until / 24`` for runs under a day and
    ``until / 1000`` for runs over 1000 h (so a series has 24 to 1000 intervals)."""
    if until_s < 86400.0:
        return until_s / 24.0
    return max(3600.0, until_s / 1000.0)


def _versions() -> dict[str, str]:
    out = {"factory": __version__, "python": platform.python_version()}
    for dist in _DEPENDENCIES:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:  # pragma: no cover
            out[dist] = "not installed"
    return out


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return _json_safe(value.item())
    return value


@dataclass
class RunResult:
    """The results of one run (see docs/results.md for every field and file)."""

    scenario: str
    scenario_path: str
    scenario_sha256: str
    seed: int
    until_s: float
    warmup_s: float
    kpis: dict[str, Any]
    stations: pd.DataFrame
    events: pd.DataFrame
    parts: pd.DataFrame
    timeseries: pd.DataFrame
    events_processed: int
    events_logged: int
    wall_s: float
    event_level: str
    messages: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=list(MESSAGE_COLUMNS)))
    components: pd.DataFrame = field(default_factory=pd.DataFrame)
    orders: pd.DataFrame = field(default_factory=pd.DataFrame)
    capacity: pd.DataFrame = field(default_factory=pd.DataFrame)
    model: dict[str, Any] = field(default_factory=dict)
    mes_path: str | None = None
    computers: pd.DataFrame = field(default_factory=pd.DataFrame)
    feeders: pd.DataFrame = field(default_factory=pd.DataFrame)
    faults: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=list(FAULT_COLUMNS)))
    injections: list[str] = field(default_factory=list)
    provenance: dict[str, Any] = field(default_factory=dict)
    _digest: str = ""

    def __post_init__(self) -> None:
        # the run's MES database is a temporary file until save() puts it into a results
        # folder; a result never saved takes it with it when it is garbage collected
        if self.mes_path is not None and Path(self.mes_path).parent == Path(tempfile.gettempdir()):
            weakref.finalize(self, _remove_quietly, self.mes_path)

    def digest(self) -> str:
        """Hex sha256 of the canonical event log of the whole run (from t = 0)."""
        return self._digest

    def summary(self) -> dict[str, Any]:
        """The content of summary.json (JSON-safe: NaN becomes null)."""
        return _json_safe(
            {
                "results_schema": RESULTS_SCHEMA_VERSION,
                "scenario": self.scenario,
                "scenario_path": self.scenario_path,
                "scenario_sha256": self.scenario_sha256,
                "seed": self.seed,
                "until_s": self.until_s,
                "warmup_s": self.warmup_s,
                "digest": self._digest,
                "kpis": self.kpis,
                "model": self.model,
                "events_processed": self.events_processed,
                "events_logged": self.events_logged,
                "events_kept": self.event_level,
                "wall_s": self.wall_s,
                "messages_by_type": message_summary(self.messages, self.warmup_s, self.until_s)
                .reset_index()
                .to_dict(orient="records"),
                "provenance": self.provenance,
            }
        )

    def save(self, out_dir: str | os.PathLike[str]) -> Path:
        """Write summary.json, stations.csv, timeseries.parquet, events.parquet,
        parts.parquet, components.parquet, messages.parquet, computers.csv,
        feeders.csv, faults.csv, orders.csv, capacity.csv (and mes.sqlite, and
        injections.jsonl after live injection or a replay) into ``out_dir``.
        Each file is written atomically and summary.json last, so a folder with
        summary.json is complete."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_with(out / "stations.csv", lambda p: self.stations.to_csv(p, float_format="%.10g"))
        write_with(out / "timeseries.parquet", lambda p: self.timeseries.to_parquet(p, index=False))
        write_with(out / "events.parquet", lambda p: self.events.to_parquet(p, index=False))
        write_with(out / "parts.parquet", lambda p: self.parts.to_parquet(p, index=False))
        write_with(out / "messages.parquet", lambda p: self.messages.to_parquet(p, index=False))
        write_with(out / "components.parquet", lambda p: self.components.to_parquet(p, index=False))
        write_with(out / "orders.csv", lambda p: self.orders.to_csv(p, index=False))
        write_with(out / "capacity.csv", lambda p: self.capacity.to_csv(p, index=False, float_format="%.10g"))
        if self.mes_path is not None:
            src = self.mes_path
            write_with(out / "mes.sqlite", lambda p: _copy(src, p))
            if src != str(out / "mes.sqlite") and Path(src).parent == Path(tempfile.gettempdir()):
                os.unlink(src)
            self.mes_path = str(out / "mes.sqlite")
        write_with(out / "computers.csv", lambda p: self.computers.to_csv(p, index=False))
        write_with(out / "feeders.csv", lambda p: self.feeders.to_csv(p, index=False))
        write_with(out / "faults.csv", lambda p: self.faults.to_csv(p, index=False, float_format="%.10g"))
        if self.injections:
            text = "\n".join(self.injections) + "\n"
            write_text_atomic(out / "injections.jsonl", text)
        write_text_atomic(out / "summary.json", json.dumps(self.summary(), indent=2, sort_keys=False) + "\n")
        return out


ProgressCallback = Callable[[float, float], None]


def run(
    scenario: Scenario | str | os.PathLike[str],
    *,
    seed: int | None = None,
    until: float | str | None = None,
    warmup: float | str | None = None,
    bus: str = "local",
    events: str | None = None,
    overrides: Sequence[str] = (),
    faults: Sequence[FaultSpec | dict[str, Any]] = (),
    progress: ProgressCallback | None = None,
    zenoh: Any = None,
    on_model: Callable[[Model], None] | None = None,
    allow_inject: bool = False,
    replay: str | os.PathLike[str] | None = None,
    pace: float | None = None,
    poll_s: float = 1.0,
    agents: Mapping[str, Sequence[str]] | None = None,
    agent_connect_s: float = 60.0,
) -> RunResult:
    """Build and run a scenario; return its :class:`RunResult`.

    Args:
        scenario: a loaded :class:`Scenario` or the path of a scenario file.
        seed: root seed (default: the scenario's ``seed``).
        until: horizon, seconds or a duration string (default: the scenario's).
        warmup: end of the warm-up (default: the scenario's).
        bus: message bus of the controllers: ``"local"`` (the simulated plant network) or
            ``"zenoh"`` (the same timing, the bytes over Eclipse Zenoh; same digest).
        zenoh: :class:`factory.network.zenoh_bus.ZenohOptions` of the zenoh bus
            (default: a private unix socket, no scouting).
        on_model: called with the built model before the run starts.
        allow_inject: apply faults published on the run's injection key (zenoh bus only),
            at poll instants every ``poll_s`` simulated seconds, journaled (``injections``).
        replay: a journal (injections.jsonl of an earlier run): apply its faults at the
            same instants instead; the run has the same digest as the journaled one.
        pace: hold the run to this many simulated seconds per wall second (to watch, to inject).
        poll_s: poll period of live or replayed injections, simulated seconds.
        agents: cell controllers run by agent processes (``factory agent``), by agent
            name: ``{"a1": ["c-f1", "c-f2"]}`` (zenoh bus only; same digest, see
            :mod:`factory.agents`).
        agent_connect_s: wall-clock seconds to wait for the agents to connect.
        events: events kept: ``none``, ``summary`` or ``full`` (default: the scenario's).
        overrides: ``key.path=value`` changes, applied when ``scenario`` is a path.
        faults: more faults, scheduled after the scenario's own ``[[faults]]`` (specs, or
            tables in the scenario's ``[[faults]]`` format, validated the same way).
        progress: called as ``progress(now_s, until_s)`` during the run.

    Raises:
        factory.ScenarioError: an invalid scenario file or override.
        ValueError: an invalid argument.
    """
    if isinstance(scenario, Scenario):
        if overrides:
            raise ValueError("overrides apply to scenario files; load the scenario with them instead")
        scn = scenario
    else:
        scn = load(scenario, overrides)
    if bus not in BUSES:
        raise ValueError(f"bus {bus!r} is not available (expected one of: {', '.join(BUSES)})")
    root_seed = scn.meta.seed if seed is None else seed
    if isinstance(root_seed, bool) or not isinstance(root_seed, int) or root_seed < 0:
        raise ValueError(f"seed must be a whole number >= 0, got {root_seed!r}")
    until_s = scn.meta.until if until is None else parse_duration(until)
    warmup_s = scn.meta.warmup if warmup is None else parse_duration(warmup)
    if not until_s > 0:
        raise ValueError(f"until must be > 0, got {until!r}")
    if not 0 <= warmup_s < until_s:
        raise ValueError(f"warmup must be >= 0 and before until ({until_s:g} s), got {warmup_s:g} s")
    level = scn.results.events if events is None else events
    if level not in EVENT_LEVELS:
        raise ValueError(f"events must be one of {', '.join(EVENT_LEVELS)}, got {level!r}")
    interval = scn.results.interval or default_interval(until_s)
    too_long = interval_error(scn, until_s)
    if too_long is not None:
        raise too_long
    extra = _fault_specs(scn, faults)

    windows = 0.0
    if agents:
        from .agents import window_of

        windows = window_of(scn, agents)
    if windows > 0:
        from .cim.remote import WindowedEnvironment

        sim = Simulation(root_seed, events=level, env=WindowedEnvironment())
    else:
        sim = Simulation(root_seed, events=level)
    factory_of_bus = None
    made: list[Any] = []  # the bus, to close it also when the build fails
    if bus == "zenoh":
        from .network.zenoh_bus import ZenohBus, ZenohOptions

        options = zenoh if zenoh is not None else ZenohOptions()

        def factory_of_bus(sim: Simulation, network: Any, run: str) -> Any:
            made.append(ZenohBus(sim, network, run, options))
            return made[-1]

    if allow_inject and bus != "zenoh":
        raise ValueError("allow_inject needs the zenoh bus (injections arrive over zenoh)")
    journal = None
    if replay is not None:
        from .faults.live import load_journal

        poll_s, journal = load_journal(replay)
    plan = None
    if agents:
        from .agents import AgentPlan, check_agent_faults, check_agents, hello_of

        if bus != "zenoh":
            raise ValueError("agents need the zenoh bus (bus='zenoh'): they connect to its hub")
        if scn.path.startswith("<"):
            raise ValueError("agents build the scenario from its file: pass the scenario's path")
        checked = check_agents(scn, agents)
        if windows > 0:
            check_agent_faults(scn.faults, checked, f"{scn.path}: faults")
            check_agent_faults(extra, checked, "faults")
        plan = AgentPlan(
            sim,
            checked,
            hello_of(scn, root_seed, overrides),
            connect_s=agent_connect_s,
            window_s=windows,
        )
    try:
        model = build(scn, sim, bus=factory_of_bus, faults=extra, remote=plan.factories() if plan else None)
    except BaseException:
        if plan is not None:
            plan.close()
        for made_bus in made:
            made_bus.close()
        raise
    try:
        live = None
        if allow_inject or journal is not None or pace is not None:
            from .faults.live import LiveFaults

            def validate(table: dict[str, Any]) -> FaultSpec:
                try:
                    return _fault_specs(scn, [table])[0]
                except ScenarioError as exc:
                    raise ValueError(f"{exc.field}: {exc.message}") from None

            live = LiveFaults(sim, model.injector(), validate, poll_s=poll_s, replay=journal, pace=pace)
            if allow_inject and model.bus is not None:
                model.bus.on_inject = live.offer  # type: ignore[attr-defined]
        if on_model is not None:
            on_model(model)
        if plan is not None:
            plan.open_windows(until_s)
        t0 = time.perf_counter()
        sim.run(until_s, warmup=warmup_s, interval=interval, progress=progress)
        sim.finish()
        wall = time.perf_counter() - t0
        result = _result(model, scn, root_seed, until_s, warmup_s, wall)
        if live is not None:
            result.injections = live.journal_lines()
            result.kpis["injections_applied"] = live.n_applied
            result.kpis["injections_malformed"] = live.n_malformed
            result.kpis["injections_target_refused"] = live.n_refused
        if plan is not None:
            result.kpis["agents"] = len(plan.agents)
            result.kpis["agents_lost"] = len(plan.lost())
            result.kpis["agent_window_s"] = plan.window_s
            result.kpis["agent_windows"] = plan.n_busy
            result.kpis["agent_requests"] = sum(link.n_requests for link in plan.links.values())
        if model.bus is not None and hasattr(model.bus, "n_refused"):
            result.kpis["injections_refused"] = model.bus.n_refused
        return result
    finally:
        if plan is not None:
            plan.close()
        if model.bus is not None:
            model.bus.close()


def _fault_specs(scn: Scenario, faults: Sequence[FaultSpec | dict[str, Any]]) -> tuple[FaultSpec, ...]:
    """``faults`` validated as a scenario's ``[[faults]]`` (errors name ``faults[i].field``)."""
    from pydantic import ValidationError

    specs: list[FaultSpec] = []
    for i, item in enumerate(faults):
        if isinstance(item, FaultSpec):
            specs.append(item)
            continue
        try:
            specs.append(FaultSpec.model_validate(item))
        except ValidationError as exc:
            err = exc.errors()[0]
            loc: tuple[str | int, ...] = ("faults", i, *err.get("loc", ()))
            sub = (err.get("ctx") or {}).get("sub")
            if sub:
                loc = (*loc, *(int(p) if p.isdigit() else p for p in str(sub).split(".")))
            raise ScenarioError("<faults>", 0, format_path(loc), str(err.get("msg", exc))) from None
    problems = check_faults(scn, specs)
    if problems:
        raise ScenarioError("<faults>", 0, format_path(problems[0].key), problems[0].message)
    return tuple(specs)


def _result(model: Model, scn: Scenario, seed: int, until_s: float, warmup_s: float, wall: float) -> RunResult:
    sim = model.sim
    rec = sim.recorder
    parts = pd.DataFrame(rec.parts.as_dict())
    parts = parts.astype({"id": "int64", "entered_s": "float64", "left_s": "float64"})
    kpis = line_kpis(
        parts,
        warmup_s=warmup_s,
        until_s=until_s,
        wip_mean=rec.wip.mean(),
        wip_start=rec.wip_at_warmup if warmup_s > 0 else 0,
        wip_end=len(rec.live),
    )
    messages = pd.DataFrame(model.bus.columns() if model.bus else {}, columns=list(MESSAGE_COLUMNS))
    messages = messages.astype({"sent_s": "float64", "delivered_s": "float64", "latency_s": "float64"})
    kpis.update(message_kpis(messages, warmup_s, until_s))
    computers = pd.DataFrame([c.stats() for c in model.computers.values()])
    feeders = pd.DataFrame(
        [f.stats() for n in model.nodes.values() for f in getattr(n, "feeders", {}).values()],
        columns=list(FEEDER_COLUMNS),
    )
    orders = pd.DataFrame([row for c in model.computers.values() for row in getattr(c, "table", list)()])
    faults = pd.DataFrame(model.faults.table() if model.faults else [], columns=list(FAULT_COLUMNS))
    faults = faults.astype(
        {
            "occurrence": "int64",
            "start_s": "float64",
            "end_s": "float64",
            "duration_s": "float64",
            "detected_s": "float64",
        }
    )
    kpis.update(fault_kpis(faults, warmup_s, until_s))
    kpis.update(quality_kpis(parts, warmup_s, until_s))
    if not orders.empty:
        kpis.update(order_kpis(orders, parts, warmup_s, until_s))
    cap_rows = capacity_table(scn)
    capacity = pd.DataFrame(cap_rows)
    if cap_rows:
        worst = max(cap_rows, key=lambda r: r["time_per_unit_s"])
        kpis["line_capacity_per_hour"] = float(worst["capacity_per_hour"])
        kpis["bottleneck"] = str(worst["station"])
    if scn.product is not None:
        kpis[f"{scn.product.unit}s_per_hour"] = kpis["throughput_per_hour"]
    mes_path = next((c.database() for c in model.computers.values() if hasattr(c, "database")), None)
    components = pd.DataFrame(rec.components.as_dict()).astype(
        {"time_s": "float64", "qty": "int64", "defects": "int64", "into": "int64"}
    )
    raw = pd.DataFrame([n.raw_stats() for n in model.nodes.values()])
    stations = station_table(raw, until_s - warmup_s)
    kpis["down_minutes"] = down_minutes(stations, until_s - warmup_s)
    equipment = "servers" in stations and bool((stations["servers"] > 0).any())
    kpis["line_oee"] = line_oee(stations)["oee"] if equipment else math.nan
    if scn.economics is not None:
        kpis.update(economics_kpis(scn.economics, kpis, until_s - warmup_s))
    if model.urpp is not None:
        kpis.update(model.urpp.kpis(warmup_s))
    events = pd.DataFrame.from_records(rec.events(), columns=list(EVENT_COLUMNS))
    events = events.astype({"time_s": "float64", "part": "int64"})
    ts = pd.DataFrame(rec.series)
    if rec.level != "none":
        states = events[events["kind"] == "state"]
        ts_states = pd.DataFrame(
            {
                "time_s": states["time_s"].to_numpy(),
                "interval_s": float("nan"),
                "entity": states["entity"].to_numpy(),
                "metric": "state",
                "value": float("nan"),
                "state": states["info"].to_numpy(),
            }
        )
        ts = pd.concat([ts, ts_states], ignore_index=True) if len(ts_states) else ts
    if not orders.empty and len(ts):
        line = ts[ts["entity"] == "line"]
        backlog = order_backlog(orders, parts, line["time_s"].drop_duplicates())
        backlog["interval_s"] = backlog["time_s"].map(dict(zip(line["time_s"], line["interval_s"], strict=False)))
        backlog["state"] = None
        ts = pd.concat([ts, backlog[list(ts.columns)]], ignore_index=True)
    ts = ts.astype({"time_s": "float64", "interval_s": "float64", "value": "float64"})
    ts["state"] = ts["state"].astype("string")
    provenance = {
        "versions": _versions(),
        "scenario_sha256": scn.sha256,
        "results_schema": RESULTS_SCHEMA_VERSION,
    }
    return RunResult(
        scenario=scn.name,
        scenario_path=scn.path,
        scenario_sha256=scn.sha256,
        seed=seed,
        until_s=until_s,
        warmup_s=warmup_s,
        kpis=kpis,
        stations=stations,
        events=events,
        parts=parts,
        timeseries=ts,
        events_processed=sim.events_processed(),
        events_logged=rec.n_events,
        wall_s=wall,
        event_level=rec.level,
        messages=messages,
        components=components,
        computers=computers,
        feeders=feeders,
        faults=faults,
        orders=orders,
        capacity=capacity,
        model=_model_block(model, scn),
        mes_path=mes_path,
        provenance=provenance,
        _digest=rec.digest(),
    )


def down_minutes(stations: pd.DataFrame, span_s: float) -> float:
    """Station-minutes down (failed or waiting for repair) in the window: the down share of
    every station times its servers and the window, min."""
    if stations.empty or "down_share" not in stations:
        return 0.0
    down = stations["down_share"].fillna(0.0) * stations["servers"].astype(float) * span_s / 60.0
    return float(down.sum())


def economics_kpis(cfg: EconomicsConfig, kpis: dict[str, Any], span_s: float) -> dict[str, Any]:
    """The investment of ``cfg`` valued with the run's throughput and downtime (per year:
    the window scaled to the operating hours of a year)."""
    hours_per_year = cfg.hours_per_day * cfg.days_per_year
    extra_per_hour = (float(kpis["throughput_per_hour"]) - cfg.baseline_per_hour) * cfg.value_per_unit
    down_per_hour = float(kpis["down_minutes"]) * 3600.0 / span_s if span_s > 0 else 0.0
    robot = RobotInvestment(
        investment=cfg.investment,
        life_years=cfg.life_years,
        labor_rate=cfg.labor_rate,
        upkeep_rate=cfg.upkeep_rate,
        hours_per_day=cfg.hours_per_day,
        days_per_year=cfg.days_per_year,
        workers_displaced=cfg.workers_displaced,
        depreciation=cfg.depreciation,
        macrs_class_years=cfg.macrs_class_years,
        salvage=cfg.salvage,
        extra_annual_savings=extra_per_hour * hours_per_year if math.isfinite(extra_per_hour) else 0.0,
        annual_downtime_cost=down_per_hour * hours_per_year * cfg.downtime_cost_per_minute,
    )
    return {
        "annual_labor": robot.annual_labor,
        "annual_upkeep": robot.annual_upkeep,
        "annual_depreciation": robot.annual_depreciation,
        "annual_extra_value": robot.extra_annual_savings,
        "annual_downtime_cost": robot.annual_downtime_cost,
        "annual_savings": robot.annual_savings,
        "roi_percent": robot.roi_percent,
        "payback_years": robot.payback_years,
        "npv": robot.npv(cfg.discount_rate, cfg.tax_rate),
        "irr": robot.irr(cfg.tax_rate),
    }


def _model_block(model: Model, scn: Scenario) -> dict[str, Any]:
    """What the model is made of (summary.json ``model``)."""
    kinds = [getattr(cfg, "kind", "") for _, _, cfg in scn.nodes()]
    product = scn.product
    parts = max((product.parts_per_unit(v) for v in product.variants()), default=0) if product else None
    return {
        "stations": len(kinds),
        "robots": sum(1 for k in kinds if k in ("placer", "robot")),
        "vision_stations": kinds.count("vision"),
        "test_stations": kinds.count("tester"),
        "pretest_stations": kinds.count("pretest"),
        "conveyors": kinds.count("conveyor"),
        "controllers": len(model.computers),
        "parts_per_unit": parts,
        "variants": len(product.variants()) if product else None,
    }


def _remove_quietly(path: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)


def _copy(src: str, dst: Path) -> None:
    shutil.copyfile(src, dst)

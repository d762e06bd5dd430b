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
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from .cells.feeding.components import FEEDER_COLUMNS
from .faults.injector import FAULT_COLUMNS
from .faults.live import LiveFaultOptions
from .faults.spec import FaultSpec
from .network.bus import Bus
from .network.topology import PlantNetwork
from .network.transport import TRANSPORTS, Transport, TransportError, transport_of
from .provenance import versions
from .reports.economics import economics_kpis as _economics_kpis
from .reports.kpis import down_minutes, station_table
from .reports.orders import order_backlog
from .reports.results import RunTables, live_kpis, read_line_rows, read_message_window, run_kpis
from .result import RESULTS_SCHEMA_VERSION, RunResult
from .scenario.build import Model, build
from .scenario.capacity import capacity_table
from .scenario.check import check_faults
from .scenario.economics import EconomicsConfig
from .scenario.errors import ScenarioError, format_path
from .scenario.horizon import horizon_problems
from .scenario.loader import load
from .scenario.schema import Scenario
from .scenario.translate import problem_error
from .scenario.urpp import URPP_COLUMNS
from .sim.recorder import EVENT_LEVELS, RecordSinks
from .sim.simulation import Simulation
from .sim.timeparse import parse_duration
from .store import TABLE_DTYPES, ParquetSink, RunFolder, StateRowSink, concat_parquet

__all__ = ["BUSES", "RESULTS_SCHEMA_VERSION", "RunResult", "default_interval", "down_minutes", "economics_kpis", "run"]

EVENT_COLUMNS = ("time_s", "kind", "entity", "part", "info")

#: The parts of timeseries.parquet while the run goes (interval rows, state rows).
_SERIES_PART, _STATES_PART = "timeseries-intervals.part.parquet", "timeseries-states.part.parquet"

#: The transports ``run`` knows, by name (``bus="local"``): :data:`factory.network.TRANSPORTS`.
BUSES = TRANSPORTS


def default_interval(until_s: float) -> float:
    """The default time-series interval: 1 h; ``until / 24`` for runs under a day and
    ``until / 1000`` for runs over 1000 h (so a series has 24 to 1000 intervals)."""
    if until_s < 86400.0:
        return until_s / 24.0
    return max(3600.0, until_s / 1000.0)


ProgressCallback = Callable[[float, float], None]


def run(
    scenario: Scenario | str | os.PathLike[str],
    *,
    seed: int | None = None,
    until: float | str | None = None,
    warmup: float | str | None = None,
    bus: Transport | str = "local",
    events: str | None = None,
    overrides: Sequence[str] = (),
    faults: Sequence[FaultSpec | dict[str, Any]] = (),
    progress: ProgressCallback | None = None,
    on_model: Callable[[Model], None] | None = None,
    live: LiveFaultOptions | None = None,
) -> RunResult:
    """Build and run a scenario; return its :class:`RunResult`.

    Args:
        scenario: a loaded :class:`Scenario` or the path of a scenario file.
        seed: root seed (default: the scenario's ``seed``).
        until: horizon, seconds or a duration string (default: the scenario's).
        warmup: end of the warm-up (default: the scenario's).
        bus: the transport of the controllers' messages (:mod:`factory.network.transport`),
            or the name of a registered one with its default options: ``"local"`` (the
            simulated plant network) or ``"zenoh"`` (the same timing, the bytes over Eclipse
            Zenoh; same digest). ``ZenohTransport(listen=..., allow_inject=True,
            agents={"a1": ["c-f1"]})`` also takes faults published from outside (applied at
            poll instants, journaled in ``injections``) and leaves cell controllers to agent
            processes (``factory agent``; same digest, see :mod:`factory.agents`).
        events: events kept: ``none``, ``summary`` or ``full`` (default: the scenario's).
        overrides: ``key.path=value`` changes, applied when ``scenario`` is a path.
        faults: more faults, scheduled after the scenario's own ``[[faults]]`` (specs, or
            tables in the scenario's ``[[faults]]`` format, validated the same way).
        progress: called as ``progress(now_s, until_s)`` during the run.
        on_model: called with the built model before the run starts.
        live: faults during the run on any transport: a journal to replay, a pace, the
            poll period (:class:`~factory.faults.live.LiveFaultOptions`).

    Raises:
        factory.ScenarioError: an invalid scenario file or override.
        factory.network.TransportError: agents the scenario cannot give to them (a
            ``ValueError``).
        ValueError: an invalid argument.
    """
    if isinstance(scenario, Scenario):
        if overrides:
            raise ValueError("overrides apply to scenario files; load the scenario with them instead")
        scn = scenario
    else:
        scn = load(scenario, overrides)
    transport = transport_of(bus)
    options = live if live is not None else LiveFaultOptions()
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
    too_big = horizon_problems(scn, until_s)
    if too_big:
        raise problem_error(too_big, scn, [])
    extra = _fault_specs(scn, faults, until_s)

    request = transport.agents()
    windows = 0.0
    checked: dict[str, list[str]] = {}
    if request is not None:
        from .agents import check_agent_faults, check_agents, window_of

        if scn.path.startswith("<"):
            raise ValueError("agents build the scenario from its file: pass the scenario's path")
        try:
            checked = check_agents(scn, request.cells)
        except ValueError as exc:
            raise TransportError(str(exc), "agents") from None
        windows = window_of(scn, checked)
        if windows > 0:
            try:
                check_agent_faults(scn.faults, checked, f"{scn.path}: faults")
                check_agent_faults(extra, checked, "faults")
            except ValueError as exc:
                raise TransportError(str(exc)) from None
    if windows > 0:
        from .cim.remote import WindowedEnvironment

        sim = Simulation(root_seed, events=level, env=WindowedEnvironment())
    else:
        sim = Simulation(root_seed, events=level)
    made: list[Bus] = []  # the bus, to close it also when the build fails

    def open_bus(sim: Simulation, network: PlantNetwork, run: str) -> Bus:
        made.append(transport.open(sim, network, run))
        return made[-1]

    journal = None
    poll_s = options.poll_s
    if options.replay is not None:
        from .faults.live import load_journal

        poll_s, journal = load_journal(options.replay)
    plan = None
    if request is not None:
        from .agents import AgentPlan, hello_of

        plan = AgentPlan(
            sim,
            checked,
            hello_of(scn, root_seed, overrides),
            connect_s=request.connect_s,
            window_s=windows,
        )
    try:
        model = build(scn, sim, bus=open_bus, faults=extra, remote=plan.factories() if plan else None)
    except BaseException:
        if plan is not None:
            plan.close()
        for made_bus in made:
            made_bus.close()
        raise
    folder = RunFolder.temporary()
    sinks = _stream(model, folder)
    try:
        injections = None
        inject = transport.accepts_injections()
        if inject or options.active:
            from .faults.live import LiveFaults

            def validate(table: dict[str, Any]) -> FaultSpec:
                try:
                    return _fault_specs(scn, [table])[0]
                except ScenarioError as exc:
                    raise ValueError(f"{exc.field}: {exc.message}") from None

            injections = LiveFaults(sim, model.injector(), validate, poll_s=poll_s, replay=journal, pace=options.pace)
            if inject and model.bus is not None:
                model.bus.take_injections(injections.offer)
        if on_model is not None:
            on_model(model)
        if plan is not None:
            plan.open_windows(until_s)
        t0 = time.perf_counter()
        sim.run(until_s, warmup=warmup_s, interval=interval, progress=progress)
        sim.finish()
        wall = time.perf_counter() - t0
        result = _result(model, scn, root_seed, until_s, warmup_s, wall, folder, sinks)
        # the counters of the live features (summary.json ``live``); their KPIs come from them
        # and the journal (injections.jsonl) by reports.live_kpis, as recompute_kpis does
        if injections is not None:
            result.injections = injections.journal_lines()
            result.live["injections_malformed"] = injections.n_malformed
            result.live["injections_target_refused"] = injections.n_refused
        if plan is not None:
            result.live["agents"] = len(plan.agents)
            result.live["agents_lost"] = len(plan.lost())
            result.live["agent_window_s"] = plan.window_s
            result.live["agent_windows"] = plan.n_busy
            result.live["agent_requests"] = sum(link.n_requests for link in plan.links.values())
        if model.bus is not None:
            result.live.update(model.bus.kpis())
        result.kpis.update(live_kpis(result.live, result.injections))
        return result
    except BaseException:
        for sink in sinks.values():
            with contextlib.suppress(Exception):
                sink.close()
        folder.close()
        raise
    finally:
        if plan is not None:
            plan.close()
        if model.bus is not None:
            model.bus.close()


def _fault_specs(
    scn: Scenario, faults: Sequence[FaultSpec | dict[str, Any]], until_s: float | None = None
) -> tuple[FaultSpec, ...]:
    """``faults`` validated as a scenario's ``[[faults]]`` for a run to ``until_s`` (s; default the
    scenario's), errors naming ``faults[i].field``."""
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
    problems = check_faults(scn, specs, until_s=until_s)
    if problems:
        raise ScenarioError("<faults>", 0, format_path(problems[0].key), problems[0].message)
    return tuple(specs)


def _stream(model: Model, folder: RunFolder) -> dict[str, ParquetSink]:
    """Attach the Parquet writers of the streamed tables (in ``folder``) to the recorder and the bus."""
    sinks = {
        "parts": ParquetSink(folder.file("parts.parquet"), "parts"),
        "components": ParquetSink(folder.file("components.parquet"), "components"),
        "events": ParquetSink(folder.file("events.parquet"), "events"),
        "messages": ParquetSink(folder.file("messages.parquet"), "messages"),
        "series": ParquetSink(folder.file(_SERIES_PART), "timeseries"),
        "states": ParquetSink(folder.file(_STATES_PART), "timeseries"),
    }
    rec = model.sim.recorder
    rec.stream(
        RecordSinks(
            parts=sinks["parts"],
            components=sinks["components"],
            events=sinks["events"],
            states=StateRowSink(sinks["states"]),
            series=sinks["series"],
        )
    )
    if model.bus is not None:
        model.bus.records.stream(sinks["messages"])
    return sinks


def _result(
    model: Model,
    scn: Scenario,
    seed: int,
    until_s: float,
    warmup_s: float,
    wall: float,
    folder: RunFolder,
    sinks: dict[str, ParquetSink],
) -> RunResult:
    """The run's result tables, as the components hand them over (the large ones streamed to
    ``folder``), and the KPIs computed from them (:func:`factory.reports.run_kpis`, the function
    that recomputes them from a folder, over the tables read the same way)."""
    sim = model.sim
    rec = sim.recorder
    digest = rec.digest()
    if model.bus is not None:
        model.bus.records.drain(final=True)
    for sink in sinks.values():
        sink.close()
    parts = folder.read("parts.parquet")
    computers = pd.DataFrame([c.stats() for c in model.computers.values()])
    feeders = pd.DataFrame(
        [row for n in model.nodes.values() for row in n.feeder_rows()],
        columns=list(FEEDER_COLUMNS),
    )
    orders = pd.DataFrame([row for c in model.computers.values() for row in c.order_rows()])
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
    capacity = pd.DataFrame(capacity_table(scn))
    mes_path = next((path for c in model.computers.values() if (path := c.database_file()) is not None), None)
    raw = pd.DataFrame([n.raw_stats() for n in model.nodes.values()])
    stations = station_table(raw, until_s - warmup_s)
    urpp = None
    if model.urpp is not None:
        urpp = pd.DataFrame(model.urpp.table(), columns=list(URPP_COLUMNS))
        urpp = urpp.astype({"id": "int64", "node": "int64", "time_s": "float64", "latency_s": "float64"})
    # timeseries.parquet: the interval rows, the state rows, then the order book at each interval's end
    ts_parts: list[Path | pd.DataFrame] = [folder.file(_SERIES_PART), folder.file(_STATES_PART)]
    if not orders.empty:
        line = read_line_rows(folder.file(_SERIES_PART))
        if len(line):
            backlog = order_backlog(orders, parts, line["time_s"].drop_duplicates())
            backlog["interval_s"] = backlog["time_s"].map(dict(zip(line["time_s"], line["interval_s"], strict=False)))
            backlog["state"] = None
            ts_parts.append(backlog[list(TABLE_DTYPES["timeseries"])])
    concat_parquet(folder.file("timeseries.parquet"), "timeseries", ts_parts)
    for name in (_SERIES_PART, _STATES_PART):
        folder.file(name).unlink()
    window = read_message_window(folder.file("messages.parquet"), warmup_s, until_s)
    block = _model_block(model, scn)
    economics = scn.economics.model_dump(mode="json") if scn.economics is not None else None
    tables = RunTables(
        until_s=until_s,
        warmup_s=warmup_s,
        parts=parts,
        timeseries=read_line_rows(folder.file("timeseries.parquet")),
        stations=stations,
        messages=window,
        faults=faults,
        orders=orders,
        capacity=capacity,
        urpp=urpp,
        unit=block["unit"],
        economics=economics,
    )
    kpis = run_kpis(tables)
    provenance = {
        "versions": versions(),
        "scenario_sha256": scn.sha256,
        "inputs": [i.as_dict() for i in scn.inputs],
        "inputs_sha256": scn.inputs_sha256,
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
        events_processed=sim.events_processed(),
        events_logged=rec.n_events,
        wall_s=wall,
        event_level=rec.level,
        computers=computers,
        feeders=feeders,
        faults=faults,
        orders=orders,
        capacity=capacity,
        model=block,
        mes_path=mes_path,
        urpp=urpp,
        economics=economics,
        provenance=provenance,
        messages_by_type=window.summary(),
        _digest=digest,
        _folder=folder,
        _tables={"parts": parts},
    )


def economics_kpis(cfg: EconomicsConfig, kpis: dict[str, Any], span_s: float) -> dict[str, Any]:
    """The investment of ``cfg`` valued with the run's throughput and downtime (per year:
    the window scaled to the operating hours of a year); see
    :func:`factory.reports.economics.economics_kpis`."""
    return _economics_kpis(cfg.model_dump(mode="json"), kpis, span_s)


def _model_block(model: Model, scn: Scenario) -> dict[str, Any]:
    """What the model is made of (summary.json ``model``)."""
    kinds = [node.kind for node in model.nodes.values()]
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
        "unit": product.unit if product else None,
    }

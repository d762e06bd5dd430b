"""Checks across tables: names, references, the flow graph and part types.

Each check yields :class:`Problem` records located in the *expanded* document
(section, index, key path); the loader maps them to file lines. Checks run only
on a document that passed schema validation.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, cast

from ..cells.core.motion import MotionConfig
from ..cells.core.node import NODE_KINDS, EquipmentNode, NodeConfig
from ..cells.core.routing import RouteSpec
from ..cells.feeding.components import FeederConfig
from ..cells.robotics.placer import PlacerConfig
from ..cells.robotics.robot import RobotConfig
from ..cells.stations.assembly import AssemblyConfig
from ..faults.registry import FAULT_KINDS, TARGET_CLASSES
from ..faults.spec import FaultSpec, matches
from ..sim.timeparse import format_duration
from ..urpp.config import UrppConfig
from ..urpp.topology import build_esdn
from .errors import Key, Problem
from .horizon import fault_occurrence_problems, horizon_problems
from .schema import Scenario
from .urpp import UrppScenarioConfig

if TYPE_CHECKING:
    import networkx as nx

__all__ = [
    "Problem",
    "check",
    "check_faults",
    "fault_targets",
    "urpp_targets",
]


def _nodes(scn: Scenario) -> list[tuple[str, int, NodeConfig]]:
    return scn.nodes()


def _route_targets(spec: RouteSpec) -> list[tuple[Key, str]]:
    if spec.kind == "fixed":
        return [((), spec.targets[0])]
    if spec.kind == "probability":
        return [((t,), t) for t in spec.targets]
    return [(("by_part", ptype), t) for ptype, t in spec.by_part]


def check(scn: Scenario) -> list[Problem]:
    """Every problem found, in document order within each check."""
    problems: list[Problem] = []
    for check_fn in (
        _check_presence,
        _check_horizon,
        _check_names,
        _check_references,
        _check_routes,
        _check_flow,
        _check_types,
        _check_computers,
        _check_controlled,
        _check_programs,
        _check_scenario_faults,
        _check_motion_controllers,
        _check_urpp_hosts,
        _check_network,
    ):
        problems.extend(check_fn(scn))
        if problems:
            break  # later checks assume the earlier ones passed
    return problems


def _check_presence(scn: Scenario) -> Iterator[Problem]:
    if not any(cfg.creates() for _, _, cfg in _nodes(scn)):
        yield Problem(
            None,
            None,
            ("sources",),
            "no sources (expected at least one [[sources]] table or a bowl feeder)",
        )
    if not scn.sinks:
        yield Problem(None, None, ("sinks",), "no sinks (expected at least one [[sinks]] table)")
    if scn.meta.warmup >= scn.meta.until:
        yield Problem(
            None,
            None,
            ("scenario", "warmup"),
            f"warm-up {format_duration(scn.meta.warmup)} is not before until {format_duration(scn.meta.until)}"
            " (expected warmup < until)",
        )


def _check_horizon(scn: Scenario) -> Iterator[Problem]:
    yield from horizon_problems(scn, scn.meta.until, faults=False)  # the faults': check_faults


def _check_names(scn: Scenario) -> Iterator[Problem]:
    seen: dict[str, tuple[str, int]] = {}
    for section, i, cfg in _nodes(scn):
        if cfg.name in seen:
            s0, i0 = seen[cfg.name]
            yield Problem(
                section,
                i,
                ("name",),
                f"duplicate name {cfg.name!r} (already used by {s0}[{i0}]; expected unique names)",
            )
        else:
            seen[cfg.name] = (section, i)


def _check_references(scn: Scenario) -> Iterator[Problem]:
    tables: dict[str, dict[str, Any]] = {"crew": scn.crews, "calendar": scn.calendars, "operators": scn.operators}
    feeders = {
        (cfg.name, f.part): f
        for _, _, cfg in _nodes(scn)
        for f in (cfg.feeders if isinstance(cfg, PlacerConfig) else ())
    }
    headers = {
        "crew": "[crews.<name>]",
        "calendar": "[calendars.<name>]",
        "operators": "[operators.<name>]",
    }
    by_name = {cfg.name: cfg for _, _, cfg in _nodes(scn)}
    for section, i, cfg in _nodes(scn):
        for key, kind, name in cfg.references():
            if kind == "pick":
                target = by_name.get(name)
                if target is None:
                    yield Problem(
                        section,
                        i,
                        key,
                        f"unknown node {name!r} (expected a buffer, magazine or bowl feeder)",
                    )
                elif not target.is_pick_store():
                    yield Problem(
                        section,
                        i,
                        key,
                        f"cannot pick from {name!r} (expected a buffer, magazine or bowl feeder without `to`)",
                    )
                continue
            if kind == "feeds":
                part, name = name, cfg.feeds  # type: ignore[attr-defined]
                f = feeders.get((name, part))
                if name not in by_name:
                    yield Problem(section, i, key, f"unknown node {name!r} (expected a placement robot)")
                elif f is None or not f.pretested:
                    msg = f"{name!r} has no pretested feeder for {part!r} (expected a feeder with pretested = true)"
                    yield Problem(section, i, key, msg)
                continue
            known = tables[kind]
            if name not in known:
                listed = ", ".join(sorted(known)) or "none defined"
                yield Problem(
                    section,
                    i,
                    key,
                    f"unknown {kind} {name!r} (expected one of {headers[kind]}: {listed})",
                )
    for pool, pcfg in scn.operators.items():
        if pcfg.calendar is not None and pcfg.calendar not in scn.calendars:
            listed = ", ".join(sorted(scn.calendars)) or "none defined"
            yield Problem(
                None,
                None,
                ("operators", pool, "calendar"),
                f"unknown calendar {pcfg.calendar!r} (expected one of: {listed})",
            )


def _check_routes(scn: Scenario) -> Iterator[Problem]:
    by_name = {cfg.name: cfg for _, _, cfg in _nodes(scn)}
    for section, i, cfg in _nodes(scn):
        specs = cfg.route_specs()
        if cfg.needs_route() and "to" not in specs:
            yield Problem(
                section,
                i,
                ("to",),
                "missing (expected where finished parts go: a node name or a routing table)",
            )
        for key, spec in specs.items():
            for sub, target in _route_targets(spec):
                node = by_name.get(target)
                if node is None:
                    yield Problem(
                        section,
                        i,
                        (key, *sub),
                        f"unknown node {target!r} (expected a source, station or sink name)",
                    )
                elif not node.takes_parts():
                    kind = node.kind or "node"
                    yield Problem(
                        section,
                        i,
                        (key, *sub),
                        f"{target!r} takes no parts (it is a {kind}; expected a station or sink)",
                    )
                elif target == cfg.name:
                    yield Problem(
                        section,
                        i,
                        (key, *sub),
                        f"{target!r} routes to itself (expected another node)",
                    )


def _flow_edges(scn: Scenario) -> Iterator[tuple[str, str]]:
    """The edges of the material flow: one for every route and every robot pick."""
    for _, _, cfg in _nodes(scn):
        for spec in cfg.route_specs().values():
            for _, target in _route_targets(spec):
                yield cfg.name, target
        for _, kind, name in cfg.references():
            if kind == "pick":
                yield name, cfg.name


def flow_graph(scn: Scenario) -> nx.DiGraph:
    """The material-flow graph: an edge for every route and every robot pick."""
    import networkx as nx  # here, not with the module: a valid scenario is checked without it

    g = nx.DiGraph()
    for _, _, cfg in _nodes(scn):
        g.add_node(cfg.name)
    g.add_edges_from(_flow_edges(scn))
    return g


def _reachable(starts: set[str], edges: dict[str, set[str]]) -> set[str]:
    """``starts`` and every node reached from one of them along ``edges`` (node -> next nodes)."""
    seen = set(starts)
    todo = list(starts)
    while todo:
        for nxt in edges.get(todo.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


def _check_flow(scn: Scenario) -> Iterator[Problem]:
    forward: dict[str, set[str]] = {}
    backward: dict[str, set[str]] = {}
    for a, b in _flow_edges(scn):
        forward.setdefault(a, set()).add(b)
        backward.setdefault(b, set()).add(a)
    sinks = {cfg.name for cfg in scn.sinks}
    reached = _reachable({cfg.name for _, _, cfg in _nodes(scn) if cfg.creates()}, forward)
    can_exit = _reachable(sinks, backward)
    dead = {n for n in reached if n not in can_exit}
    if not dead:
        return
    import networkx as nx  # only to say where the parts get stuck

    g = flow_graph(scn)
    index = {cfg.name: (section, i, cfg) for section, i, cfg in _nodes(scn)}

    def order(n: str) -> tuple[int, int]:
        return ("sources", "stations", "sinks").index(index[n][0]), index[n][1]

    # Blame where the parts get stuck: a group of dead nodes that parts cannot
    # leave (a cycle without exit, or a dead end), not the nodes that feed it.
    cond = nx.condensation(g.subgraph(dead))
    stuck = [c for c in cond.nodes if cond.out_degree(c) == 0]
    groups = [sorted(cast(set[str], cond.nodes[c]["members"]), key=order) for c in stuck]
    members = min(groups, key=lambda m: order(m[0]))
    first = members[0]
    section, i, _ = index[first]
    if len(members) > 1:
        cycle = nx.find_cycle(g.subgraph(members), source=first)
        names = [u for u, _ in cycle] + [cycle[0][0]]
        msg = f"parts go round {' -> '.join(names)} and never reach a sink (expected an exit from the cycle)"
    else:
        msg = "parts that reach here never reach a sink (expected a `to`, or a robot that picks from it)"
    yield Problem(section, i, ("to",), msg)


def arriving_types(scn: Scenario) -> dict[str, set[str]]:
    """The part types that can reach each node (a fixpoint over the flow graph)."""
    nodes = {cfg.name: cfg for _, _, cfg in _nodes(scn)}
    arriving: dict[str, set[str]] = {n: set(cfg.creates()) for n, cfg in nodes.items()}
    changed = True
    rounds = 0
    while changed and rounds < 10 * len(nodes) + 10:
        changed = False
        rounds += 1
        for name, cfg in nodes.items():
            out = cfg.output_types(arriving[name])
            for spec in cfg.route_specs().values():
                for ptype, target in _deliveries(spec, out):
                    if target in arriving and ptype not in arriving[target]:
                        arriving[target].add(ptype)
                        changed = True
    return arriving


def _check_types(scn: Scenario) -> Iterator[Problem]:
    """Propagate part types through the graph; check what each node receives."""
    nodes = {cfg.name: (section, i, cfg) for section, i, cfg in _nodes(scn)}
    arriving = arriving_types(scn)
    for name, (section, i, cfg) in nodes.items():
        out = cfg.output_types(arriving[name])
        for key, spec in cfg.route_specs().items():
            if spec.kind == "by_part":
                mapped = {p for p, _ in spec.by_part}
                for ptype in sorted(out):
                    if ptype not in mapped and "*" not in mapped:
                        yield Problem(
                            section,
                            i,
                            (key, "by_part"),
                            f'no route for part type {ptype!r} (expected it or "*" in by_part)',
                        )
            for ptype, target in _deliveries(spec, out):
                tcfg = nodes[target][2]
                accepted = tcfg.accepted_types()
                if accepted is not None and ptype not in accepted:
                    yield Problem(
                        section,
                        i,
                        (key,),
                        f"sends {ptype!r} parts to {target!r}, which takes only {', '.join(sorted(accepted))} "
                        "(expected a matching bom or picks)",
                    )
    for name, (section, i, cfg) in nodes.items():
        accepted = cfg.accepted_types()
        bom = cfg.bom if isinstance(cfg, AssemblyConfig) else None
        if accepted is not None and bom is not None:
            for ptype in bom:
                if ptype not in arriving[name]:
                    yield Problem(
                        section,
                        i,
                        ("bom", ptype),
                        f"no {ptype!r} parts ever reach {name!r} (expected a route that brings them)",
                    )
        for k, pick in enumerate(cfg.picks if isinstance(cfg, RobotConfig) else ()):
            store = pick.from_ or name
            if pick.part not in arriving.get(store, set()):
                yield Problem(
                    section,
                    i,
                    ("picks", k, "part"),
                    f"no {pick.part!r} parts ever reach {store!r} (expected a route that brings them)",
                )


def _deliveries(spec: RouteSpec, types: set[str]) -> Iterator[tuple[str, str]]:
    if spec.kind == "by_part":
        mapping = dict(spec.by_part)
        for ptype in sorted(types):
            target = mapping.get(ptype, mapping.get("*"))
            if target is not None:
                yield ptype, target
        return
    for ptype in sorted(types):
        for target in spec.targets:
            yield ptype, target


def _check_computers(scn: Scenario) -> Iterator[Problem]:
    nodes = {cfg.name: (section, cfg) for section, _, cfg in _nodes(scn)}
    computers = {c.name for c in scn.computers}
    seen: dict[str, int] = {}
    controlled: dict[str, str] = {}
    for i, comp in enumerate(scn.computers):
        if comp.name in seen:
            yield Problem(
                "computers", i, ("name",), f"duplicate computer {comp.name!r} (already computers[{seen[comp.name]}])"
            )
            continue
        seen[comp.name] = i
        for key, kind, name in comp.references():
            if kind == "device":
                found = nodes.get(name)
                if found is None:
                    yield Problem("computers", i, key, f"unknown device {name!r} (expected a station name)")
                elif not NODE_KINDS[found[0], found[1].kind].equipment:
                    yield Problem("computers", i, key, f"{name!r} has no servers to command (expected a station)")
                elif name in controlled:
                    yield Problem("computers", i, key, f"{name!r} is already controlled by {controlled[name]!r}")
                else:
                    controlled[name] = comp.name
            elif kind == "area" and name not in scn.network.areas:
                listed = ", ".join(sorted(scn.network.areas)) or "none defined"
                yield Problem("computers", i, key, f"unknown network area {name!r} (expected one of: {listed})")
            elif kind == "computer" and name not in computers:
                listed = ", ".join(sorted(computers))
                yield Problem("computers", i, key, f"unknown computer {name!r} (expected one of: {listed})")
            elif kind == "controlled" and name not in comp.controls:
                yield Problem(
                    "computers", i, key, f"{name!r} is not among the devices it controls (expected in `controls`)"
                )


def _check_controlled(scn: Scenario) -> Iterator[Problem]:
    controlled = {d for c in scn.computers for d in c.controls}
    for section, i, cfg in _nodes(scn):
        if cfg.needs_controller() and cfg.name not in controlled:
            kind = cfg.kind or "node"
            msg = f"a {kind} works only when a computer commands it (expected a [[computers]] table that controls it)"
            yield Problem(section, i, ("name",), msg)


def _check_programs(scn: Scenario) -> Iterator[Problem]:
    nodes = {cfg.name for _, _, cfg in _nodes(scn)}
    have = {(p.device, p.part) for p in scn.programs}
    for i, prog in enumerate(scn.programs):
        if prog.device not in nodes:
            yield Problem(
                None, None, ("programs", i, "device"), f"unknown device {prog.device!r} (expected a station name)"
            )
    arriving = arriving_types(scn)
    for i, comp in enumerate(scn.computers):
        for device, ptype, key in comp.programs_needed(arriving):
            if (device, ptype) not in have:
                yield Problem(
                    "computers",
                    i,
                    key,
                    f"no program for part {ptype!r} on {device!r} in the machine files "
                    f"(expected a [[programs]] table with device = {device!r}, part = {ptype!r})",
                )


def host_links(scn: Scenario) -> set[str]:
    """Names of the links of the plant network the scenario's computers make."""
    links = {f"network/{area}-backbone" for area in scn.network.areas}
    for comp in scn.computers:
        links.add(f"network/{comp.name}-{comp.area}" if comp.area else f"network/backbone-{comp.name}")
    return links


def _check_network(scn: Scenario) -> Iterator[Problem]:
    links = host_links(scn)
    for i, outage in enumerate(scn.network.outages):
        if outage.link not in links:
            listed = ", ".join(sorted(links)) or "none (no computers)"
            yield Problem(
                None,
                None,
                ("network", "outages", i, "link"),
                f"unknown link {outage.link!r} (expected one of: {listed})",
            )


def fault_targets(scn: Scenario) -> dict[str, set[str]]:
    """The paths a fault may hit in the model of ``scn``, by target class."""
    out: dict[str, set[str]] = {c: set() for c in TARGET_CLASSES}
    for section, _, cfg in scn.nodes():
        cls = NODE_KINDS.get((section, cfg.kind))
        path = f"cells/{cfg.name}"
        if cls is not None and issubclass(cls, EquipmentNode):
            out["station"].add(path)
        if cfg.kind == "conveyor":
            out["conveyor"].add(path)
        for name in type(cfg).model_fields:
            value = getattr(cfg, name)
            feeders = value if isinstance(value, list) else [value]
            for f in feeders:
                if isinstance(f, FeederConfig):
                    out["feeder"].add(f"{path}/feeders/{f.part}")
    if scn.computers:
        out["link"] = host_links(scn)
    out["computer"] = {f"cim/{c.name}" for c in scn.computers}
    if scn.urpp is not None:
        out["urpp"] = urpp_targets(scn.urpp)
    return out


def urpp_targets(cfg: UrppConfig) -> set[str]:
    """The paths of a URPP's switches, links, nodes and versions (what its fault kinds hit)."""
    graph = build_esdn(cfg.n_ports)
    paths = {str(d["name"]) for n, d in graph.nodes(data=True) if n[0] == "sw"}
    paths |= {str(d["name"]) for _, _, d in graph.edges(data=True)}
    station = cfg.n_ports - 1 if cfg.station_port is None else cfg.station_port
    paths |= {f"urpp/node/{i}" for i in range(cfg.n_ports) if i != station}
    paths |= {f"urpp/version/{t.name}/{v}" for t in cfg.tasks for v in range(cfg.versions)}
    for host in cfg.hosts if isinstance(cfg, UrppScenarioConfig) else ():
        paths |= {f"urpp/host/{host}/node/{i}" for i in range(cfg.versions)}
    return paths


def check_faults(
    scn: Scenario,
    specs: tuple[FaultSpec, ...] | list[FaultSpec],
    key: Key = ("faults",),
    until_s: float | None = None,
) -> list[Problem]:
    """Problems of the fault schedule ``specs`` for the model of ``scn``: targets that match
    nothing the kind can hit, repair crews that do not exist, recurring faults that would occur
    more than :data:`MAX_OCCURRENCES` times over ``until_s`` (default: the scenario's ``until``), s."""
    problems: list[Problem] = []
    targets = fault_targets(scn)
    problems.extend(fault_occurrence_problems(specs, scn.meta.until if until_s is None else until_s, key))
    for i, spec in enumerate(specs):
        kind = FAULT_KINDS[spec.kind]
        pool = targets[kind.target]
        if not any(matches(spec.target, p) for p in pool):
            problems.append(
                Problem(
                    None,
                    None,
                    (*key, i, "target"),
                    f"{spec.target!r} matches no {kind.target} of this scenario "
                    f"(expected {TARGET_CLASSES[kind.target]}; e.g. {', '.join(sorted(pool)[:3]) or 'none here'})",
                )
            )
        crew = spec.params.get("crew")
        if isinstance(crew, str) and crew not in scn.crews:
            listed = ", ".join(sorted(scn.crews)) or "none defined"
            problems.append(
                Problem(None, None, (*key, i, "params", "crew"), f"unknown crew {crew!r} (expected one of: {listed})")
            )
    return problems


def _check_scenario_faults(scn: Scenario) -> Iterator[Problem]:
    yield from check_faults(scn, scn.faults)


def _check_urpp_hosts(scn: Scenario) -> Iterator[Problem]:
    """Computers hosted by the URPP exist and have no crash model of their own."""
    if scn.urpp is None:
        return
    names = {c.name: i for i, c in enumerate(scn.computers)}
    for j, host in enumerate(scn.urpp.hosts):
        if host not in names:
            listed = ", ".join(sorted(names)) or "none"
            yield Problem(None, None, ("urpp", "hosts", j), f"unknown computer {host!r} (expected one of: {listed})")
        elif scn.computers[names[host]].crashes is not None:
            yield Problem(
                "computers",
                names[host],
                ("crashes",),
                "a computer the URPP hosts has no crash model of its own (its crashes come from its URPP nodes)",
            )


def _check_motion_controllers(scn: Scenario) -> Iterator[Problem]:
    """A station whose motions a URPP computes needs the scenario's `[urpp]` table."""
    for section, i, cfg in scn.nodes():
        name = cfg.controller if isinstance(cfg, MotionConfig) else "local"
        if name == "urpp" and scn.urpp is None:
            yield Problem(section, i, ("controller",), "no [urpp] table in this scenario (expected one, or local)")
        elif name not in ("local", "urpp"):
            yield Problem(section, i, ("controller",), f"unknown controller {name!r} (expected local or urpp)")

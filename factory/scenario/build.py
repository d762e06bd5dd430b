"""Build a validated scenario into a runnable model on a :class:`Simulation`."""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import simpy

from ..cells.core.downtime import RepairCrews
from ..cells.core.node import NODE_KINDS, BuildContext, Node, NodeConfig
from ..cells.feeding.components import FeederConfig
from ..cim.computers import COMPUTER_KINDS, CimContext, Computer
from ..cim.machine_files import MachineFiles
from ..faults.injector import FaultInjector
from ..faults.spec import FaultSpec
from ..network.bus import Bus, LocalBus
from ..network.topology import PlantNetwork
from ..sim.simulation import Simulation
from ..urpp.replicas import ReplicaGroup
from .schema import Scenario
from .urpp import UrppMotion

__all__ = ["BusFactory", "Model", "build", "run_key"]


@dataclass
class Model:
    """A built model: the simulation, its scenario, its nodes and its control system."""

    sim: Simulation
    scenario: Scenario
    nodes: dict[str, Node]
    crews: RepairCrews
    computers: dict[str, Computer] = field(default_factory=dict)
    bus: Bus | None = None
    network: PlantNetwork | None = None
    faults: FaultInjector | None = None
    urpp: UrppMotion | None = None

    def node(self, name: str) -> Node:
        """The node called ``name``."""
        return self.nodes[name]

    def injector(self) -> FaultInjector:
        """The model's fault injector (made now, with an empty schedule, if it has none)."""
        if self.faults is None:
            self.faults = FaultInjector(self.sim, (), {"crews": self.crews, "network": self.network})
        return self.faults


def _with_supplier_quality(cfg: NodeConfig, ppm: dict[str, float]) -> NodeConfig:
    """``cfg`` with every feeder that does not say its supplier quality taking the BOM's."""

    def fix(f: FeederConfig) -> FeederConfig:
        if f.supplier_ppm is None and f.part in ppm:
            return f.model_copy(update={"supplier_ppm": ppm[f.part]})
        return f

    changes: dict[str, object] = {}
    for name in type(cfg).model_fields:
        value = getattr(cfg, name)
        if isinstance(value, FeederConfig):
            changes[name] = fix(value)
        elif isinstance(value, list) and value and all(isinstance(v, FeederConfig) for v in value):
            changes[name] = [fix(v) for v in value]
    return cfg.model_copy(update=changes) if changes else cfg


def run_key(name: str) -> str:
    """The run's name in bus keys: the scenario name with anything but letters, digits, _ and - made -."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-") or "run"


#: Makes the bus of a model: ``factory(sim, network, run key)``.
BusFactory = Callable[[Simulation, PlantNetwork, str], Bus]
#: Makes the stand-in of a computer run elsewhere: ``factory(sim, config, cim context)``.
RemoteFactory = Callable[[Simulation, Any, CimContext], Computer]


def build(
    scenario: Scenario,
    sim: Simulation,
    bus: Bus | BusFactory | None = None,
    faults: tuple[FaultSpec, ...] = (),
    *,
    remote: Mapping[str, RemoteFactory] | None = None,
    start: bool = True,
) -> Model:
    """Create and wire every node and computer of ``scenario`` on ``sim`` and start them.

    Nodes are created, connected and started in file order (sources, stations,
    sinks), then the computers, so the model is the same for the same scenario.
    A scenario with computers gets a plant network and a bus (``bus``, or the one
    ``bus(sim, network, run key)`` makes, or a :class:`LocalBus` over the network).
    The scenario's fault schedule, then ``faults``, are scheduled by a
    :class:`FaultInjector` once everything runs.

    ``remote`` names computers run elsewhere (by an agent process): for each, the
    factory ``remote[name](sim, config, cim context)`` makes the stand-in that takes
    its place in this simulation. ``start=False`` builds without starting anything
    (an agent builds the whole model that way and starts only its own computers).
    """
    crews = RepairCrews(sim.env, scenario.crews)
    ctx = BuildContext(
        crews=crews,
        calendars=scenario.calendars,
        extras={
            "operators": {
                name: simpy.Resource(sim.env, capacity=p.size) for name, p in sorted(scenario.operators.items())
            },
            "operator_configs": scenario.operators,
        },
    )
    urpp = UrppMotion(sim, scenario.urpp) if scenario.urpp is not None else None
    urpp_faults = urpp.fault_specs() if urpp is not None else []
    if urpp is not None:
        ctx.extras["motion_controllers"] = {"urpp": urpp}
    nodes: dict[str, Node] = {}
    ppm = {b.part_number: b.supplier_ppm for b in scenario.product.bom} if scenario.product is not None else {}
    for section, _, cfg in scenario.nodes():
        cls = NODE_KINDS[(section, cfg.kind)]
        nodes[cfg.name] = cls(sim, _with_supplier_quality(cfg, ppm), ctx)
    for node in nodes.values():
        node.connect(nodes)
    model = Model(sim, scenario, nodes, crews, urpp=urpp)
    if scenario.has_control_system:
        network = PlantNetwork(sim, scenario.network)
        model.network = network
        if bus is None:
            model.bus = LocalBus(sim, network, run=run_key(scenario.name))
        elif isinstance(bus, Bus):
            model.bus = bus
        else:
            model.bus = bus(sim, network, run_key(scenario.name))
        cim = CimContext(model.bus, network, nodes, MachineFiles.of(scenario.programs), scenario.product)
        for ccfg in scenario.computers:
            make = (remote or {}).get(ccfg.name)
            if make is not None:
                make(sim, ccfg, cim)
            else:
                COMPUTER_KINDS[ccfg.kind](sim, ccfg, cim)
        model.computers = cim.computers
        if scenario.urpp is not None:
            ucfg = scenario.urpp
            for host in ucfg.hosts:
                comp = model.computers[host]
                group = ReplicaGroup(sim, f"urpp/host/{host}", ucfg.versions, ucfg.node, comp.crash, comp.restart)
                urpp_faults += group.fault_specs()
        if start:
            network.start()
    if not start:
        return model
    for node in nodes.values():
        node.start()
    for computer in model.computers.values():
        computer.start()
    schedule = tuple(scenario.faults) + tuple(faults) + tuple(urpp_faults)
    if schedule:
        model.faults = FaultInjector(sim, schedule, {"crews": crews, "network": model.network})
        model.faults.start()
    return model

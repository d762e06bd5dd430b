"""Build a validated scenario into a runnable model on a :class:`Simulation`."""

from __future__ import annotations

from dataclasses import dataclass

import simpy

from ..cells.failures import RepairCrews
from ..cells.node import NODE_KINDS, BuildContext, Node
from ..sim.simulation import Simulation
from .schema import Scenario

__all__ = ["Model", "build"]


@dataclass
class Model:
    """A built model: the simulation, its scenario and its nodes by name."""

    sim: Simulation
    scenario: Scenario
    nodes: dict[str, Node]
    crews: RepairCrews

    def node(self, name: str) -> Node:
        """The node called ``name``."""
        return self.nodes[name]


def build(scenario: Scenario, sim: Simulation) -> Model:
    """Create and wire every node of ``scenario`` on ``sim`` and start their processes.

    Nodes are created, connected and started in file order (sources, stations,
    sinks), so the model is the same for the same scenario.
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
    nodes: dict[str, Node] = {}
    for section, _, cfg in scenario.nodes():
        cls = NODE_KINDS[(section, cfg.kind)]  # type: ignore[attr-defined]
        nodes[cfg.name] = cls(sim, cfg, ctx)
    for node in nodes.values():
        node.connect(nodes)
    for node in nodes.values():
        node.start()
    return Model(sim, scenario, nodes, crews)

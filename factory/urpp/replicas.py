"""A replica group of URPP nodes hosting a computer: it is up while a majority of its nodes is.

A scenario may run one of the plant's fault-tolerant computers (the MES, the
supervisor) on the URPP instead of its own hardware: the computer then runs on a
group of ``versions`` URPP nodes (:class:`~factory.urpp.nodes.ProcessorNode`,
``urpp/host/<computer>/node/<i>``). Their faults are URPP faults like any other:
``urpp-node`` faults scheduled by the fault framework — :meth:`ReplicaGroup.fault_specs`
turns the nodes' rates into a recurring schedule (up times exponential at the
permanent rate, repairs exponential with the repair mean, every node repaired on
its own). The computer is down — crashed — while fewer than a majority of its
nodes are fault-free, and restarts when a majority is back. Over a long run its
unavailability is the birth-death chain's (:func:`group_unavailability`).

>>> from factory.faults import FaultInjector
>>> from factory.sim.simulation import Simulation
>>> from factory.urpp.nodes import NodeConfig
>>> sim = Simulation(seed=1)
>>> events = []
>>> g = ReplicaGroup(sim, "urpp/host/mes", 3, NodeConfig(permanent_rate_per_s=1e-3, repair_mean_s=100.0),
...                  on_down=lambda: events.append(("down", sim.now)), on_up=lambda: events.append(("up", sim.now)))
>>> FaultInjector(sim, g.fault_specs()).start()
>>> sim.run(until=1e6)
>>> g.group_failures > 0 and events[0][0] == "down"
True
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..faults.spec import FaultSpec
from ..sim.simulation import Simulation
from .nodes import NodeConfig, ProcessorNode

__all__ = ["ReplicaGroup", "group_unavailability", "node_fault_specs"]


def group_unavailability(n: int, lam: float, mu: float, m: int | None = None, repairers: int | None = None) -> float:
    """Steady-state share of time fewer than ``m`` (default a majority) of ``n`` nodes are up:
    failures at ``(n - k) lam`` with ``k`` failed, repairs at ``min(k, repairers) mu`` (rates 1/s;
    ``repairers=None``: every failed node is repaired on its own).

    >>> round(group_unavailability(3, 0.01, 1.0), 6)  # (3 lam^2 + lam^3) / (1 + lam)^3 with mu = 1
    0.000292
    """
    m = n // 2 + 1 if m is None else m
    weights = [1.0]
    for k in range(n):
        crews = k + 1 if repairers is None else min(k + 1, repairers)
        weights.append(weights[-1] * (n - k) * lam / (crews * mu))
    total = math.fsum(weights)
    return math.fsum(w for k, w in enumerate(weights) if n - k < m) / total


def node_fault_specs(name: str, target: str, node: NodeConfig) -> list[FaultSpec]:
    """The recurring ``urpp-node`` faults of nodes ``target`` (a path or glob) with ``node``'s rates:
    permanent faults at ``permanent_rate_per_s`` repaired in ``repair_mean_s``, transient ones at
    ``transient_rate_per_s`` lasting ``transient_mean_s`` (both exponential)."""
    specs = []
    for kind, rate, mean in (
        ("permanent", node.permanent_rate_per_s, node.repair_mean_s),
        ("transient", node.transient_rate_per_s, node.transient_mean_s),
    ):
        if rate > 0:
            specs.append(
                FaultSpec.model_validate(
                    {
                        "name": f"{name}-{kind}",
                        "kind": "urpp-node",
                        "target": target,
                        "every": {"dist": "exponential", "mean": 1.0 / rate},
                        "duration": {"dist": "exponential", "mean": mean},
                        "params": {"persistence": kind},
                    }
                )
            )
    return specs


class ReplicaGroup:
    """``n`` URPP nodes hosting one computer (see the module docstring).

    Args:
        sim: the simulation.
        path: the group's path (``urpp/host/<computer>``); node ``i`` is ``<path>/node/<i>``.
        n: nodes in the group (odd).
        node: the nodes' fault model (its rates become :meth:`fault_specs`).
        on_down, on_up: called when the group loses, and regains, its majority.
    """

    def __init__(
        self,
        sim: Simulation,
        path: str,
        n: int,
        node: NodeConfig,
        on_down: Callable[[], None],
        on_up: Callable[[], None],
    ) -> None:
        if n < 1 or n % 2 == 0:
            raise ValueError(f"{path}: a replica group needs an odd number of nodes, got {n}")
        self.sim = sim
        self.path = path
        self.n = n
        self.majority = n // 2 + 1
        self.node = node
        self.on_down = on_down
        self.on_up = on_up
        self.group_failures = 0
        quiet = node.model_copy(update={"permanent_rate_per_s": 0.0, "transient_rate_per_s": 0.0})
        self.nodes = [ProcessorNode(sim, i, quiet, name=f"{path}/node/{i}") for i in range(n)]
        for nd in self.nodes:
            nd.listeners.append(self._changed)

    @property
    def up_nodes(self) -> int:
        """Nodes without a fault now."""
        return sum(not nd.faulty for nd in self.nodes)

    @property
    def up(self) -> bool:
        """Whether a majority of the nodes is up."""
        return self.up_nodes >= self.majority

    def fault_specs(self) -> list[FaultSpec]:
        """The recurring faults of the group's nodes, for the fault framework to schedule."""
        return node_fault_specs(self.path.replace("/", "-"), f"{self.path}/node/*", self.node)

    def _changed(self, node: ProcessorNode, faulty: bool) -> None:
        up = self.up_nodes
        if faulty and up == self.majority - 1:
            self.group_failures += 1
            self.on_down()
        elif not faulty and up == self.majority:
            self.on_up()

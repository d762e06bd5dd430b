"""A replica group of URPP nodes hosting a computer: it is up while a majority of its nodes is.

A scenario may run one of the plant's fault-tolerant computers (the MES, the
supervisor) on the URPP instead of its own hardware: the computer then runs on a
group of ``versions`` URPP nodes (``urpp/host/<computer>/node/<i>``) that fail
permanently at the nodes' rate and are repaired one at a time (one repairer) at
the nodes' repair rate. The computer is down — crashed — while fewer than a
majority of its nodes are up, and restarts when a majority is back. Over a long
run its unavailability is the Markov chain's: states ``k`` nodes failed, failure
rate ``(n - k) lam``, repair rate ``mu``; down in the states ``k > n - m``.

>>> from factory.sim.simulation import Simulation
>>> from factory.urpp.nodes import NodeConfig
>>> sim = Simulation(seed=1)
>>> events = []
>>> g = ReplicaGroup(sim, "urpp/host/mes", 3, NodeConfig(permanent_rate_per_s=1e-3, repair_mean_s=100.0),
...                  on_down=lambda: events.append(("down", sim.now)), on_up=lambda: events.append(("up", sim.now)))
>>> sim.run(until=1e6)
>>> g.failures > 0 and len(events) > 0 and events[0][0] == "down"
True
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Generator
from typing import Any

import simpy

from ..sim.simulation import Simulation
from .nodes import NodeConfig

__all__ = ["ReplicaGroup", "group_unavailability"]


def group_unavailability(n: int, lam: float, mu: float, m: int | None = None) -> float:
    """Steady-state share of time fewer than ``m`` (default a majority) of ``n`` nodes are up:
    failures at ``(n - k) lam`` with ``k`` failed, one repairer at ``mu`` (rates 1/s).

    >>> round(group_unavailability(3, 0.01, 1.0), 6)  # (6 lam^2 + 6 lam^3) / (1 + 3 lam + 6 lam^2 + 6 lam^3), mu = 1
    0.000588
    """
    m = n // 2 + 1 if m is None else m
    # birth-death chain: p_k proportional to prod_{j<k} (n - j) lam / mu
    weights = [1.0]
    for k in range(n):
        weights.append(weights[-1] * (n - k) * lam / mu)
    total = sum(weights)
    return sum(w for k, w in enumerate(weights) if n - k < m) / total


class ReplicaGroup:
    """``n`` URPP nodes hosting one computer (see the module docstring).

    Args:
        sim: the simulation.
        path: the group's path (``urpp/host/<computer>``); node ``i`` draws its times from
            ``<path>/node/<i>/ttf`` and ``.../ttr``.
        n: nodes in the group (odd).
        node: the nodes' fault and repair model (``permanent_rate_per_s``, ``repair_mean_s``).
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
        self.up_nodes = n
        self.failures = 0
        self.group_failures = 0
        self._queue: deque[simpy.Event] = deque()
        self._repairing = False
        sim.register(path, self)
        if node.permanent_rate_per_s > 0:
            for i in range(n):
                sim.process(self._life(i))

    @property
    def up(self) -> bool:
        """Whether a majority of the nodes is up."""
        return self.up_nodes >= self.majority

    def _life(self, i: int) -> Generator[simpy.Event, Any, None]:
        sim = self.sim
        ttf = sim.stream(f"{self.path}/node/{i}/ttf")
        ttr = sim.stream(f"{self.path}/node/{i}/ttr")
        while True:
            yield sim.timeout(float(ttf.exponential(1.0 / self.node.permanent_rate_per_s)))
            self.failures += 1
            was_up = self.up
            self.up_nodes -= 1
            sim.recorder.log("urpp-node-fault", f"{self.path}/node/{i}", -1, "permanent")
            if was_up and not self.up:
                self.group_failures += 1
                self.on_down()
            turn = sim.event()
            self._queue.append(turn)
            self._next_repair()
            yield turn  # one repairer: wait for the turn
            yield sim.timeout(float(ttr.exponential(self.node.repair_mean_s)))
            was_up = self.up
            self.up_nodes += 1
            sim.recorder.log("urpp-node-repair", f"{self.path}/node/{i}", -1, "")
            self._repairing = False
            self._next_repair()
            if not was_up and self.up:
                self.on_up()

    def _next_repair(self) -> None:
        if not self._repairing and self._queue:
            self._repairing = True
            self._queue.popleft().succeed()

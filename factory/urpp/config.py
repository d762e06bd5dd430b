"""The configuration of a URPP computer: its task pipeline, versions, spares, mapping, faults
(seconds, bits, probabilities), and the Eckhardt–Lee coincident-failure probability."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from ..config import (
    Config,
    Name,
    NonNegativeReal,
    PositiveCount,
    PositiveReal,
    PositiveSeconds,
    Probability,
    SmallCount,
    Units,
    Whole,
    config_error,
)
from .nodes import NodeConfig
from .switching import SwitchingConfig
from .voting import VOTERS, voter_names

__all__ = ["MAX_PORTS", "ROBOT_PIPELINE", "TaskSpec", "UrppConfig", "coincident_failure_probability"]


class TaskSpec(Config):
    """One task of the control application: ``name``, ``service_s`` (s per execution of a
    version) and ``result_bits`` (size of the result message each version sends, bits)."""

    doc_title = "URPP task"

    name: Name
    service_s: PositiveSeconds
    result_bits: PositiveCount = Field(256, description="Size of the task's result message, bits.")


#: The seed's robot controller pipeline (service times in s, results in bits).
ROBOT_PIPELINE: tuple[TaskSpec, ...] = (
    TaskSpec(name="inverse-kinematics", service_s=2.0e-4, result_bits=256),
    TaskSpec(name="trajectory-planning", service_s=3.0e-4, result_bits=512),
    TaskSpec(name="dynamics", service_s=4.0e-4, result_bits=256),
    TaskSpec(name="arm-control", service_s=1.0e-4, result_bits=128),
)

#: A voter tolerance, same unit as the values, 0 to 1e12.
Tolerance = NonNegativeReal
#: Most ports of a URPP network (its switches and nodes are simulated one by one).
MAX_PORTS = 1024


class UrppConfig(Config):
    """A URPP computer running one n-version control application.

    Attributes:
        n_ports: network ports N (a power of 2); one is the station, the rest are nodes.
        versions: n, versions of every task (odd, >= 3).
        spares: spare nodes (the lowest free nodes), to which a faulty node's tasks move.
        tasks: the task chain (default :data:`ROBOT_PIPELINE`).
        mapping: task name -> the n nodes of its versions (version v on the v-th); default:
            consecutive nodes. Two versions of one task on one node are refused.
        station_port: the station's port (default N - 1).
        request_bits: size of the request message, bits.
        design_fault_probability: q, probability that a version fails on an input.
        difficulty: ``"independent"`` (theta = q) or ``"beta"`` (Eckhardt–Lee, theta ~ Beta).
        difficulty_concentration: c of the beta difficulty (a = q c, b = (1 - q) c).
        shared_wrong_value: probability that the versions failing on an input share one wrong value.
        node: faults and repair of the nodes. network: the switching of the network.
        voter: a registered voter. tolerance: its tolerance (same unit as the values).
        vote_timeout_s: a voter waits at most this long after the first result, s.
    """

    doc_title = "URPP computer"

    n_ports: Annotated[int, Whole(1, MAX_PORTS)] = Field(
        16,
        description="Network ports N (a power of 2, at most 1024): one is the station, the rest are processor nodes.",
    )
    versions: Units = Field(3, description="n, dissimilar versions of every task (odd, >= 3), each on its own node.")
    spares: SmallCount = Field(2, description="Spare nodes to which a faulty node's versions move.")
    tasks: list[TaskSpec] = Field(default_factory=lambda: list(ROBOT_PIPELINE))
    mapping: dict[str, list[int]] | None = Field(
        None,
        description="Task name -> the n nodes of its versions (default: consecutive nodes); "
        "two versions of one task on one node are refused.",
    )
    station_port: SmallCount | None = Field(None, description="The station's port (default N - 1).")
    request_bits: PositiveCount = Field(128, description="Size of the station's request message, bits.")
    design_fault_probability: Probability = Field(
        0.0, description="q: probability that a version fails on an input (a software design fault)."
    )
    difficulty: Literal["independent", "beta"] = Field(
        "independent",
        description="`independent` (every version fails with q) or `beta` "
        "(Eckhardt-Lee: a difficulty shared by the versions).",
    )
    difficulty_concentration: PositiveReal = Field(
        2.0, description="c of the beta difficulty (a = q c, b = (1 - q) c); smaller is more correlated."
    )
    shared_wrong_value: Probability = Field(
        0.0, description="Probability that the versions failing on one input give the same wrong value."
    )
    node: NodeConfig = Field(default_factory=NodeConfig)
    network: SwitchingConfig = Field(default_factory=SwitchingConfig)
    voter: str = Field(
        "exact-majority",
        description="A registered voter: exact-majority, plurality, consensus, median, formalised-majority.",
    )
    tolerance: Tolerance | None = Field(
        None, description="Tolerance of the median and formalised-majority voters (same unit as the values)."
    )
    vote_timeout_s: PositiveSeconds = 1.0e-3

    @model_validator(mode="after")
    def _check(self) -> UrppConfig:
        n, ports = self.versions, self.n_ports
        if ports < 2 or ports & (ports - 1):
            raise config_error(f"got {ports} (expected a power of 2, >= 2)", sub="n_ports")
        if n < 3 or n % 2 == 0:
            raise config_error(f"got {n} (expected an odd number of versions >= 3)", sub="versions")
        if not self.tasks:
            raise config_error("no tasks (expected at least one)", sub="tasks")
        names = [t.name for t in self.tasks]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise config_error(f"task {name!r} appears twice (expected unique names)", sub=f"tasks.{i}.name")
        station = self.station
        if station >= ports:
            raise config_error(f"got {station} (expected a port in [0, {ports}))", sub="station_port")
        if self.voter not in VOTERS:
            raise config_error(f"unknown voter {self.voter!r} (registered: {', '.join(voter_names())})", sub="voter")
        if self.voter in ("median", "formalised-majority") and self.tolerance is None:
            raise config_error(f"voter {self.voter!r} needs a tolerance", sub="tolerance")
        if self.mapping is not None:
            for task in self.mapping:
                if task not in names:
                    raise config_error(f"unknown task {task!r} (tasks: {', '.join(names)})", sub=f"mapping.{task}")
            for task in names:
                nodes = self.mapping.get(task)
                if nodes is None:
                    raise config_error(f"task {task!r} has no nodes (expected {n})", sub=f"mapping.{task}")
                if len(nodes) != n:
                    raise config_error(f"got {len(nodes)} nodes (expected {n}, one per version)", sub=f"mapping.{task}")
                for v, node in enumerate(nodes):
                    if not 0 <= node < ports or node == station:
                        raise config_error(
                            f"node {node} of version {v} is not a node (expected a port in [0, {ports}) "
                            f"other than the station {station})",
                            sub=f"mapping.{task}",
                        )
                    if node in nodes[:v]:
                        raise config_error(
                            f"node {node} runs two versions ({nodes.index(node)} and {v}) of task {task!r} "
                            "(expected n different nodes)",
                            sub=f"mapping.{task}",
                        )
        header = self.network.header_bits
        shortest = min(
            [("request_bits", self.request_bits)] + [(f"{t.name} result_bits", t.result_bits) for t in self.tasks],
            key=lambda m: m[1],
        )
        if shortest[1] < header:
            raise config_error(
                f"got {header} bits, longer than a message ({shortest[0]} = {shortest[1]}) "
                "(expected a header no longer than every message)",
                sub="network.header_bits",
            )
        used = {node for nodes in self.node_map() for node in nodes}
        free = ports - 1 - len(used)
        if self.spares > free:
            raise config_error(f"got {self.spares} spares but only {free} nodes are free", sub="spares")
        return self

    @property
    def station(self) -> int:
        """The station's port."""
        return self.n_ports - 1 if self.station_port is None else self.station_port

    def node_map(self) -> tuple[tuple[int, ...], ...]:
        """The nodes of each task's versions, in task order."""
        if self.mapping is not None:
            return tuple(tuple(self.mapping[t.name]) for t in self.tasks)
        nodes = iter(p for p in range(self.n_ports) if p != self.station)
        out = []
        for _ in self.tasks:
            try:
                out.append(tuple(next(nodes) for _ in range(self.versions)))
            except StopIteration:
                raise config_error(
                    f"{len(self.tasks)} tasks x {self.versions} versions need more than the {self.n_ports - 1} nodes",
                    sub="n_ports",
                ) from None
        return tuple(out)

    def spare_nodes(self) -> tuple[int, ...]:
        """The spare nodes: the lowest nodes that run nothing."""
        used = {node for nodes in self.node_map() for node in nodes}
        free = [p for p in range(self.n_ports) if p != self.station and p not in used]
        return tuple(free[: self.spares])


def coincident_failure_probability(
    n: int, q: float, difficulty: str = "independent", concentration: float = 2.0, m: int | None = None
) -> float:
    """Probability that at least ``m`` (default: a majority) of ``n`` versions fail on an input.

    Independent: ``sum_{k>=m} C(n,k) q^k (1-q)^(n-k)``. Eckhardt–Lee with ``theta ~ Beta(a, b)``,
    ``a = q c``, ``b = (1 - q) c``: ``sum_{k>=m} C(n,k) B(a + k, b + n - k) / B(a, b)`` (beta-binomial).

    >>> round(coincident_failure_probability(3, 0.1), 6), round(coincident_failure_probability(3, 0.1, "beta", 2.0), 6)
    (0.028, 0.076)
    """
    m = n // 2 + 1 if m is None else m
    if difficulty == "independent" or q in (0.0, 1.0):
        return math.fsum(math.comb(n, k) * q**k * (1.0 - q) ** (n - k) for k in range(m, n + 1))
    a, b = q * concentration, (1.0 - q) * concentration

    def lbeta(x: float, y: float) -> float:
        return math.lgamma(x) + math.lgamma(y) - math.lgamma(x + y)

    return math.fsum(math.comb(n, k) * math.exp(lbeta(a + k, b + n - k) - lbeta(a, b)) for k in range(m, n + 1))


# -- plans, records ----------------------------------------------------------------------------

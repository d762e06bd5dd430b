"""Pretest stations: key components are tested one by one before a robot may use them.

The seed's Bandit line: "key components are 100% pretested along the way". A
pretest station takes components of one part number from its own supply (trays
of ``supply.capacity`` units from the supplier, refilled like any feeder),
tests each for ``test`` seconds, and puts the good ones into the *pretested*
feeder of that part number on the robot it ``feeds``. A defective unit is found
with probability ``1 - miss`` and scrapped loose (recorded in the components
table); a good unit is wrongly rejected with probability ``false_reject``. The
station is blocked while the robot's feeder is full and starved while its
supply is empty.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping
from typing import Any, Literal

import simpy
from pydantic import Field

from ..config import Dist, Name, Probability
from ..sim.simulation import Simulation
from ..sim.states import State
from .feeders import Feeder, FeederConfig
from .node import BuildContext, DowntimeConfig, EquipmentNode, Node, register_node_kind
from .queues import ModelError
from .server import Server

__all__ = ["Pretest", "PretestConfig"]


class PretestConfig(DowntimeConfig):
    """A pretest station (`kind = "pretest"`)."""

    doc_title = "pretest"

    kind: Literal["pretest"] = "pretest"
    supply: FeederConfig = Field(description="Untested components as delivered (see *feeder*).")
    feeds: Name = Field(description="Placement robot whose pretested feeder of this part number it fills.")
    test: Dist = Field(description="Test time per component, seconds (distribution).")
    miss: Probability = Field(0.0, description="Probability that a defective component passes.")
    false_reject: Probability = Field(0.0, description="Probability that a good component is rejected.")

    def takes_parts(self) -> bool:
        return False

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        return [*super().references(), (("feeds",), "feeds", self.feeds)]


@register_node_kind
class Pretest(EquipmentNode):
    """See the module docstring."""

    kind = "pretest"
    config_type = PretestConfig
    config: PretestConfig

    def __init__(self, sim: Simulation, config: PretestConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx, n_servers=1)
        self.supply = Feeder(sim, self, config.supply)
        self.target: Feeder | None = None
        self._test = config.test.sampler(sim.stream(f"{self.path}/test"))
        self._judge = sim.stream(f"{self.path}/judge")
        self.outcomes = {"passed": 0, "detected": 0, "escaped": 0, "false_reject": 0}

    def connect(self, nodes: Mapping[str, Node]) -> None:
        super().connect(nodes)
        robot = nodes[self.config.feeds]
        feeders: dict[str, Feeder] = getattr(robot, "feeders", {})
        target = feeders.get(self.config.supply.part)
        if target is None or not target.config.pretested:
            raise ModelError(f"{self.path}: {robot.path} has no pretested feeder for {self.config.supply.part!r}")
        self.target = target

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        target = self.target
        assert target is not None
        rec = self.sim.recorder
        cfg = self.config
        while True:
            if not target.has_space():
                yield from server.wait_for(target.space, lambda _: None, State.BLOCKED)
                continue
            got = self.supply.take(1)
            if not got:
                yield from server.wait_for(self.supply.available, lambda _: None, State.STARVED)
                continue
            lot, _, bad = got[0]
            yield from server.work(None, self._test())
            u = self._judge.random()
            if bad:
                outcome = "escaped" if u < cfg.miss else "detected"
            else:
                outcome = "false_reject" if u < cfg.false_reject else "passed"
            self.outcomes[outcome] += 1
            if outcome in ("passed", "escaped"):
                target.put(lot, bool(bad))
                self.n_out += 1
            else:
                rec.component(cfg.supply.part, lot, 1, bad, "scrapped", -1, self.path)

    def raw_stats(self) -> dict[str, Any]:
        row = super().raw_stats()
        for k, v in self.outcomes.items():
            row[f"pretest_{k}"] = v
        return row

    def reset(self, now: float) -> None:
        super().reset(now)
        self.outcomes = dict.fromkeys(self.outcomes, 0)

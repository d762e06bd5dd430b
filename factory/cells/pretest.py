"""Pretest stations: key components are tested one by one before a robot may use them.

The seed's Bandit line: "key components are 100% pretested along the way". A
pretest station takes components from its supplies (trays as delivered by the
supplier, one per part number, refilled like any feeder), tests each for
``test`` seconds, and puts the good ones into the *pretested* feeder of that
part number on the robot it ``feeds`` — whichever of them is lowest first. A
defective unit is found with probability ``1 - miss`` and scrapped loose
(recorded in the components table); a good unit is wrongly rejected with
probability ``false_reject``. The station is blocked while every feeder it
fills is full and starved while the supplies they need are empty.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Mapping
from typing import Any, Literal

import simpy
from pydantic import Field, field_validator

from ..config import Dist, Name, Probability, config_error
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
    supplies: list[FeederConfig] = Field(
        description="Untested components as delivered, one per part number (see *feeder*)."
    )
    feeds: Name = Field(description="Placement robot whose pretested feeders of these part numbers it fills.")
    test: Dist = Field(description="Test time per component, seconds (distribution).")
    miss: Probability = Field(0.0, description="Probability that a defective component passes.")
    false_reject: Probability = Field(0.0, description="Probability that a good component is rejected.")

    @field_validator("supplies")
    @classmethod
    def _some(cls, v: list[FeederConfig]) -> list[FeederConfig]:
        if not v:
            raise config_error("no supplies (expected at least one)")
        parts = [f.part for f in v]
        if len(set(parts)) != len(parts):
            raise config_error("two supplies of one part number (expected one each)")
        return v

    def takes_parts(self) -> bool:
        return False

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        return [*super().references(), *((("feeds",), "feeds", f.part) for f in self.supplies)]


def _ignore(_: simpy.Event) -> None:
    pass


def _const(ev: simpy.Event) -> Callable[[], simpy.Event]:
    return lambda: ev


def _fire_any(sim: Simulation, events: list[simpy.Event]) -> simpy.Event:
    out = sim.event()

    def fire(_: simpy.Event) -> None:
        if not out.triggered:
            out.succeed()

    for ev in events:
        if ev.triggered:
            fire(ev)
        else:
            ev.callbacks.append(fire)
    return out


@register_node_kind
class Pretest(EquipmentNode):
    """See the module docstring."""

    kind = "pretest"
    config_type = PretestConfig
    config: PretestConfig

    def __init__(self, sim: Simulation, config: PretestConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx, n_servers=1)
        self.feeders = {f.part: Feeder(sim, self, f) for f in config.supplies}
        self.targets: dict[str, Feeder] = {}
        self._test = config.test.sampler(sim.stream(f"{self.path}/test"))
        self._judge = sim.stream(f"{self.path}/judge")
        self.outcomes = {"passed": 0, "detected": 0, "escaped": 0, "false_reject": 0}
        #: The same counts since the start of the run (never reset: what its computer reports from).
        self.totals = dict(self.outcomes)
        #: Components taken from a supply and under test now.
        self.in_test = 0

    def connect(self, nodes: Mapping[str, Node]) -> None:
        super().connect(nodes)
        robot = nodes[self.config.feeds]
        feeders: dict[str, Feeder] = getattr(robot, "feeders", {})
        for part in self.feeders:
            target = feeders.get(part)
            if target is None or not target.config.pretested:
                raise ModelError(f"{self.path}: {robot.path} has no pretested feeder for {part!r}")
            self.targets[part] = target

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        rec = self.sim.recorder
        cfg = self.config
        while True:
            room = [p for p, t in self.targets.items() if t.has_space()]
            if not room:
                any_space = _fire_any(self.sim, [t.space() for t in self.targets.values()])
                yield from server.wait_for(_const(any_space), _ignore, State.BLOCKED)
                continue
            ready = [p for p in room if self.feeders[p].level > 0]
            if not ready:
                any_supply = _fire_any(self.sim, [self.feeders[p].available() for p in room])
                yield from server.wait_for(_const(any_supply), _ignore, State.STARVED)
                continue
            part = min(ready, key=lambda p: (self.targets[p].level, p))
            (lot, _, bad), *_ = self.feeders[part].take(1)
            self.in_test += 1
            yield from server.work(None, self._test())
            self.in_test -= 1
            u = self._judge.random()
            if bad:
                outcome = "escaped" if u < cfg.miss else "detected"
            else:
                outcome = "false_reject" if u < cfg.false_reject else "passed"
            self.outcomes[outcome] += 1
            self.totals[outcome] += 1
            if outcome in ("passed", "escaped"):
                self.targets[part].put(lot, bool(bad))
                self.n_out += 1
            else:
                rec.component(part, lot, 1, bad, "scrapped", -1, self.path)

    def feeder_rows(self) -> list[dict[str, Any]]:
        return [f.stats() for f in self.feeders.values()]

    def raw_stats(self) -> dict[str, Any]:
        row = super().raw_stats()
        for k, v in self.outcomes.items():
            row[f"pretest_{k}"] = v
        row["pretest_in_test"] = self.in_test
        return row

    def reset(self, now: float) -> None:
        super().reset(now)
        self.outcomes = dict.fromkeys(self.outcomes, 0)

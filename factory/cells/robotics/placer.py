"""Placement robots: a one-armed robot places components from its feeders onto the unit in front of it.

A unit (a pallet with a circuit board, say) comes in; the robot registers it
(``index`` seconds), then places, for each (part number, quantity) it is to
place, that many components from the feeder of that part number, one
``cycle`` each. What to place comes from its controller's :class:`Recipe`
(``items``, from the process plan and the unit's variant) or, without a
controller, from ``places``. The components are the unit's from the moment
the robot takes them (the genealogy counts them then). When all of them are in
their feeders, the robot takes them at once and the operation is one timed step
(index plus one cycle per component); otherwise it goes lot by lot, and a feeder
that runs empty starves the robot until it is refilled. Every placement is an opportunity for a defect (for DPMO):
``placement_ppm`` per million placements go wrong, and defective components
from the supplier make the unit defective too. Which lots went into which unit
is recorded in the components table (the genealogy).

With a ``robot_model`` (see :mod:`factory.cells.robotics`) the placement defects
come only from the robot's sub-simulations: a component whose placement error
(from the as-built kinematics) exceeds the tolerance, whose insertion fails, or
that is dropped more often than ``retries`` allows or crushed, is a defective
placement; re-picks add their grip time. ``placement_ppm`` may then not be given.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING, Any, Literal

import simpy
from pydantic import Field, model_validator

from ...config import Config, Dist, Name, PartsPerMillion, Units, config_error
from ...sim.distributions import Fixed
from ...sim.simulation import Simulation
from ...sim.states import State
from ..core.control import begin_operation
from ..core.motion import MotionConfig, controlled_motion, motion_controller_of
from ..core.node import BuildContext, EquipmentConfig, EquipmentNode, register_node_kind
from ..core.queues import ModelError, Queue
from ..core.server import Server
from ..feeding.components import Feeder, FeederConfig
from .robot_model import RobotModelConfig, check_robot_model

if TYPE_CHECKING:
    from .subsim import RobotSubsim

__all__ = ["PlaceConfig", "Placer", "PlacerConfig"]


class PlaceConfig(Config):
    """A placement without a controller: ``{ part = "R-10K", qty = 4 }``."""

    doc_title = "place"

    part: Name = Field(description="Part number.")
    qty: Units = Field(1, description="Units placed per operation.")


class PlacerConfig(EquipmentConfig, MotionConfig):
    """A placement robot (`kind = "placer"`)."""

    doc_title = "placer"

    kind: Literal["placer"] = "placer"
    feeders: list[FeederConfig] = Field(description="Its component feeders (see *feeder*), one per part number.")
    cycle: Dist = Field(description="Time to pick and place one component, seconds (distribution).")
    index: Dist = Field(
        default_factory=lambda: Fixed(0.0), description="Time to register the unit before placing, seconds."
    )
    places: list[PlaceConfig] = Field(default_factory=list, description="What it places without a controller.")
    placement_ppm: PartsPerMillion = Field(0.0, description="Placements per million that go wrong.")
    robot_model: RobotModelConfig | None = Field(
        None,
        description="Kinematic and gripping sub-simulation of the robot (see *robot model*); the placement "
        "defects then come from it alone.",
    )

    @model_validator(mode="after")
    def _feeders(self) -> PlacerConfig:
        seen: set[str] = set()
        for i, f in enumerate(self.feeders):
            if f.part in seen:
                raise config_error(
                    f"two feeders for part {f.part!r} (expected one per part number)", sub=f"feeders.{i}"
                )
            seen.add(f.part)
        for i, p in enumerate(self.places):
            if p.part not in seen:
                raise config_error(f"no feeder for part {p.part!r} (expected one in feeders)", sub=f"places.{i}.part")
        if self.robot_model is not None and self.placement_ppm > 0:
            raise config_error(
                "placement_ppm cannot be given with robot_model (placement defects come from its sub-simulation)",
                sub="placement_ppm",
            )
        check_robot_model(self)
        return self


@register_node_kind
class Placer(EquipmentNode):
    """See the module docstring."""

    kind = "placer"
    config_type = PlacerConfig
    config: PlacerConfig

    def __init__(self, sim: Simulation, config: PlacerConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        self.queue = Queue(sim, self.path, config.queue_capacity)
        self.inlet = self.queue
        self.feeders = {f.part: Feeder(sim, self, f) for f in config.feeders}
        self._cycle = config.cycle.sampler(sim.stream(f"{self.path}/cycle"))
        self._index = config.index.sampler(sim.stream(f"{self.path}/index"))
        self._quality_rng = sim.stream(f"{self.path}/placement")
        self._p_place = config.placement_ppm / 1e6
        self._default = tuple((p.part, p.qty) for p in config.places)
        self.n_placed = 0
        #: One robot sub-simulation per server when the station has a ``robot_model``.
        from .embed import make_robot_subsims  # here: the schema and a line without robots need no kinematics

        self.robot_subsims: list[RobotSubsim] = make_robot_subsims(self, config.robot_model)
        #: The motion controller of ``config.controller`` (None: the robot's own).
        self.motion = motion_controller_of(self, config.controller, ctx.extras)
        self._recovery = config.safe_stop_recovery
        #: Per server: (part number, lot, units, defective) placed in its last operation.
        self.last_consumed = {s.index: [] for s in self.servers}

    def feeder(self, part_number: str) -> Feeder:
        """The feeder of ``part_number``."""
        try:
            return self.feeders[part_number]
        except KeyError:
            raise ModelError(
                f"{self.path}: no feeder for part {part_number!r} (feeders: {', '.join(self.feeders)})"
            ) from None

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        log = self.sim.recorder.log
        rec = self.sim.recorder
        sub = self.robot_subsims[server.index] if self.robot_subsims else None
        while True:
            if sub is not None and sub.pending:
                yield from sub.prepare(server)
            part = yield from server.acquire(self.queue)
            server.part = part
            recipe = yield from begin_operation(self, server, part)
            items = recipe.items if recipe is not None and recipe.items else self._default
            log("start", server.path, part.id, "")
            consumed = self.last_consumed[server.index] = []
            feeders = [(self.feeder(pn), pn, qty) for pn, qty in items]
            if all(f.level >= qty for f, _, qty in feeders):
                # every component is there: take them all, then one operation (register
                # the unit, place them one by one), one kernel event instead of one per lot
                duration = self._index()
                n = 0
                for feeder, pn, qty in feeders:
                    for lot, k, bad in feeder.take(qty):
                        rec.component(pn, lot, k, bad, "placed", part.id, self.path)
                        consumed.append((pn, lot, k, bad))
                        part.add_defects(bad)
                    duration += sum(self._cycle() for _ in range(qty))
                    n += qty
                bad_robot = 0
                if sub is not None:
                    bad_robot, extra = sub.place(n)
                    duration += extra
                if self.motion is not None:  # one control computation per operation (its motion)
                    wrong = yield from controlled_motion(server, self.motion, self._recovery)
                    bad_robot += wrong
                ok = yield from server.work(part, duration)
                if bad_robot:
                    part.add_defects(bad_robot)
                if self._p_place > 0:
                    part.add_defects(int(self._quality_rng.binomial(n, self._p_place)))
                part.opportunities += n
                self.n_placed += n
                items = ()
            else:
                ok = yield from server.work(part, self._index())
            for pn, qty in items if ok else ():
                feeder = self.feeder(pn)
                left = qty
                while left and ok:
                    got = feeder.take(left)
                    if not got:
                        yield from server.wait_for(feeder.available, lambda _: None, State.STARVED)
                        continue
                    k = sum(n for _, n, _ in got)
                    # what the robot took is the unit's from now on (the genealogy counts it)
                    for lot, n, bad in got:
                        rec.component(pn, lot, n, bad, "placed", part.id, self.path)
                        consumed.append((pn, lot, n, bad))
                        part.add_defects(bad)
                    duration = sum(self._cycle() for _ in range(k))
                    bad_robot = 0
                    if sub is not None:
                        bad_robot, extra = sub.place(k)
                        duration += extra
                    ok = yield from server.work(part, duration)
                    bad_place = int(self._quality_rng.binomial(k, self._p_place)) if self._p_place > 0 else bad_robot
                    part.add_defects(bad_place)
                    part.opportunities += k
                    self.n_placed += k
                    left -= k
            if self.controller is not None:
                self.controller.completed(self, server, part, ok)
            if ok:
                assert self.router is not None
                yield from server.deliver(part, self.router(part))
                self.n_out += 1
            server.part = None

    def raw_stats(self) -> dict[str, Any]:
        row = super().raw_stats()
        row["placed"] = self.n_placed
        row["refills"] = sum(f.n_refills for f in self.feeders.values())
        if self.robot_subsims:
            from .embed import robot_stats

            row.update(robot_stats(self.robot_subsims))
        return row

    def reset(self, now: float) -> None:
        super().reset(now)
        self.n_placed = 0
        for sub in self.robot_subsims:
            sub.reset(now)

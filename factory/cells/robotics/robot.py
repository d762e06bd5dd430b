"""Robot stations: pick-and-place with a per-part cycle time and gripper faults.

A robot works through its ``picks`` (the assembly sequence) in order: for each
it takes a part of the given type from the named node (a magazine, a bowl
feeder's track, a pick-from buffer) or from its own input, and spends one
``cycle`` placing it (starved while the part is not there). The first part
picked is the base that carries the assembly; the others are consumed into it
once placed. After the picks an optional ``process`` time follows (fastening,
pressing). Without ``picks`` the robot takes any part from its input and
places it (a feeding or transfer robot).

Gripper faults: with probability ``gripper.misgrip`` a pick fails and costs
another cycle; with probability ``gripper.drop`` the part is dropped (scrapped)
and another one of its type is picked. Breakdowns of the arm or gripper are
failure modes like any other station's.

With a ``robot_model`` (see :mod:`factory.cells.robotics`) every pick runs the
robot's sub-simulations instead: grip physics (a drop is re-picked up to
``retries`` times, each re-pick costing its grip time on top of the cycle, then
the part is scrapped as ``dropped``; a crushed part is scrapped as ``crushed``),
the placement error of its as-built kinematics and, optionally, the insertion;
a placement beyond tolerance or a failed insertion makes the unit defective
(one defect opportunity per placement). ``gripper`` faults may then not be given.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping
from typing import TYPE_CHECKING, Any, Literal

import simpy
from pydantic import Field, model_validator

from ...config import Config, Dist, Name, Probability, Units, config_error
from ...sim.part import Part
from ...sim.simulation import Simulation
from ..core.control import begin_operation
from ..core.motion import MotionConfig, controlled_motion, motion_controller_of
from ..core.node import BuildContext, EquipmentConfig, EquipmentNode, Node, register_node_kind
from ..core.queues import ModelError, Queue, TypedQueue
from ..core.server import Server
from ..stations.assembly import consume_into
from .robot_model import RobotModelConfig, check_robot_model

if TYPE_CHECKING:
    from .subsim import RobotSubsim

__all__ = ["GripperConfig", "PickConfig", "Robot", "RobotConfig"]


class PickConfig(Config):
    """One step of a robot's assembly sequence: ``{ part = "screw", qty = 4, from = "bowl" }``."""

    doc_title = "pick"

    part: Name = Field(description="Part type to pick.")
    qty: Units = Field(1, description="How many, one cycle each.")
    from_: Name | None = Field(
        None,
        alias="from",
        description="Node to pick from (magazine, feeder, buffer); default: own input.",
    )


class GripperConfig(Config):
    """Gripper faults of a robot (``gripper = { misgrip = 0.01, drop = 0.001 }``)."""

    doc_title = "gripper"

    misgrip: Probability = Field(0.0, description="Probability that a pick fails and is retried (one more cycle).")
    drop: Probability = Field(0.0, description="Probability that a picked part is dropped and scrapped.")


class RobotConfig(EquipmentConfig, MotionConfig):
    """A pick-and-place robot (`kind = "robot"`)."""

    doc_title = "robot"

    kind: Literal["robot"] = "robot"
    cycle: Dist = Field(description="Time per pick-and-place, seconds (distribution).")
    picks: list[PickConfig] = Field(default_factory=list, description="Assembly sequence (see *pick*).")
    process: Dist | None = Field(None, description="Extra work per unit after the picks, seconds.")
    output: Name | None = Field(None, description="Type of the finished unit (default: the base part's type).")
    gripper: GripperConfig = Field(default_factory=GripperConfig, description="Gripper faults (see *gripper*).")
    robot_model: RobotModelConfig | None = Field(
        None,
        description="Kinematic and gripping sub-simulation of the robot (see *robot model*); "
        "drops, crushes and placement defects then come from it.",
    )

    @model_validator(mode="after")
    def _robot_model(self) -> RobotConfig:
        if self.robot_model is not None and (self.gripper.misgrip > 0 or self.gripper.drop > 0):
            raise config_error(
                "gripper faults cannot be given with robot_model (drops come from its grip physics)", sub="gripper"
            )
        check_robot_model(self)
        return self

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        refs = super().references()
        refs += [(("picks", i, "from"), "pick", p.from_) for i, p in enumerate(self.picks) if p.from_ is not None]
        return refs

    def takes_parts(self) -> bool:
        return not self.picks or any(p.from_ is None for p in self.picks)

    def accepted_types(self) -> set[str] | None:
        return {p.part for p in self.picks if p.from_ is None} if self.picks else None

    def output_types(self, arriving: set[str]) -> set[str]:
        if self.output is not None:
            return {self.output}
        return {self.picks[0].part} if self.picks else set(arriving)


@register_node_kind
class Robot(EquipmentNode):
    """See the module docstring."""

    kind = "robot"
    config_type = RobotConfig
    config: RobotConfig

    def __init__(self, sim: Simulation, config: RobotConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        own = [p.part for p in config.picks if p.from_ is None]
        self.own: Queue | TypedQueue
        if config.picks:
            self.own = TypedQueue(sim, self.path, dict.fromkeys(own), config.queue_capacity)
        else:
            self.own = Queue(sim, self.path, config.queue_capacity)
        self.inlet = self.own if (own or not config.picks) else None
        self._cycle = config.cycle.sampler(sim.stream(f"{self.path}/cycle"))
        self._process = config.process.sampler(sim.stream(f"{self.path}/process")) if config.process else None
        self._gripper = sim.stream(f"{self.path}/gripper")
        self._steps: list[tuple[Queue, str | None]] = []
        self.n_dropped = 0
        self.n_misgrips = 0
        #: One robot sub-simulation per server when the station has a ``robot_model``.
        from .embed import make_robot_subsims  # here: the schema and a line without robots need no kinematics

        self.robot_subsims: list[RobotSubsim] = make_robot_subsims(self, config.robot_model)
        #: The motion controller of ``config.controller`` (None: the robot's own).
        self.motion = motion_controller_of(self, config.controller, ctx.extras)
        self._recovery = config.safe_stop_recovery

    def connect(self, nodes: Mapping[str, Node]) -> None:
        super().connect(nodes)
        steps: list[tuple[Queue, str | None]] = []
        for pick in self.config.picks:
            if pick.from_ is None:
                assert isinstance(self.own, TypedQueue)
                q: Queue = self.own.lane(pick.part)
            else:
                src = nodes[pick.from_]
                store = src.pick_queue
                if isinstance(store, TypedQueue):
                    store = store.lane(pick.part)
                if not isinstance(store, Queue):
                    raise ModelError(f"{self.path}: cannot pick from {src.path} (not a buffer, magazine or feeder)")
                q = store
            steps.extend([(q, pick.part)] * pick.qty)
        if not steps:
            assert isinstance(self.own, Queue)
            steps = [(self.own, None)]
        self._steps = steps

    def _grip(self) -> str:
        g = self.config.gripper
        if g.misgrip == 0 and g.drop == 0:
            return "ok"
        u = self._gripper.random()
        if u < g.misgrip:
            return "misgrip"
        if u < g.misgrip + g.drop:
            return "drop"
        return "ok"

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        log = self.sim.recorder.log
        cycle = self._cycle
        output = self.config.output
        sub = self.robot_subsims[server.index] if self.robot_subsims else None
        while True:
            if sub is not None and sub.pending:
                yield from sub.prepare(server)
            base: Part | None = None
            i = 0
            while i < len(self._steps):
                queue, ptype = self._steps[i]
                part = yield from server.acquire(queue, ptype)
                if base is None:
                    server.part = part
                    if self.controller is not None:
                        yield from begin_operation(self, server, part)
                    log("start", server.path, part.id, "")
                wrong = False
                if self.motion is not None:  # one control computation per pick-and-place motion
                    wrong = yield from controlled_motion(server, self.motion, self._recovery)
                if sub is not None:
                    res = sub.operate()
                    ok = yield from server.work(part, cycle() + res.extra_s)
                    if ok and res.grip != "held":
                        self.n_dropped += res.grip == "dropped"
                        self.scrap(part, res.grip)
                        ok = False
                    elif ok:
                        unit = part if base is None else base
                        unit.opportunities += 1
                        if res.defect or wrong:
                            unit.add_defects(1)
                    outcome = "ok"
                else:
                    while True:
                        outcome = self._grip()
                        ok = yield from server.work(part, cycle())
                        if not ok or outcome != "misgrip":
                            break
                        self.n_misgrips += 1
                    if ok and wrong and outcome != "drop":  # moved on an undetected wrong result
                        unit = part if base is None else base
                        unit.add_defects(1)
                if ok and outcome == "drop":
                    self.n_dropped += 1
                    self.scrap(part, "dropped")
                    ok = False
                if not ok:
                    if base is None:  # the base is gone: start the unit over
                        if self.controller is not None:
                            self.controller.completed(self, server, part, False)
                        server.part = None
                        i = 0
                    continue  # pick another part of this type
                if base is None:
                    base = part
                else:
                    consume_into(self, base, part)
                i += 1
            assert base is not None
            if self._process is not None:
                ok = yield from server.work(base, self._process())
                if not ok:
                    if self.controller is not None:
                        self.controller.completed(self, server, base, False)
                    server.part = None
                    continue
            if self.controller is not None:
                self.controller.completed(self, server, base, True)
            if output is not None:
                base.type = output
            self.apply_quality(base)
            assert self.router is not None
            yield from server.deliver(base, self.router(base))
            self.n_out += 1
            server.part = None

    def raw_stats(self) -> dict[str, Any]:
        row = super().raw_stats()
        if self.robot_subsims:
            from .embed import robot_stats

            row.update(robot_stats(self.robot_subsims))
        return row

    def reset(self, now: float) -> None:
        super().reset(now)
        for sub in self.robot_subsims:
            sub.reset(now)

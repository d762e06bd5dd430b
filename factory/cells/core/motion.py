"""The motion-controller protocol: a robot asks its control computer for each motion.

A robot station whose ``controller`` is not ``"local"`` asks the motion
controller of that name (``scenario.build`` plugs one in, e.g. the URPP of
:mod:`factory.urpp`) for one control computation per motion — a pick-and-place
robot per pick, a placement robot per operation on a unit — and waits for the
answer (:class:`MotionResult`):

* ``ok`` — the computation came in time with an agreed result: the robot moves;
  if the result was ``wrong`` (the voters agreed on a wrong value, undetected) the
  motion causes a placement defect;
* not ``ok`` (a missed deadline, no majority) — the robot **stops safely**: its
  servers are down (a failure with mode ``motion:<outcome>``, down-in-repair) for
  the station's ``safe_stop_recovery`` time, then the motion is asked for again.

The cells room only defines the protocol; it never imports the computer.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import simpy
from pydantic import Field

from ...config import Config, Dist, Name
from ...sim.distributions import Fixed
from .downtime import breakdown

if TYPE_CHECKING:
    from ...sim.distributions import Distribution
    from .node import Node
    from .server import Server

__all__ = ["MotionConfig", "MotionController", "MotionResult", "controlled_motion", "motion_controller_of"]


class MotionConfig(Config):
    """The keys of a robot station about its motion controller (mixed into its config)."""

    controller: Name = Field(
        "local",
        description="Who computes each motion: `local` (the robot's own controller), or `urpp` "
        "(the scenario's `[urpp]` computer: a late or split vote stops the robot safely).",
    )
    safe_stop_recovery: Dist = Field(
        default_factory=lambda: Fixed(60.0),
        description="Time to bring the robot back after a safe stop (a refused motion), seconds.",
    )


class MotionResult(NamedTuple):
    """The answer to one motion: ``ok`` to move, the controller's ``outcome`` (``agreed-correct``,
    ``agreed-wrong``, ``no-majority``, ``deadline-miss``), its ``latency_s`` and whether the
    result it gave was ``wrong``."""

    ok: bool
    outcome: str
    latency_s: float
    wrong: bool


class MotionController(Protocol):
    """What a robot station asks for each motion."""

    def motion(self, station: str, server: int) -> simpy.Event:
        """An event that fires with the :class:`MotionResult` of one control computation."""
        ...

    def alarms(self) -> list[tuple[str, str]]:
        """What the controller reports to the cell through its local I/O: (code, path) pairs."""
        ...


def motion_controller_of(node: Node, name: str, extras: dict[str, Any]) -> MotionController | None:
    """The motion controller ``name`` of the model (None for ``"local"``).

    Raises:
        ValueError: no controller of that name was plugged in.
    """
    if name == "local":
        return None
    found = extras.get("motion_controllers", {}).get(name)
    if found is None:
        raise ValueError(f"{node.path}: controller {name!r} is not part of this model (add its table)")
    return found


def controlled_motion(
    server: Server, controller: MotionController, recovery: Distribution | float, rng_mode: str = "motion"
) -> Generator[simpy.Event, Any, bool]:
    """Ask ``controller`` for one motion of ``server``'s robot until it may move; return whether
    the result it moved on was wrong. A refused motion stops the robot safely for ``recovery``
    seconds first (through the failure mechanism: the state is down-in-repair)."""
    node = server.node
    while True:
        result: MotionResult = yield controller.motion(node.path, server.index)
        if result.ok:
            return result.wrong
        node.sim.recorder.log("safe-stop", server.path, -1, result.outcome)
        yield breakdown(server, recovery, mode=f"{rng_mode}:{result.outcome}")

"""How a controller commands its devices: the cell's local I/O.

A station (a *device*) may have a :class:`DeviceController` — its cell
controller or host computer, plugged in by ``scenario.build``. Before a server
works on a part it asks the controller for a :class:`Recipe`: the program to
run and how long loading it takes. The controller answers at once, or with an
event that fires when it is ready (it may first need instructions over the bus,
or a program from the machine files). Meanwhile the server is *starved* (it has
no instructions); loading the program is *setup*. After the operation the
device reports it (``completed``); inspection stations report their outcome
(``inspected``); a device that scraps a part says so (``scrapped``); a feeder
running low asks for material (``request_material``). A station without a
controller works on its own.

What a controller may read of a device is :class:`ControlledDevice` (every
equipment node is one): its servers and their states, the component feeders it
draws from, what its last operation consumed, and its motion controller.

``cells`` defines this protocol and knows nothing of the bus: ``cim``
implements it.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, cast

import simpy

from ...sim.part import Part
from ...sim.states import State

if TYPE_CHECKING:
    from ..feeding.components import Feeder
    from .motion import MotionController
    from .server import Server

__all__ = ["Consumption", "ControlledDevice", "DeviceController", "Recipe", "begin_operation"]

#: What an operation consumed of one lot: (part number, lot, units, defective units).
Consumption = tuple[str, str, int, int]


class ControlledDevice(Protocol):
    """What a controller reads of a device it commands, through the cell's local I/O.

    Every :class:`~factory.cells.core.node.EquipmentNode` is one; the defaults (no
    feeders, nothing consumed, no motion controller) hold for devices without them.

    Attributes:
        name: the device's name; ``path``: ``cells/<name>``.
        servers: its servers (their states, failures and stops).
        controller: the controller that commands it, if any.
        feeders: the component feeders it draws from, by part number (placement
            robots, pretest stations, the AS/RS's pallet bases).
        last_consumed: per server index, what its last operation consumed.
        motion: the control computer that computes its robot's motions (None: the
            robot's own controller, or not a robot).
    """

    name: str
    path: str
    servers: list[Server]
    controller: DeviceController | None
    feeders: dict[str, Feeder]
    last_consumed: dict[int, list[Consumption]]
    motion: MotionController | None


@dataclass(frozen=True)
class Recipe:
    """What a device runs for one operation.

    Attributes:
        program: the program id.
        changeover_s: time to load it before the operation, seconds (0: already loaded).
        items: (part number, quantity) a placement device places in this operation;
            empty for devices that do not place parts (or use their own list).
        tag: what the operation is for (a work order id), for the records.
    """

    program: str = ""
    changeover_s: float = 0.0
    items: tuple[tuple[str, int], ...] = ()
    tag: str = ""


class DeviceController:
    """The controller side of the local I/O. The defaults let devices work on their own."""

    def authorize(self, device: ControlledDevice, server: Server, part: Part) -> Recipe | simpy.Event:
        """The recipe for ``part`` on ``server``, or an event that fires with it."""
        return Recipe()

    def completed(self, device: ControlledDevice, server: Server, part: Part, ok: bool) -> None:
        """``server`` finished (``ok``) or lost (scrapped) its operation on ``part``."""

    def inspected(self, device: ControlledDevice, part: Part, outcome: str) -> None:
        """An inspection station judged ``part``: ``passed``, ``unrecognised``, ``detected``, ..."""

    def scrapped(self, device: ControlledDevice, part: Part, reason: str) -> None:
        """``device`` scrapped ``part`` (``reason``: ``not repairable``, ``failure:...``, ...)."""

    def request_material(self, device: ControlledDevice, feeder: Feeder) -> simpy.Event | None:
        """A feeder of ``device`` ran low: an event that fires when the refill is in, or
        ``None`` to let the feeder refill itself (after its ``refill`` time)."""
        return None


def begin_operation(device: ControlledDevice, server: Server, part: Part) -> Generator[simpy.Event, Any, Recipe | None]:
    """Ask ``device``'s controller for the recipe, wait for it, load the program.

    Returns ``None`` for a device without a controller.
    """
    ctl = device.controller
    if ctl is None:
        return None
    answer = ctl.authorize(device, server, part)
    if isinstance(answer, simpy.Event):
        ev = answer
        got = yield from server.wait_for(lambda: ev, lambda _: None, State.STARVED)
        recipe = cast(Recipe, got.value)
    else:
        recipe = answer
    if recipe.changeover_s > 0:
        yield from server.work(part, recipe.changeover_s, State.SETUP)
    return recipe

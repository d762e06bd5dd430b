"""The fieldbus between a cell controller and its devices, when its I/O takes time.

With ``io_latency = 0`` (the default) a cell controller's local I/O is
instantaneous: a device asks for its recipe and may start in the same instant
(:class:`~factory.cim.io.DeviceIo`). With ``io_latency = L > 0`` every crossing
between the controller and its devices is a fieldbus message that arrives ``L``
seconds after it is sent:

* a device asking for a recipe waits (starved) for the answer: ``L`` to reach the
  controller, ``L`` back once the controller has it (``2 L`` at least);
* a unit completed or scrapped, a feeder running low: the controller hears of it
  ``L`` later (a refill it gets fires at the feeder ``L`` after);
* stopping the devices (a crash), letting them go (a restart), releasing an AS/RS
  pallet: the devices act ``L`` after the controller does;
* reading the devices' status (the periodic status report) is a poll and its
  answer: the report goes out ``2 L`` after its timer, with the status the
  devices had ``L`` after it.

Every fieldbus message is admitted at its arrival instant with the bus's
deliveries (after every other event of that instant, in (source, sequence)
order: :meth:`~factory.network.bus.Bus.post`), the sources being
``io/<controller path>/up`` (devices to controller) and ``.../down``. So the
order of what happens never depends on where the controller runs: this is what
lets a controller run in another process in windows of ``L``
(:mod:`factory.cim.remote`). The messages are plain JSON data
(:data:`IoMessage`).

>>> from factory.cim.fieldbus import UP, DOWN
>>> UP, DOWN
('up', 'down')
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from typing import TYPE_CHECKING, Any

import simpy

from ..cells.core.control import ControlledDevice, DeviceController, Recipe
from ..network.bus import Bus
from ..sim.simulation import Simulation
from .io import DeviceIo, DeviceStatus

if TYPE_CHECKING:
    from ..cells.core.server import Server
    from ..cells.feeding.components import Feeder
    from ..sim.part import Part

__all__ = [
    "DOWN",
    "UP",
    "DeviceSide",
    "Fieldbus",
    "FieldbusIo",
    "IoMessage",
    "fieldbus_of",
    "recipe_data",
    "recipe_of",
]

#: A fieldbus message: a JSON object with an ``op``.
IoMessage = dict[str, Any]
#: The direction of devices to their controller, and back.
UP, DOWN = "up", "down"


def recipe_data(recipe: Recipe) -> dict[str, Any]:
    """A :class:`Recipe` as JSON data."""
    return {
        "program": recipe.program,
        "changeover_s": recipe.changeover_s,
        "items": [list(i) for i in recipe.items],
        "tag": recipe.tag,
    }


def recipe_of(data: dict[str, Any]) -> Recipe:
    """The :class:`Recipe` of :func:`recipe_data`."""
    items = tuple((str(p), int(q)) for p, q in data["items"])
    return Recipe(str(data["program"]), float(data["changeover_s"]), items, str(data["tag"]))


class Fieldbus:
    """The fieldbus of the controller at ``path``: carries :data:`IoMessage` both ways.

    Args:
        sim: the simulation.
        bus: the message bus (its admission step admits the fieldbus messages).
        path: the controller's path (``cim/<name>``).
        devices: the devices it controls (in ``controls`` order).
        latency_s: time from sending to arrival, seconds (> 0).
        controller: ``controller(source, seq, message)`` takes the messages that reach the
            controller (set later with :attr:`controller` when the controller is built after).

    Attributes:
        devices_side: the :class:`DeviceSide`: the devices' controller.
        announce: called ``announce(arrival_s, source, seq, message)`` when a message to the
            controller is sent (a controller in another process learns of it ahead).
    """

    def __init__(
        self,
        sim: Simulation,
        bus: Bus,
        path: str,
        devices: Sequence[ControlledDevice],
        latency_s: float,
        controller: Callable[[str, int, IoMessage], None] | None = None,
    ) -> None:
        if not latency_s > 0:
            raise ValueError(f"{path}: a fieldbus needs a latency > 0 s, got {latency_s!r}")
        self.sim = sim
        self.bus = bus
        self.path = path
        self.latency_s = float(latency_s)
        self.controller = controller
        self.announce: Callable[[float, str, int, IoMessage], None] | None = None
        self._source = {UP: f"io/{path}/{UP}", DOWN: f"io/{path}/{DOWN}"}
        self._seq = {UP: 0, DOWN: 0}
        self.devices_side = DeviceSide(self, devices)
        self.n_messages = 0

    def send(self, direction: str, message: IoMessage) -> None:
        """Send ``message`` ``UP`` (to the controller) or ``DOWN`` (to the devices)."""
        source = self._source[direction]
        seq = self._seq[direction]
        self._seq[direction] = seq + 1
        self.n_messages += 1
        if direction == UP:
            if self.announce is not None:
                self.announce(self.sim.now + self.latency_s, source, seq, message)

            def arrived_up(_: simpy.Event) -> None:
                self.bus.post(source, seq, lambda: self._up(source, seq, message), sole=True)

            self.sim.timeout(self.latency_s).callbacks.append(arrived_up)
        else:

            def arrived_down(_: simpy.Event) -> None:
                self.bus.post(source, seq, lambda: self.devices_side.receive(message), sole=True)

            self.sim.timeout(self.latency_s).callbacks.append(arrived_down)

    def _up(self, source: str, seq: int, message: IoMessage) -> None:
        if self.controller is None:
            raise RuntimeError(f"{self.path}: the fieldbus has no controller")
        self.controller(source, seq, message)


def fieldbus_of(
    sim: Simulation,
    bus: Bus,
    path: str,
    devices: Sequence[ControlledDevice],
    latency_s: float,
    controller: Callable[[str, int, IoMessage], None] | None = None,
) -> Fieldbus:
    """The fieldbus of the controller at ``path``; its devices' side becomes their controller."""
    fieldbus = Fieldbus(sim, bus, path, devices, latency_s, controller)
    for device in devices:
        device.controller = fieldbus.devices_side
    return fieldbus


class DeviceSide(DeviceController):
    """The devices' end of a :class:`Fieldbus`: what they ask goes up, what comes down is done."""

    def __init__(self, fieldbus: Fieldbus, devices: Sequence[ControlledDevice]) -> None:
        self.fieldbus = fieldbus
        self.sim = fieldbus.sim
        #: The devices' I/O, done here when the controller's commands arrive.
        self.io = DeviceIo(devices)
        self._waiting: dict[int, simpy.Event] = {}
        self._ref = 0

    def _ask(self, message: IoMessage) -> simpy.Event:
        ev = self.sim.event()
        ref = self._ref
        self._ref += 1
        self._waiting[ref] = ev
        message["ref"] = ref
        self.fieldbus.send(UP, message)
        return ev

    def authorize(self, device: ControlledDevice, server: Server, part: Part) -> simpy.Event:
        wo = part.attrs.get("work_order") if part.attrs else None
        return self._ask(
            {"op": "authorize", "device": device.name, "server": server.index, "wo": None if wo is None else str(wo)}
        )

    def completed(self, device: ControlledDevice, server: Server, part: Part, ok: bool) -> None:
        wo = part.attrs.get("work_order") if part.attrs else None
        if wo is None:
            return
        used = [list(c) for c in device.last_consumed.get(server.index, ())]  # placement robots, the AS/RS
        self.fieldbus.send(UP, {"op": "completed", "device": device.name, "wo": str(wo), "ok": ok, "consumed": used})

    def scrapped(self, device: ControlledDevice, part: Part, reason: str) -> None:
        wo = part.attrs.get("work_order") if part.attrs else None
        if wo is not None:
            self.fieldbus.send(UP, {"op": "scrapped", "device": device.name, "wo": str(wo), "reason": reason})

    def request_material(self, device: ControlledDevice, feeder: Feeder) -> simpy.Event:
        return self._ask({"op": "material", "device": device.name, "feeder": feeder.path})

    def receive(self, message: IoMessage) -> None:
        """A message from the controller arrived: do what it says."""
        op = message["op"]
        if op == "recipe":
            data = message.get("recipe")
            self._waiting.pop(int(message["ref"])).succeed(Recipe() if data is None else recipe_of(data))
        elif op == "refilled":
            self._waiting.pop(int(message["ref"])).succeed()
        elif op == "read":
            counts, alarms = self.io.status()
            status = {"op": "status", "ref": message["ref"], "counts": list(counts.items()), "alarms": sorted(alarms)}
            self.fieldbus.send(UP, status)
        elif op == "stop":
            self.io.stop(str(message["mode"]))
        elif op == "resume":
            self.io.resume(str(message["mode"]))
        elif op == "release":
            self.io.release(dict(message["attrs"]))
        else:
            raise ValueError(f"{self.fieldbus.path}: unknown fieldbus message {op!r}")


class FieldbusIo(DeviceIo):
    """The controller's end of a fieldbus: its local I/O (see :class:`~factory.cim.io.DeviceIo`)
    as messages, and what the devices say handed to the controller.

    Args:
        controller: the cell controller (it answers with ``authorize_order``,
            ``completed_order``, ``scrapped_order``, ``request_material``).
        devices: its devices (the objects of the process it runs in).
        down: ``down(message)`` sends a message to the devices (a :class:`Fieldbus`'s
            ``send(DOWN, ...)``, or an effect in an agent process).
    """

    def __init__(self, controller: Any, devices: Sequence[ControlledDevice], down: Callable[[IoMessage], None]) -> None:
        super().__init__(devices)
        self.controller = controller
        self.down = down
        self.sim: Simulation = controller.sim
        self._reads: dict[int, simpy.Event] = {}
        self._ref = 0
        self._by_name = {d.name: d for d in devices}

    # -- the controller's commands -----------------------------------------------
    def status(self) -> DeviceStatus:
        raise RuntimeError("the status of devices behind a fieldbus takes time: use read()")

    def read(self) -> Generator[simpy.Event, Any, DeviceStatus]:
        """Poll the devices' status: the answer arrives two latencies later."""
        ev = self.sim.event()
        ref = self._ref
        self._ref += 1
        self._reads[ref] = ev
        self.down({"op": "read", "ref": ref})
        counts, alarms = yield ev
        return counts, alarms

    def stop(self, mode: str) -> None:
        self.down({"op": "stop", "mode": mode})

    def resume(self, mode: str) -> None:
        self.down({"op": "resume", "mode": mode})

    def release(self, attrs: dict[str, Any]) -> None:
        self.down({"op": "release", "attrs": attrs})

    # -- what the devices say --------------------------------------------------------
    def receive(self, message: IoMessage) -> None:
        """A message from the devices arrived: hand it to the controller, answer if asked."""
        op = message["op"]
        ctl = self.controller
        if op == "status":
            counts = {str(k): int(v) for k, v in message["counts"]}
            alarms = {(str(c), str(p)) for c, p in message["alarms"]}
            self._reads.pop(int(message["ref"])).succeed((counts, alarms))
            return
        device = self._by_name[str(message["device"])]
        if op == "authorize":
            answer = ctl.authorize_order(device, device.servers[int(message["server"])], message["wo"])
            self._reply(message["ref"], answer, lambda value: {"recipe": None if value is None else recipe_data(value)})
        elif op == "completed":
            used = [(str(p), str(lot), int(n), int(bad)) for p, lot, n, bad in message["consumed"]]
            ctl.completed_order(device, str(message["wo"]), bool(message["ok"]), used)
        elif op == "scrapped":
            ctl.scrapped_order(device, str(message["wo"]), str(message["reason"]))
        elif op == "material":
            feeder = next(f for f in device.feeders.values() if f.path == message["feeder"])
            self._reply(message["ref"], ctl.request_material(device, feeder), lambda _: {}, op="refilled")
        else:
            raise ValueError(f"{ctl.path}: unknown fieldbus message {op!r}")

    def _reply(self, ref: int, answer: Any, body: Callable[[Any], dict[str, Any]], op: str = "recipe") -> None:
        """Send the answer to request ``ref`` down now, or when ``answer`` (an event) fires."""
        if isinstance(answer, simpy.Event):

            def fired(ev: simpy.Event) -> None:
                self.down({"op": op, "ref": ref, **body(ev.value)})

            answer.callbacks.append(fired)
        else:
            self.down({"op": op, "ref": ref, **body(answer)})

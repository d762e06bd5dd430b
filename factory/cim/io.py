"""The cell's local I/O as its computer sees it: read the devices, stop them, start them.

A computer reaches the devices it ``controls`` only through its :class:`DeviceIo`:
it reads their status (the state of every server, jammed feeders, what a motion
controller reports), stops them when it crashes and lets them go when it is
back, and tells an AS/RS to release a pallet. :class:`DeviceIo` does this on the
device objects of the same simulation; a computer run by an agent in another
process (:mod:`factory.cim.agent`) gets an I/O that asks the simulation kernel
to do it (:class:`factory.cim.agent.RemoteIo`), at the same simulated instant.
"""

from __future__ import annotations

from collections.abc import Generator, Sequence
from typing import Any

import simpy

from ..cells.core.control import ControlledDevice
from ..cells.core.server import Stop
from ..cells.special.asrs import Asrs

__all__ = ["DeviceIo", "DeviceStatus"]

#: What a status read returns: (servers per state label, in device and server order;
#: alarms ``(code, path)`` that hold now: ``device-down``, ``feeder-jam``, a motion
#: controller's own).
DeviceStatus = tuple[dict[str, int], set[tuple[str, str]]]


class DeviceIo:
    """The local I/O to ``devices`` (the computer's, in ``controls`` order)."""

    def __init__(self, devices: Sequence[ControlledDevice]) -> None:
        self.devices = list(devices)

    def status(self) -> DeviceStatus:
        """Servers per state label and the alarms that hold now (see :data:`DeviceStatus`)."""
        counts: dict[str, int] = {}
        alarms: set[tuple[str, str]] = set()
        for device in self.devices:
            for server in device.servers:
                label = server.state.label
                counts[label] = counts.get(label, 0) + 1
            if any(s.n_failed for s in device.servers):
                alarms.add(("device-down", device.path))
            for feeder in device.feeders.values():
                if feeder.jams:
                    alarms.add(("feeder-jam", feeder.path))
            if device.motion is not None:  # the robot's control computer, read through the local I/O
                alarms.update(device.motion.alarms())
        return counts, alarms

    def read(self) -> Generator[simpy.Event, Any, DeviceStatus]:
        """:meth:`status` as a process step (``yield from io.read()``): at once here; over a
        fieldbus, the answer takes time (:class:`factory.cim.fieldbus.FieldbusIo`)."""
        return self.status()
        yield  # pragma: no cover - makes this a generator

    def stop(self, mode: str) -> None:
        """Stop every server (booked as a failure ``mode``, in repair) — the computer crashed."""
        stop = Stop("failure", mode)
        for device in self.devices:
            for server in device.servers:
                server.add_stop(stop, in_repair=True)
                server.log_event("fail", stop.mode)

    def resume(self, mode: str) -> None:
        """End the stop of :meth:`stop` — the computer is back."""
        stop = Stop("failure", mode)
        for device in self.devices:
            for server in device.servers:
                server.end_repair()
                server.log_event("repair", stop.mode)
                server.remove_stop(stop)

    def release(self, attrs: dict[str, Any]) -> None:
        """Tell the AS/RS among the devices to release a pallet tagged ``attrs``."""
        for device in self.devices:
            if isinstance(device, Asrs):
                device.release(attrs)
                return

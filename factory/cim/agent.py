"""The agent side of controllers in other processes: cell controllers run for a kernel.

``factory agent`` runs one or more cell controllers of a scenario in its own
process. The agent builds the whole model of the scenario (the same build as the
kernel's, never started: its devices only give it their static description),
and runs the controllers the kernel assigned to it — the real
:class:`~factory.cim.cell.CellController` logic, on its own SimPy environment
(:class:`AgentEnvironment`). What they do outside themselves becomes an
**effect** that the kernel performs, in order, at the same simulated instant:

* every event an agent controller schedules (a timer, a process step) is
  mirrored in the kernel by a *ghost* event with the same time and priority; when
  the kernel's clock reaches the ghost, it asks the agent to process its event;
* messages it sends go through the kernel's bus (and its simulated plant network);
* what it logs goes into the kernel's event log (so the digest covers it);
* its local I/O (reading the devices' status, stopping them on a crash, starting
  an AS/RS) is done by the kernel on the devices (:class:`RemoteIo`);
* an event it returned to a device (a recipe not ready yet, a refill) fires in
  the kernel when it fires in the agent.

So the kernel's event list is the one global schedule, every interaction happens
at the same point of it as in the single-process run, and the digest is the
same. The protocol is a sequence of requests (kernel to agent) and replies
(agent to kernel), JSON objects over any :class:`Channel` (zenoh:
:mod:`factory.network.agent_channel`); see :mod:`factory.cim.remote` for the
kernel's side.
"""

from __future__ import annotations

import heapq
import json
import logging
import math
from collections.abc import Callable
from typing import Any, Protocol

import simpy
from simpy.events import NORMAL, EventPriority

from ..cells.core.control import Recipe
from ..cells.core.node import EquipmentNode
from ..network.bus import Bus, Delivery, Handler, Header, MessageRecord
from ..network.messages import Message, decode
from ..sim.recorder import Recorder
from .fieldbus import FieldbusIo, recipe_data, recipe_of
from .io import DeviceIo, DeviceStatus

__all__ = [
    "PROTOCOL",
    "AgentBus",
    "AgentEnvironment",
    "AgentError",
    "AgentSession",
    "Channel",
    "EffectRecorder",
    "KernelGone",
    "RemoteIo",
    "recipe_from_json",
    "recipe_to_json",
]

log = logging.getLogger(__name__)

#: Version of the kernel-agent protocol (both sides must speak the same).
PROTOCOL = 1


class AgentError(RuntimeError):
    """The kernel and an agent disagree (a protocol error or a desynchronised schedule)."""


class KernelGone(Exception):
    """The kernel vanished (its liveliness token is gone) or said nothing for too long."""


class Channel(Protocol):
    """A two-way message channel between the kernel and one agent."""

    def send(self, data: bytes) -> None:
        """Send one message."""

    def recv(self, timeout_s: float) -> bytes | None:
        """The next message, waiting up to ``timeout_s`` seconds; ``None`` if the peer is gone
        (its liveliness token vanished) or nothing came in time."""


Effect = list[Any]


class AgentEnvironment(simpy.Environment):
    """A SimPy environment whose schedule is mirrored by the kernel.

    Every event scheduled is also recorded as an effect ``["s", time_s, priority]``
    (the kernel schedules the ghost); :meth:`advance` sets the clock to the kernel's
    before a request is served.
    """

    def __init__(self) -> None:
        super().__init__(initial_time=0.0)
        self.effects: list[Effect] = []

    def schedule(self, event: simpy.Event, priority: EventPriority = NORMAL, delay: float = 0) -> None:
        super().schedule(event, priority, delay)
        self.effects.append(["s", self.now + delay, priority])

    def advance(self, now_s: float) -> None:
        """Set the clock to ``now_s`` (the kernel's); never backwards, never past a pending event."""
        if now_s < self.now or now_s > self.peek():
            raise AgentError(f"agent clock {self.now!r} s cannot move to {now_s!r} s (next event {self.peek()!r} s)")
        self._now = now_s

    def forget(self) -> None:
        """Drop what building the (never started) model scheduled, and its effects."""
        self._queue.clear()
        self.effects.clear()


class EffectRecorder(Recorder):
    """A recorder whose log lines become effects ``["l", kind, entity, part, info]``."""

    def __init__(self, env: AgentEnvironment) -> None:
        super().__init__(lambda: env.now, "none")
        self._env = env

    def log(self, kind: str, entity: str, part: int = -1, info: str = "") -> None:
        self._env.effects.append(["l", kind, entity, part, info])


class AgentBus(Bus):
    """The bus as an agent's controllers see it: a send becomes an effect
    ``["m", source, dest, payload, msg_id, attempt, seq]`` the kernel's bus carries out."""

    def __init__(self, env: AgentEnvironment, sim: Any, run: str = "run") -> None:
        super().__init__(sim, run)
        self._env = env

    def attach(self, path: str, handler: Handler, host: str | None = None) -> None:
        self.handlers[path] = handler
        self.hosts[path] = host or path

    def send(self, source: str, dest: str, msg: Message, *, msg_id: int | None = None, attempt: int = 0) -> Header:
        seq = self._seq.get(source, 0)
        self._seq[source] = seq + 1
        mid = seq if msg_id is None else msg_id
        header = Header(source, dest, seq, mid, attempt, msg.TYPE, self.sim.now, self.key(dest, msg.TYPE))
        self._env.effects.append(["m", source, dest, msg.encode().decode(), mid, attempt, seq])
        return header

    def transport(self, header: Header, payload: bytes, size: int, record: MessageRecord) -> None:
        raise AgentError("an agent's bus does not transport: the kernel's does")


class RemoteIo(DeviceIo):
    """The local I/O of a computer run by an agent: the kernel does it on its devices."""

    def __init__(self, session: AgentSession, name: str, devices: list[EquipmentNode]) -> None:
        super().__init__(devices)
        self.session = session
        self.name = name

    def status(self) -> DeviceStatus:
        reply = self.session.read({"what": "status", "name": self.name})
        counts = {str(k): int(v) for k, v in reply["counts"]}
        return counts, {(str(c), str(p)) for c, p in reply["alarms"]}

    def stop(self, mode: str) -> None:
        self.session.env.effects.append(["x", self.name, mode])

    def resume(self, mode: str) -> None:
        self.session.env.effects.append(["r", self.name, mode])

    def release(self, attrs: dict[str, Any]) -> None:
        self.session.env.effects.append(["a", self.name, attrs])


#: A :class:`Recipe` as JSON data, and back.
recipe_to_json = recipe_data
recipe_from_json = recipe_of


def _value(value: Any) -> Any:
    if isinstance(value, Recipe):
        return {"recipe": recipe_to_json(value)}
    if value is None or isinstance(value, (bool, int, float, str)):
        return {"plain": value}
    raise AgentError(f"an event of an agent's controller fired with {type(value).__name__}, not JSON data")


class AgentSession:
    """Serves one kernel: see the module docstring.

    Args:
        channel: the channel to the kernel.
        build: ``build(hello, env)`` builds the model the kernel's hello describes on a
            simulation running on ``env`` and returns ``(model, computers by name)``
            (see :func:`factory.agents.serve`).
    """

    def __init__(self, channel: Channel, build: Callable[[dict[str, Any], AgentEnvironment], Any]) -> None:
        self.channel = channel
        self._build = build
        self.env = AgentEnvironment()
        self.model: Any = None
        self.computers: dict[str, Any] = {}
        self._handles: dict[int, simpy.Event] = {}
        self._next_handle = 0
        self.n_requests = 0
        self.wait_s = 600.0
        #: Inputs the kernel announced that have not arrived yet: (arrival_s, source, seq, kind, data).
        self._inbox: list[tuple[float, str, int, str, Any]] = []

    # -- talking to the kernel -----------------------------------------------
    def _reply(self, data: dict[str, Any]) -> None:
        self.channel.send(json.dumps(data, separators=(",", ":")).encode())

    def _take(self) -> dict[str, Any] | None:
        raw = self.channel.recv(self.wait_s)
        if raw is None:
            return None
        data = json.loads(raw)
        if not isinstance(data, dict) or "op" not in data:
            raise AgentError(f"not a kernel request: {raw[:200]!r}")
        return data

    def read(self, request: dict[str, Any]) -> dict[str, Any]:
        """Ask the kernel (mid-request) for something only it knows; the effects so far are
        performed first."""
        fx, self.env.effects = self.env.effects, []
        self._reply({"op": "read", "fx": fx, **request})
        answer = self._take()
        if answer is None:
            raise KernelGone
        return answer

    # -- serving -------------------------------------------------------------
    def serve(self) -> int:
        """Serve requests until the kernel says ``bye`` (returns 0) or vanishes (returns 1)."""
        while True:
            req = self._take()
            if req is None:
                log.warning("agent: the kernel is gone")
                return 1
            op = req["op"]
            if op == "bye":
                return 0
            self.n_requests += 1
            try:
                ret = self._serve(op, req)
            except KernelGone:
                log.warning("agent: the kernel is gone")
                return 1
            except Exception as exc:  # the kernel reports it and stops the run
                log.exception("agent: %s failed", op)
                self._reply({"op": "error", "error": f"{type(exc).__name__}: {exc}"})
                return 1
            fx, self.env.effects = self.env.effects, []
            self._reply({"op": "done", "fx": fx, "ret": ret})

    def _serve(self, op: str, req: dict[str, Any]) -> Any:
        if op == "hello":
            if req.get("protocol") != PROTOCOL:
                raise AgentError(f"kernel speaks protocol {req.get('protocol')!r}, this agent {PROTOCOL}")
            self.model, self.computers = self._build(req, self.env)
            for name in req["computers"]:
                comp = self.computers[name]
                if isinstance(comp.io, FieldbusIo):  # its fieldbus messages go to the kernel's devices
                    comp.io.down = self._down(name)
                else:
                    comp.io = RemoteIo(self, name, comp.devices)
            self.env.forget()
            return {"protocol": PROTOCOL, "computers": sorted(req["computers"])}
        if op == "window":
            return self._window(float(req["end"]), req["inputs"])
        self.env.advance(float(req["t"]))
        if op == "step":
            self.env.step()
            if self.env.now != req["t"]:
                raise AgentError(f"desynchronised: kernel at {req['t']!r} s, agent event at {self.env.now!r} s")
            return None
        comp = self.computers[req["name"]] if "name" in req else None
        if op == "deliver":
            h = req["header"]
            header = Header(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7])
            message = decode(req["payload"].encode())
            self.model.bus.handlers[header.dest](Delivery(header, message, self.env.now))
            return None
        if comp is None:
            raise AgentError(f"request {op!r} names no computer")
        if op == "start":
            comp.start()
            return None
        if op == "authorize":
            device = self._device(comp, req["device"])
            answer = comp.authorize_order(device, device.servers[req["server"]], req["wo"])
            return self._answer(answer)
        if op == "completed":
            device = self._device(comp, req["device"])
            comp.completed_order(device, req["wo"], bool(req["ok"]), [tuple(c) for c in req["consumed"]])
            return None
        if op == "scrapped":
            comp.scrapped_order(self._device(comp, req["device"]), req["wo"], str(req["reason"]))
            return None
        if op == "material":
            device = self._device(comp, req["device"])
            feeder = next(f for f in device.feeders.values() if f.path == req["feeder"])
            return self._answer(comp.request_material(device, feeder))
        if op == "io":
            comp.io.receive(req["msg"])
            return None
        if op == "crash":
            comp.crash()
            return None
        if op == "restart":
            comp.restart()
            return None
        if op == "stats":
            return comp.stats()
        raise AgentError(f"unknown request {op!r}")

    def _down(self, name: str) -> Callable[[dict[str, Any]], None]:
        """What computer ``name`` sends down its fieldbus: an effect ``["b", name, message]``
        (the kernel sends it to the devices)."""
        env = self.env

        def down(message: dict[str, Any]) -> None:
            env.effects.append(["b", name, message])

        return down

    # -- windows ---------------------------------------------------------------
    def _window(self, end_s: float, inputs: list[list[Any]]) -> list[list[Any]]:
        """Run every event and input before ``end_s`` (the kernel's window [T, end)) and
        return their effects, one *segment* per step: ``["g", time_s, effects]`` for an
        event, ``["i", source, seq, effects]`` for an input (a delivery or a fieldbus
        message) admitted at its arrival instant after the events of that instant, in
        (source, seq) order — where the kernel's admission step puts it.

        ``inputs``: ``[arrival_s, source, seq, kind, data]`` the kernel knows of (each
        arrives at or after the window's start: it was sent at least a window earlier)."""
        env = self.env
        inbox = self._inbox
        for arrival, source, seq, kind, data in inputs:
            if arrival < env.now:
                raise AgentError(f"input {source}#{seq} arrives at {arrival!r} s, before the agent's clock")
            heapq.heappush(inbox, (float(arrival), str(source), int(seq), str(kind), data))
        segments: list[list[Any]] = []
        while True:
            t_event = env.peek()
            t_input = inbox[0][0] if inbox else math.inf
            if t_event >= end_s and t_input >= end_s:
                return segments
            if t_event <= t_input:
                env.step()
                fx, env.effects = env.effects, []
                segments.append(["g", env.now, fx])
                continue
            env.advance(t_input)
            while inbox and inbox[0][0] == t_input:  # this instant's admission, as one batch
                _, source, seq, kind, data = heapq.heappop(inbox)
                self._input(kind, data)
                fx, env.effects = env.effects, []
                segments.append(["i", source, seq, fx])

    def _input(self, kind: str, data: Any) -> None:
        if kind == "d":
            h = data[0]
            header = Header(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7])
            self.model.bus.handlers[header.dest](Delivery(header, decode(data[1].encode()), self.env.now))
        elif kind == "b":
            self.computers[data[0]].io.receive(data[1])
        else:
            raise AgentError(f"unknown input kind {kind!r}")

    @staticmethod
    def _device(comp: Any, name: str) -> Any:
        for device in comp.devices:
            if device.name == name:
                return device
        raise AgentError(f"{comp.path} controls no device {name!r}")

    def _answer(self, answer: Any) -> Any:
        """A recipe, ``None``, or an event: a handle whose firing becomes an effect ``["f", handle, value]``."""
        if isinstance(answer, simpy.Event):
            handle = self._next_handle
            self._next_handle += 1
            env = self.env

            def fired(ev: simpy.Event, handle: int = handle) -> None:
                env.effects.append(["f", handle, _value(ev.value)])

            answer.callbacks.append(fired)
            return {"handle": handle}
        return _value(answer)

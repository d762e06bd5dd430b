"""The kernel's side of controllers in other processes (see :mod:`factory.cim.agent`).

:class:`AgentLink` talks to one agent process over a
:class:`~factory.cim.agent.Channel`; :class:`RemoteComputer` takes the place, in
the kernel's model, of each computer the agent runs: it is attached to the bus
at the computer's path, it is the controller of the computer's devices, and it
carries every interaction to the agent as a request — a message delivered, a
device asking for a recipe or reporting a unit, a fault crashing the computer,
a ghost event coming due — and performs the effects the agent sends back.

**Presence.** An agent declares a zenoh liveliness token per controller. When
the agent's process dies, its tokens vanish; the next request to it finds the
channel gone (or no answer within ``reply_s``): its computers are marked crashed
(event ``crash``; their devices stop, failure mode ``controller:<name>``), the bus
tells the area controllers (event ``vanished``; a critical ``controller-lost``
alarm), and the run goes on without them.
"""

from __future__ import annotations

import contextlib
import heapq
import json
import logging
import math
from collections import deque
from collections.abc import Callable
from typing import Any

import simpy

from ..cells.core.control import ControlledDevice, Recipe
from ..cells.core.server import Server
from ..network.bus import Bus, Delivery, Header
from ..network.messages import decode
from ..sim.part import Part
from ..sim.simulation import Simulation
from .agent import PROTOCOL, AgentError, Channel, recipe_from_json
from .cell import CellControllerConfig
from .computers import CimContext, Computer, ComputerConfig
from .fieldbus import DOWN, Fieldbus, IoMessage, fieldbus_of
from .io import DeviceIo

__all__ = ["AgentLink", "AgentLost", "Ghost", "Relay", "RemoteComputer", "WindowedEnvironment"]

log = logging.getLogger(__name__)


class AgentLost(Exception):
    """The agent's process is gone."""


class Ghost(simpy.Event):
    """Stands in the kernel's schedule for an event an agent scheduled (same time, same
    priority, same place in the order); processing it makes the agent process its event."""

    def __init__(self, env: simpy.Environment, link: AgentLink) -> None:
        super().__init__(env)
        self._ok = True
        self._value = None
        self.callbacks.append(link.step)


class Relay(simpy.Event):
    """A kernel event standing for an event of an agent (a recipe not ready yet): it is
    processed — its callbacks run — when the agent's event is processed."""

    def fire_now(self, value: Any) -> None:
        """Processed now with ``value`` (what SimPy's step does with a triggered event)."""
        self._ok = True
        self._value = value
        callbacks, self.callbacks = self.callbacks, None  # type: ignore[assignment]
        for callback in callbacks or ():
            callback(self)


class WindowedEnvironment(simpy.Environment):
    """The kernel's environment in a run whose agents advance in windows.

    Before it processes an event at or after the end of the current window it calls
    ``sync(t_s)`` with that event's time, which opens the next window [t, end) (the
    agents due in it run it) and returns its end. Until :attr:`sync` is set it is a
    plain SimPy environment.
    """

    def __init__(self) -> None:
        super().__init__(initial_time=0.0)
        #: End of the current window, seconds.
        self.window_end = math.inf
        #: Opens the window starting at the given time and returns its end.
        self.sync: Callable[[float], float] | None = None

    def open_windows(self, sync: Callable[[float], float]) -> None:
        """From now on, call ``sync`` at every window boundary."""
        self.sync = sync
        self.window_end = -math.inf

    def step(self) -> None:
        if self.sync is not None:
            t = self.peek()
            if t >= self.window_end and t < math.inf:
                self.window_end = self.sync(t)
        super().step()


class AgentLink:
    """The kernel's connection to one agent process.

    Args:
        sim: the kernel's simulation.
        name: the agent's name.
        channel: the channel to it.
        reply_s: wall-clock seconds to wait for an answer before the agent counts as lost.
        before_first: called with the link before its first request (to greet the agent).
        windowed: whether the agent runs in windows (see :meth:`window`); else every
            interaction is a request at its instant (lock-step).
    """

    def __init__(
        self,
        sim: Simulation,
        name: str,
        channel: Channel,
        reply_s: float = 60.0,
        before_first: Callable[[AgentLink], None] | None = None,
        windowed: bool = False,
    ) -> None:
        self.sim = sim
        self.windowed = windowed
        #: Segments of effects of the current window, in the agent's order.
        self.segments: deque[list[Any]] = deque()
        #: Times of its ghosts not processed yet, and of the inputs not admitted yet (heaps).
        self.ghost_times: list[float] = []
        self.input_times: list[float] = []
        #: Inputs announced and not sent to the agent yet.
        self.announced: list[list[Any]] = []
        self.n_windows = 0
        self.n_segments = 0
        #: A window was asked for and its segments not taken yet (the kernel takes them when
        #: it needs the first: until then it runs its own events while the agent computes).
        self.awaiting = False
        self.before_first = before_first
        #: Whether the first request (the hello) has been sent.
        self.greeted = False
        self.name = name
        self.channel = channel
        self.reply_s = reply_s
        self.computers: dict[str, RemoteComputer] = {}
        self.relays: dict[int, Relay] = {}
        self.alive = True
        self.closing = False
        self.lost_at: float | None = None
        self.n_requests = 0
        self.n_ghosts = 0
        self.bus: Bus | None = None

    # -- requests --------------------------------------------------------------
    def call(self, request: dict[str, Any]) -> Any:
        """Send ``request`` at the current simulated time, perform the agent's effects, and
        return its answer. Raises :class:`AgentLost` if the agent is gone."""
        self.ask(request)
        return self.answered()

    def ask(self, request: dict[str, Any]) -> None:
        """Send ``request`` at the current simulated time (take the answer with :meth:`answered`)."""
        if self.awaiting:
            self.segmented()
        if not self.alive:
            raise AgentLost(self.name)
        if not self.greeted:
            self.greeted = True
            if self.before_first is not None:
                self.before_first(self)
        request["t"] = self.sim.now
        self.n_requests += 1
        self.channel.send(json.dumps(request, separators=(",", ":")).encode())

    def answered(self) -> Any:
        """Perform the agent's effects and return its answer to the last request."""
        while True:
            raw = self.channel.recv(self.reply_s)
            if raw is None:
                self._lose()
                raise AgentLost(self.name)
            reply = json.loads(raw)
            kind = reply.get("op")
            if kind == "error":
                raise AgentError(f"agent {self.name}: {reply.get('error')}")
            self._perform(reply.get("fx", []))
            if kind == "done":
                return reply.get("ret")
            if kind == "read":
                self.channel.send(json.dumps(self._read(reply), separators=(",", ":")).encode())
                continue
            raise AgentError(f"agent {self.name}: unexpected reply {kind!r}")

    def hello(self, info: dict[str, Any]) -> dict[str, Any]:
        """Tell the agent what to build and which computers it runs."""
        info = {"op": "hello", "protocol": PROTOCOL, "computers": sorted(self.computers), **info}
        answer = self.call(info)
        if not isinstance(answer, dict) or answer.get("protocol") != PROTOCOL:
            raise AgentError(f"agent {self.name}: unexpected hello answer {answer!r}")
        return answer

    def bye(self) -> None:
        """The run is over: the agent may exit (its tokens vanishing now is no loss)."""
        if self.alive:
            self.closing = True
            self.alive = False
            self.channel.send(json.dumps({"op": "bye", "t": self.sim.now}).encode())

    def step(self, _: simpy.Event) -> None:
        """A ghost came due: the agent processes its event (in a window: it has, and the
        kernel performs what it did)."""
        self.n_ghosts += 1
        if self.windowed:
            heapq.heappop(self.ghost_times)
            self.replay("g", self.sim.now)
            return
        if not self.alive:
            return
        with contextlib.suppress(AgentLost):
            self.call({"op": "step"})

    # -- windows ---------------------------------------------------------------
    def announce(self, arrival_s: float, source: str, seq: int, kind: str, data: Any) -> None:
        """An input to the agent (a delivery ``"d"``, a fieldbus message ``"b"``) will arrive at
        ``arrival_s``: it is sent with the next window request."""
        if self.alive:
            self.announced.append([arrival_s, source, seq, kind, data])
        heapq.heappush(self.input_times, arrival_s)

    def due(self, end_s: float) -> bool:
        """Whether the agent has an event or an input before ``end_s``."""
        if not self.alive:
            return False
        return bool(self.ghost_times and self.ghost_times[0] < end_s) or bool(
            self.input_times and self.input_times[0] < end_s
        )

    def window(self, end_s: float) -> None:
        """Ask the agent to run its window up to ``end_s`` (take its segments with :meth:`segmented`)."""
        if self.awaiting:
            self.segmented()
        if self.segments:
            raise AgentError(f"agent {self.name}: {len(self.segments)} segments of the last window were not replayed")
        inputs, self.announced = self.announced, []
        self.n_windows += 1
        self.ask({"op": "window", "end": end_s, "inputs": inputs})
        self.awaiting = True

    def segmented(self) -> None:
        """Take the agent's segments of the window asked for (waiting for them if need be)."""
        self.awaiting = False
        try:
            segments = self.answered()
        except AgentLost:
            return
        self.segments.extend(segments)
        self.n_segments += len(segments)

    def replay(self, kind: str, *key: Any) -> None:
        """Perform the agent's next segment, which must be the one of ``kind`` and ``key``
        (a ghost at this time, an input from (source, seq))."""
        if not self.segments and self.awaiting:
            self.segmented()
        if not self.alive:
            return
        if not self.segments:
            raise AgentError(f"agent {self.name}: desynchronised: no segment for {kind} {key!r} at {self.sim.now!r} s")
        seg = self.segments.popleft()
        if seg[0] != kind or seg[1:-1] != list(key):
            raise AgentError(
                f"agent {self.name}: desynchronised at {self.sim.now!r} s: kernel {kind} {key!r}, agent {seg[:-1]!r}"
            )
        self._perform(seg[-1])

    def admitted(self, source: str, seq: int) -> None:
        """An input to the agent is admitted now: perform what the agent did with it."""
        heapq.heappop(self.input_times)
        self.replay("i", source, seq)

    # -- effects ---------------------------------------------------------------
    def _perform(self, effects: list[list[Any]]) -> None:
        env = self.sim.env
        rec = self.sim.recorder
        for fx in effects:
            tag = fx[0]
            if tag == "s":
                delay = fx[1] - env.now
                if delay < 0:
                    raise AgentError(f"agent {self.name} scheduled an event in the past ({fx[1]!r} s)")
                env.schedule(Ghost(env, self), fx[2], delay)
                if self.windowed:
                    heapq.heappush(self.ghost_times, fx[1])
            elif tag == "m":
                _, source, dest, payload, msg_id, attempt, seq = fx
                assert self.bus is not None
                header = self.bus.send(source, dest, decode(payload.encode()), msg_id=msg_id, attempt=attempt)
                if header.seq != seq:
                    raise AgentError(f"agent {self.name}: {source} sequence {seq} is {header.seq} in the kernel")
            elif tag == "l":
                rec.log(fx[1], fx[2], fx[3], fx[4])
            elif tag == "x":
                self.computers[fx[1]].local_io.stop(fx[2])
            elif tag == "r":
                self.computers[fx[1]].local_io.resume(fx[2])
            elif tag == "a":
                self.computers[fx[1]].local_io.release(fx[2])
            elif tag == "b":
                bus = self.computers[fx[1]].fieldbus
                assert bus is not None
                bus.send(DOWN, fx[2])
            elif tag == "f":
                relay = self.relays.pop(int(fx[1]))
                relay.fire_now(_value(fx[2]))
            else:
                raise AgentError(f"agent {self.name}: unknown effect {tag!r}")

    def _read(self, request: dict[str, Any]) -> dict[str, Any]:
        if request.get("what") == "status" and request.get("name") in self.computers:
            counts, alarms = self.computers[request["name"]].local_io.status()
            return {"op": "status", "counts": list(counts.items()), "alarms": sorted(alarms)}
        raise AgentError(f"agent {self.name}: unknown read {request!r}")

    def answer(self, ret: Any) -> Recipe | simpy.Event | None:
        """A recipe, ``None``, or a :class:`Relay` for the handle of an agent's event."""
        if isinstance(ret, dict) and "handle" in ret:
            relay = Relay(self.sim.env)
            self.relays[int(ret["handle"])] = relay
            return relay
        return _value(ret)

    # -- presence --------------------------------------------------------------
    def _lose(self) -> None:
        """The agent vanished: its computers crash (for good) and the areas are told."""
        if not self.alive:
            return
        self.alive = False
        self.lost_at = self.sim.now
        log.warning("agent %s vanished at %.3f s: its controllers are marked crashed", self.name, self.sim.now)
        for comp in self.computers.values():
            comp.lost()


def _value(data: Any) -> Any:
    if data is None:
        return None
    if "recipe" in data:
        return recipe_from_json(data["recipe"])
    return data.get("plain")


class RemoteComputer(Computer):
    """The kernel's stand-in for a computer an agent runs (see the module docstring)."""

    def __init__(self, sim: Simulation, config: ComputerConfig, ctx: CimContext, link: AgentLink) -> None:
        # Everything a Computer registers, without its endpoint: the agent has the endpoint.
        self.sim = sim
        self.config = config
        self.ctx = ctx
        self.name = config.name
        self.path = f"cim/{config.name}"
        self.kind = config.kind or "cell"  # type: ignore[misc]
        self.link = link
        self.up = True
        self.n_crashes = 0
        self.down_s = 0.0
        self.down_since: float | None = None
        self._stats: dict[str, Any] | None = None
        sim.register(self.path, self)
        ctx.network.add_host(self.path, config.area)
        ctx.bus.attach(self.path, self._deliver, self.path)
        link.bus = ctx.bus
        self.devices = self._claim_devices(ctx)
        #: Its fieldbus (``io_latency > 0``: the devices' side is here, the controller's in the agent).
        self.fieldbus: Fieldbus | None = None
        latency = config.io_latency if isinstance(config, CellControllerConfig) else 0.0
        if latency > 0:
            self.fieldbus = fieldbus_of(sim, ctx.bus, self.path, self.devices, latency, self._io_in)
            #: The devices' I/O in the kernel.
            self.local_io = self.fieldbus.devices_side.io
        else:
            self.local_io = DeviceIo(self.devices)
        self.io = self.local_io
        link.computers[self.name] = self
        ctx.computers[config.name] = self
        if link.windowed:
            if self.fieldbus is None:
                raise AgentError(f"{self.path}: an agent runs it in windows but it has no fieldbus latency")
            ctx.bus.lookahead[self.path] = self._announce_delivery
            self.fieldbus.announce = self._announce_io

    def _announce_delivery(self, header: Header, payload: bytes, arrival_s: float) -> None:
        self.link.announce(arrival_s, header.source, header.seq, "d", [list(header), payload.decode()])

    def _announce_io(self, arrival_s: float, source: str, seq: int, message: IoMessage) -> None:
        self.link.announce(arrival_s, source, seq, "b", [self.name, message])

    def _io_in(self, source: str, seq: int, message: IoMessage) -> None:
        """A fieldbus message from the devices reached the controller (in the agent)."""
        if self.link.windowed:
            self.link.admitted(source, seq)
        elif self.link.alive:
            self._call({"op": "io", "msg": message})

    def _call(self, request: dict[str, Any]) -> Any:
        request["name"] = self.name
        try:
            return self.link.call(request)
        except AgentLost:
            return None

    def _deliver(self, delivery: Delivery) -> None:
        if self.link.windowed:
            self.link.admitted(delivery.header.source, delivery.header.seq)
            return
        if not self.link.alive:
            return
        h = delivery.header
        self._call({"op": "deliver", "header": list(h), "payload": delivery.message.encode().decode()})

    def start(self) -> None:
        self._call({"op": "start"})

    # -- the devices' side (local I/O) ---------------------------------------------
    def authorize(self, device: ControlledDevice, server: Server, part: Part) -> Recipe | simpy.Event:
        wo = part.attrs.get("work_order") if part.attrs else None
        if not self.link.alive:
            return Relay(self.sim.env)  # never ready: the controller is gone
        ret = self._call(
            {"op": "authorize", "device": device.name, "server": server.index, "wo": None if wo is None else str(wo)}
        )
        if ret is None and not self.link.alive:
            return Relay(self.sim.env)
        answer = self.link.answer(ret)
        return answer if answer is not None else Recipe()

    def completed(self, device: ControlledDevice, server: Server, part: Part, ok: bool) -> None:
        wo = part.attrs.get("work_order") if part.attrs else None
        if wo is None or not self.link.alive:
            return
        used = [list(c) for c in device.last_consumed.get(server.index, ())]
        self._call({"op": "completed", "device": device.name, "wo": str(wo), "ok": ok, "consumed": used})

    def scrapped(self, device: ControlledDevice, part: Part, reason: str) -> None:
        wo = part.attrs.get("work_order") if part.attrs else None
        if wo is None or not self.link.alive:
            return
        self._call({"op": "scrapped", "device": device.name, "wo": str(wo), "reason": reason})

    def request_material(self, device: ControlledDevice, feeder: Any) -> simpy.Event | None:
        if not self.link.alive:
            return Relay(self.sim.env)
        ret = self._call({"op": "material", "device": device.name, "feeder": feeder.path})
        if ret is None:
            return Relay(self.sim.env) if not self.link.alive else None
        answer = self.link.answer(ret)
        return answer if isinstance(answer, simpy.Event) else None

    # -- life cycle ----------------------------------------------------------------
    def fault_refusal(self) -> str | None:
        if self.link.windowed:
            return f"agent {self.link.name} runs it in windows: only its own crashes (`crashes`) reach it"
        return None

    def crash(self) -> None:
        self._call({"op": "crash"})

    def restart(self) -> None:
        self._call({"op": "restart"})

    def lost(self) -> None:
        """The agent running this computer vanished: mark it crashed, stop its devices, tell the areas."""
        if not self.up:
            return
        self.up = False
        self.n_crashes += 1
        self.down_since = self.sim.now
        self.sim.recorder.log("crash", self.path, -1, "agent vanished")
        self.local_io.stop(f"controller:{self.name}")
        self.ctx.bus.vanished(self.path)

    def stats(self) -> dict[str, Any]:
        if self.link.alive:
            row = self._call({"op": "stats"})
            if isinstance(row, dict):
                row["agent"] = self.link.name
                return row
        down = self.sim.now - (self.down_since if self.down_since is not None else self.sim.now)
        return {
            "computer": self.name,
            "path": self.path,
            "kind": self.kind,
            "model": self.config.model,
            "area": self.config.area or "backbone",
            "devices": len(self.devices),
            "crashes": self.n_crashes,
            "down_s": down,
            "retries": math.nan,
            "given_up": math.nan,
            "undelivered": math.nan,
            "resent": math.nan,
            "duplicates": math.nan,
            "agent": self.link.name,
        }

"""The zenoh bus: every message's bytes really travel over Eclipse Zenoh.

:class:`ZenohBus` keeps the simulated plant network for *when* a message
arrives (latency, bandwidth, cut links, drops: the same model as
:class:`~factory.network.bus.LocalBus`) and moves *what* arrives over zenoh:

* one **hub** session (a zenoh router) listens on a private endpoint, and every
  area of the plant network (and the backbone) has its own **client** session
  connected to it; a controller publishes with the session of its area and the
  hub receives, so every message leaves one session, crosses a socket and comes
  out of another;
* a message is put when it is sent (the earliest it can go), on
  ``factory/<run>/from/<sending area>``, its payload the message schema's
  canonical JSON, its attachment the UTF-8 text ``source path, sequence``
  separated by ``\x1f`` (the framing of :mod:`factory.network.zenoh_frames`,
  which can carry several messages in one put: batching the puts of an admission
  step halved the puts but gave about 8 times the waits, so a put carries one);
* the sessions use zenoh's low-latency transport: a put is written to the socket
  by the thread that puts and read by one task on the other side;
* what arrives waits in the hub's zenoh queue (a FIFO channel: no Python
  callback per message competing with the simulation for the interpreter); when
  the simulated network says a message has arrived, the bus's admission step
  takes it from the inbox, draining the queue into the inbox first if it is not
  there (:func:`unframe`) — and, if zenoh has not delivered
  it yet, waits in wall-clock time (polling and yielding the core for
  ``_SPIN_S``, then sleeping between polls) — and decodes what came over zenoh.
  Simulated time never passes a delivery that has not been received. Receivers
  are fed only from the inbox.

Everything the simulation does is decided by simulated time and the (source,
sequence) order of the admission step, so a zenoh run has the same digest as the
local run of the same scenario and seed.

**Safe defaults.** Without options the hub listens only on a unix socket with a
short private name in the system temp folder; multicast and gossip scouting are
off; nothing is reachable from another machine unless ``listen`` names another
endpoint (or a zenoh ``config_file`` says so). :meth:`ZenohBus.close` closes every
session; ``factory.run`` always calls it (also on errors and Ctrl-C).

**Telemetry.** After each delivery, when a watcher is subscribed, the hub
publishes one JSON line (simulated time, key, type, source, receiver, payload,
a running number) on ``factory/<run>/@telemetry`` with congestion control
*drop*: a slow or stalled watcher loses lines (it can count the gaps in the
running number), it never slows the simulation.

**Injection.** The hub subscribes to ``factory/<run>/@inject`` (and to
``factory/@inject``, for whichever run the hub serves); what arrives is handed to
the taker given to :meth:`ZenohBus.take_injections` (see :mod:`factory.faults.live`),
or refused, counted (``injections_refused``) and logged when injection is not allowed.

:class:`ZenohTransport` is the registered transport ``zenoh`` that opens this bus
(see :mod:`factory.network.transport`).
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import os
import re
import secrets
import tempfile
import threading
import time
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Annotated, Any, ClassVar

from pydantic import Field, PlainValidator

from ..config import PositiveSeconds, Seconds, config_error
from ..sim.simulation import Simulation
from .agent_channel import AgentHub
from .bus import Bus, Header, MessageRecord
from .topology import BACKBONE, PlantNetwork
from .transport import AgentRequest, Transport, TransportError, TransportOptions, register_transport
from .zenoh_frames import SEP, frame, unframe

__all__ = [
    "INJECT_KEY",
    "TELEMETRY_KEY",
    "ZenohBus",
    "ZenohOptions",
    "ZenohTransport",
    "client_config",
    "frame",
    "private_endpoint",
    "unframe",
]

log = logging.getLogger(__name__)

#: Key of the telemetry lines of run ``<run>``: ``factory/<run>/@telemetry``.
TELEMETRY_KEY = "factory/{run}/@telemetry"
#: Key on which faults are injected into run ``<run>``: ``factory/<run>/@inject``.
INJECT_KEY = "factory/{run}/@inject"

_UNIX_PATH_MAX = 107  # sun_path holds 108 bytes with the terminating NUL
_SPIN_S = 0.002  # wall seconds to poll for a message not received yet before sleeping between polls
_FIFO = 1 << 20  # messages a session's queue holds (more than ever are in flight at once)
_counter = itertools.count()


def private_endpoint() -> str:
    """A fresh unix-socket endpoint with a short name in the system temp folder.

    >>> private_endpoint().startswith("unixsock-stream/")
    True
    """
    tmp = tempfile.gettempdir()
    if len(tmp) > 60:  # a deep temp folder (some CI runners): fall back to /tmp
        tmp = "/tmp"
    path = os.path.join(tmp, f"fz-{os.getpid()}-{next(_counter)}-{secrets.token_hex(3)}.sock")
    if len(path.encode()) > _UNIX_PATH_MAX:
        raise ValueError(f"unix socket path {path!r} is longer than {_UNIX_PATH_MAX} bytes")
    return f"unixsock-stream/{path}"


_ENDPOINT = re.compile(r"^[A-Za-z0-9_-]+/\S+$")


def _endpoint(value: Any) -> str | None:
    if value is None:
        return None
    if not isinstance(value, str) or not _ENDPOINT.match(value):
        raise config_error(
            f"{value!r} is not a zenoh endpoint (expected <protocol>/<address>,"
            " e.g. tcp/127.0.0.1:7447 or unixsock-stream//tmp/f.sock)"
        )
    return value


class ZenohOptions(TransportOptions):
    """Options of the zenoh transport (how the zenoh bus connects, and its agents).

    >>> ZenohOptions().listen is None, ZenohOptions(wait_s="1m").wait_s
    (True, 60.0)
    """

    doc_title = "zenoh transport"

    listen: Annotated[str | None, PlainValidator(_endpoint)] = Field(
        None,
        description="Endpoint the hub listens on, e.g. `tcp/127.0.0.1:7447` (default: a private unix socket,"
        " see `private_endpoint`).",
    )
    config_file: str | None = Field(
        None,
        description="A zenoh configuration file for the hub (JSON5); scouting stays off unless it turns it on.",
    )
    allow_inject: bool = Field(False, description="Apply faults published on the run's injection key.")
    wait_s: PositiveSeconds = Field(
        30.0,
        description="Wall-clock seconds to wait for a message zenoh has not delivered when the simulation needs"
        " it, before the run fails.",
    )
    agents: dict[str, list[str]] = Field(
        default_factory=dict,
        description="Cell controllers run by agent processes (`factory agent`), by agent name:"
        ' `{"a1": ["c-f1", "c-f2"]}` (same digest; see `factory.agents`).',
    )
    agent_connect_s: Seconds = Field(60.0, description="Wall-clock seconds to wait for the agents to connect.")


def _base_config(mode: str, config_file: str | None = None) -> Any:
    import zenoh

    conf = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    if not config_file:
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("scouting/gossip/enabled", "false")
        # with scouting off there is nobody to wait for: a router would otherwise wait 0.5 s in open
        conf.insert_json5("scouting/delay", "0")
    conf.insert_json5("open/return_conditions/declares", "false")
    if not config_file:
        # a put is written to the socket at once by the thread that puts, and read by one task on
        # the other side: no transmit queue and thread between (priorities need QoS, unused here)
        conf.insert_json5("transport/unicast/lowlatency", "true")
        conf.insert_json5("transport/unicast/qos/enabled", "false")
    return conf


def client_config(connect: str) -> Any:
    """A zenoh configuration of a client session connected only to ``connect`` (no scouting)."""
    conf = _base_config("client")
    conf.insert_json5("connect/endpoints", json.dumps([connect]))
    conf.insert_json5("listen/endpoints", "[]")
    return conf


class ZenohBus(Bus):
    """A bus whose messages travel over zenoh (see the module docstring)."""

    def __init__(
        self, sim: Simulation, network: PlantNetwork, run: str = "run", options: ZenohOptions | None = None
    ) -> None:
        import zenoh

        super().__init__(sim, run)
        self.hub: Any = None  # the router session (set below)
        self.network = network
        self.options = options or ZenohOptions()
        self._endpoint = self.options.listen or private_endpoint()
        self._on_inject: Callable[[bytes], object] | None = None
        self._early: list[bytes] = []  # injections that came before anyone took them
        self._inject_lock = threading.Lock()
        self.n_refused = 0
        self.n_waits = 0
        self.n_published = 0
        self.n_telemetry = 0
        self._zenoh = zenoh
        self._block = zenoh.CongestionControl.BLOCK
        self._drop = zenoh.CongestionControl.DROP
        self._inbox: dict[tuple[str, int], bytes] = {}
        self._dropped: set[tuple[str, int]] = set()
        self._area_of: dict[str, str] = {}
        self._sessions: dict[str, Any] = {}
        self._subscribers: list[Any] = []
        self._publishers: dict[str, Any] = {}  # by sending area
        self._pub_of: dict[str, Any] = {}  # by sender path
        self.n_puts = 0
        self.waited_s = 0.0  # wall seconds spent waiting for zenoh
        self._closed = False
        hub_conf = _base_config("router", self.options.config_file)
        hub_conf.insert_json5("listen/endpoints", json.dumps([self._endpoint]))
        self.hub = zenoh.open(hub_conf)
        try:
            areas = [*sorted(network.config.areas), BACKBONE]
            for area in areas:
                self._sessions[area] = zenoh.open(client_config(self._endpoint))
            # the hub receives every batch (one socket between the sending session and the
            # receiving one); batches wait in zenoh's own queue until the simulation takes them
            # (no Python callback per message competing with the simulation for the interpreter)
            self._queue = self.hub.declare_subscriber(f"factory/{run}/from/*", zenoh.handlers.FifoChannel(_FIFO))
            self._subscribers.append(self._queue)
            self._telemetry = self.hub.declare_publisher(TELEMETRY_KEY.format(run=run), congestion_control=self._drop)
            # whether a watcher is subscribed: kept by zenoh's matching listener (not asked per delivery)
            self._watched = False
            self._subscribers.append(self._telemetry.declare_matching_listener(self._matching))
            self._watched = bool(self._telemetry.matching_status.matching)
            for key in (INJECT_KEY.format(run=run), "factory/@inject"):
                self._subscribers.append(self.hub.declare_subscriber(key, self._injection))
        except BaseException:
            self.close()
            raise
        log.info("zenoh bus of run %s listening on %s", run, self._endpoint)

    # -- zenoh threads -------------------------------------------------------
    def _matching(self, status: Any) -> None:
        self._watched = bool(status.matching)

    # -- receiving (on the simulation's thread) ------------------------------
    def _received(self, sample: Any) -> None:
        """Take the messages of one batch that came out of zenoh into the inbox."""
        att = sample.attachment
        if att is None:
            return
        try:
            items = unframe(sample.payload.to_bytes(), att.to_bytes())
        except (ValueError, UnicodeDecodeError):
            log.warning("zenoh: a batch without a valid attachment on %s was ignored", sample.key_expr)
            return
        self._inbox.update(items)
        if self._dropped:
            self._forget_dropped()

    def _forget_dropped(self) -> None:
        """Messages the simulated network dropped, now received: nobody will take them."""
        inbox, dropped = self._inbox, self._dropped
        for key in [k for k in dropped if k in inbox]:
            del inbox[key]
            dropped.discard(key)

    def _drain(self) -> None:
        """Take every batch the hub has received so far into the inbox."""
        take, poll = self._received, self._queue.try_recv
        sample = poll()
        while sample is not None:
            take(sample)
            sample = poll()

    def take_injections(self, offer: Callable[[bytes], object]) -> None:
        """Hand the bytes of each injection that arrives to ``offer`` (the fault framework's);
        injections that arrived before are handed over now."""
        with self._inject_lock:
            self._on_inject = offer
            early, self._early = self._early, []
        for data in early:
            offer(data)

    def _injection(self, sample: Any) -> None:
        data = sample.payload.to_bytes()
        if not self.options.allow_inject:
            self.n_refused += 1
            log.warning("zenoh: injection refused (run started without --allow-inject): %r", data[:200])
            return
        with self._inject_lock:
            take = self._on_inject
            if take is None:
                self._early.append(data)
                return
        take(data)

    # -- transport -----------------------------------------------------------
    def area(self, path: str) -> str:
        """The area (or ``backbone``) of the host of ``path``."""
        area = self._area_of.get(path)
        if area is None:
            area = self.network.area_of(self.hosts[path])
            self._area_of[path] = area
        return area

    def zenoh_key(self, header: Header) -> str:
        """``factory/<run>/<area>/<receiver>/<type>``."""
        name = header.dest.rsplit("/", 1)[-1]
        return f"factory/{self.run}/{self.area(header.dest)}/{name}/{header.type}"

    def _publisher(self, source: str) -> Any:
        area = self.area(source)
        pub = self._publishers.get(area)
        if pub is None:  # one publisher per sending area: declared once, reused
            key = f"factory/{self.run}/from/{area}"
            pub = self._publishers[area] = self._sessions[area].declare_publisher(key, congestion_control=self._block)
        self._pub_of[source] = pub
        return pub

    def transport(self, header: Header, payload: bytes, size: int, record: MessageRecord) -> None:
        pub = self._pub_of.get(header.source)
        if pub is None:
            pub = self._publisher(header.source)
        # put at once (the earliest it can go: batching the puts of an admission step
        # halved the puts but gave about 8 times the waits, see docs/network.md)
        pub.put(payload, attachment=f"{header.source}{SEP}{header.seq}")
        self.n_published += 1
        self.n_puts += 1
        self.network.transmit(
            self.hosts[header.source],
            self.hosts[header.dest],
            size,
            lambda: self.arrive(header, b"", record, sole=True),
            lambda link: self._lost(header, record, link),
            self.announcer(header, payload),
        )

    def _lost(self, header: Header, record: MessageRecord, link: str) -> None:
        key = (header.source, header.seq)
        self._drain()
        if self._inbox.pop(key, None) is None:
            self._dropped.add(key)
        self.lost(record, link)

    def receive(self, header: Header, payload: bytes) -> bytes:
        """The bytes that came over zenoh for ``header`` (waiting for them if need be)."""
        key = (header.source, header.seq)
        inbox = self._inbox
        data = inbox.pop(key, None)
        if data is not None:
            return data
        self._drain()
        data = inbox.pop(key, None)
        if data is not None:
            return data
        self.n_waits += 1
        now = time.monotonic()
        t_wait = now
        deadline = now + self.options.wait_s
        spin_until = now + _SPIN_S  # zenoh's threads deliver on the other core meanwhile
        pause = 0.0
        while True:
            if pause:
                time.sleep(pause)
            else:  # zenoh's task may be waiting for this core
                os.sched_yield()
            self._drain()
            data = inbox.pop(key, None)
            if data is not None:
                self.waited_s += time.monotonic() - t_wait
                return data
            now = time.monotonic()
            if now > deadline:
                raise RuntimeError(
                    f"zenoh: {header.type} {header.source}#{header.seq} to {header.dest} did not arrive "
                    f"within {self.options.wait_s:g} s"
                )
            if now > spin_until:
                pause = min(0.001, pause * 2 or 5e-5)

    def delivered(self, header: Header, payload: bytes, now: float) -> None:
        """Telemetry of one delivery (only while someone watches)."""
        if self._watched:
            self.n_telemetry += 1
            line = {
                "n": self.n_telemetry,
                "t_s": now,
                "key": self.zenoh_key(header),
                "type": header.type,
                "source": header.source,
                "dest": header.dest,
                "payload": json.loads(payload),
            }
            self._telemetry.put(json.dumps(line, separators=(",", ":")))

    # -- what the zenoh transport offers -------------------------------------
    def listening_on(self) -> str:
        """The endpoint of the hub (``watch``, ``inject`` and agents connect there)."""
        return self._endpoint

    def kpis(self) -> dict[str, Any]:
        """``injections_refused``: injections that arrived while injection was not allowed."""
        return {"injections_refused": self.n_refused}

    def agent_hub(self) -> AgentHub:
        """The kernel's end of the agents' channels, on the hub session."""
        return AgentHub(self.hub, self.run)

    # -- life cycle ----------------------------------------------------------
    def close(self) -> None:
        """Undeclare everything and close every session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for sub in [*self._publishers.values(), *self._subscribers]:
            try:
                sub.undeclare()
            except Exception:  # pragma: no cover - closing anyway
                log.debug("zenoh: undeclare failed", exc_info=True)
        for session in self._sessions.values():
            session.close()
        if self.hub is not None:
            self.hub.close()

    def __enter__(self) -> ZenohBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@register_transport
class ZenohTransport(Transport):
    """The zenoh transport: the run's messages over Eclipse Zenoh (:class:`ZenohBus`), the
    timing of the simulated plant network (same digest as ``local``); faults injected from
    outside (``allow_inject``) and cell controllers in agent processes (``agents``).

    >>> t = ZenohTransport(listen="tcp/127.0.0.1:7447", agents={"a1": ["c-f1"]})
    >>> t.agents().cells, t.accepts_injections()
    ({'a1': ['c-f1']}, False)
    >>> ZenohTransport(listen="EP")
    Traceback (most recent call last):
    ...
    factory.network.transport.TransportError: listen: 'EP' is not a zenoh endpoint (expected <protocol>/<address>, \
e.g. tcp/127.0.0.1:7447 or unixsock-stream//tmp/f.sock)
    """

    name = "zenoh"
    description = "the bytes over Eclipse Zenoh; same digest"
    options_type = ZenohOptions
    options: ZenohOptions
    flags: ClassVar[Mapping[str, str]] = MappingProxyType(
        {
            "listen": "--zenoh-listen",
            "config_file": "--zenoh-config",
            "agents": "--agent",
            "agent_connect_s": "--agent-wait",
        }
    )

    def open(self, sim: Simulation, network: PlantNetwork, run: str) -> ZenohBus:
        return ZenohBus(sim, network, run, self.options)

    def accepts_injections(self) -> bool:
        return self.options.allow_inject

    def agents(self) -> AgentRequest | None:
        if not self.options.agents:
            return None
        return AgentRequest(self.options.agents, self.options.agent_connect_s)

    def check_campaign(self) -> None:
        """A campaign's runs each listen on a private socket of their own, with no injection
        and no agents (nobody watches a replication)."""
        for option in ("listen", "allow_inject", "agents"):
            if getattr(self.options, option):
                raise TransportError("a campaign's replications cannot use it (leave it out)", option)

    # -- the command line ----------------------------------------------------
    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--zenoh-listen",
            metavar="ENDPOINT",
            default=None,
            help="endpoint the zenoh hub listens on (default: a private unix socket), e.g. tcp/127.0.0.1:7447",
        )
        parser.add_argument(
            "--zenoh-config", metavar="FILE", default=None, help="a zenoh configuration file for the hub"
        )
        parser.add_argument("--allow-inject", action="store_true", help="apply faults published with `factory inject`")
        parser.add_argument(
            "--agent",
            dest="agents",
            action="append",
            default=[],
            metavar="NAME=CELL[,CELL...]",
            help="cell controllers run by the agent process NAME (`factory agent`; needs --bus zenoh and"
            " --zenoh-listen)",
        )
        parser.add_argument(
            "--agent-wait", type=float, default=60.0, metavar="S", help="seconds to wait for the agents to connect"
        )

    @classmethod
    def refuse_args(cls, args: argparse.Namespace) -> None:
        if args.zenoh_listen or args.zenoh_config or args.allow_inject:
            raise TransportError("--zenoh-listen, --zenoh-config and --allow-inject need --bus zenoh")
        if _agents_arg(args.agents):
            raise TransportError(_AGENTS_NEED)

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> ZenohTransport:
        if args.zenoh_listen is not None:
            _check_option(cls, "listen", args.zenoh_listen)
        agents = _agents_arg(args.agents)
        if agents and not args.zenoh_listen:
            raise TransportError(_AGENTS_NEED)
        try:
            return cls(
                listen=args.zenoh_listen,
                config_file=args.zenoh_config,
                allow_inject=args.allow_inject,
                agents=agents,
                agent_connect_s=args.agent_wait,
            )
        except TransportError as exc:
            raise TransportError(exc.message, cls.flag(exc.option)) from None


_AGENTS_NEED = "--agent needs --bus zenoh and --zenoh-listen ENDPOINT (the agents connect there)"


def _check_option(cls: type[Transport], option: str, value: Any) -> None:
    try:
        cls(**{option: value})
    except TransportError as exc:
        raise TransportError(exc.message, cls.flag(option)) from None


def _agents_arg(values: list[str]) -> dict[str, list[str]]:
    """``--agent NAME=CELL[,CELL...]`` values as agent name -> cells."""
    agents: dict[str, list[str]] = {}
    for value in values:
        name, sep, cells = value.partition("=")
        names = [c.strip() for c in cells.split(",") if c.strip()]
        if not sep or not name or not names:
            raise TransportError(f"got {value!r} (expected NAME=CELL[,CELL...])", "--agent")
        if name in agents:
            raise TransportError(f"agent {name!r} is given twice", "--agent")
        agents[name] = names
    return agents

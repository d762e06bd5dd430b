"""Kernel-agent channels over zenoh, with presence from liveliness tokens.

An agent process (``factory agent``) connects a client session to the kernel's
zenoh hub (the :class:`~factory.network.zenoh_bus.ZenohBus` router). Agent
``<name>`` receives the kernel's requests on ``factory/@agent/<name>/k2a`` and
answers on ``factory/@agent/<name>/a2k`` (reliable, congestion control *block*:
nothing is dropped). The kernel polls a zenoh FIFO channel for the answers (its
interpreter is busy with the simulation; a Python callback per answer would have
to fight it for the interpreter, which cost more than half the wall time); the
agent, idle between requests, takes them from a callback (polling there would
wake it late). Presence is zenoh liveliness:

* the agent declares the token ``factory/@agent/<name>/alive/agent`` when it
  connects, and ``factory/@agent/<name>/alive/<controller>`` for each controller
  it runs; when its process dies the tokens vanish;
* the kernel declares ``factory/@kernel/<hub id>``; an agent whose kernel
  vanishes stops.

:class:`AgentHub` is the kernel's end (one per run, on the hub session);
:func:`connect_agent` the agent's. Both implement the
:class:`~factory.cim.agent.Channel` protocol: ``send(bytes)`` and
``recv(timeout_s) -> bytes | None`` (``None``: the peer vanished or was silent).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from typing import Any

__all__ = ["AGENT_KEY", "AgentChannel", "AgentHub", "KernelChannel", "connect_agent"]

log = logging.getLogger(__name__)

#: Key prefix of agent ``<name>``: ``factory/@agent/<name>``.
AGENT_KEY = "factory/@agent/{name}"
_GONE = None  # queued when the peer's liveliness token vanishes
_SPIN_S = 0.002  # wall seconds the kernel polls for an agent's answer before sleeping between polls


class KernelChannel:
    """The kernel's channel to one agent (made by :meth:`AgentHub.channel`).

    The agent's answers wait in a zenoh FIFO channel that :meth:`recv` polls (the
    kernel's interpreter is busy with the simulation: a Python callback per answer
    would have to fight it for the interpreter); :attr:`gone` is set when the
    agent's liveliness token vanishes.
    """

    def __init__(self, hub: AgentHub, name: str) -> None:
        import zenoh

        self.hub = hub
        self.name = name
        self.gone = threading.Event()
        prefix = AGENT_KEY.format(name=name)
        self._pub = hub.session.declare_publisher(f"{prefix}/k2a", congestion_control=hub.block)
        self._sub = hub.session.declare_subscriber(f"{prefix}/a2k", zenoh.handlers.FifoChannel(1 << 16))

    def send(self, data: bytes) -> None:
        self._pub.put(data)

    def recv(self, timeout_s: float) -> bytes | None:
        now = time.monotonic()
        deadline, spin_until = now + timeout_s, now + _SPIN_S
        pause = 0.0
        while True:
            sample = self._sub.try_recv()
            if sample is not None:
                return bytes(sample.payload.to_bytes())
            if self.gone.is_set():
                return None
            now = time.monotonic()
            if now > deadline:
                log.warning("agent %s sent nothing for %g s", self.name, timeout_s)
                return None
            if now > spin_until:
                pause = min(0.0005, pause * 2 or 2e-5)
                time.sleep(pause)

    def close(self) -> None:
        self._pub.undeclare()
        self._sub.undeclare()


class AgentHub:
    """The kernel's end of the agents' channels, on ``session`` (the zenoh hub).

    Args:
        session: an open zenoh session (the bus's hub).
        kernel_id: names the kernel's liveliness token.
    """

    def __init__(self, session: Any, kernel_id: str) -> None:
        import zenoh

        self.session = session
        self.block = zenoh.CongestionControl.BLOCK
        self._delete = zenoh.SampleKind.DELETE
        self.channels: dict[str, KernelChannel] = {}
        self.present: set[str] = set()
        self.vanished: set[str] = set()
        self._cv = threading.Condition()
        self._token = session.liveliness().declare_token(f"factory/@kernel/{kernel_id}")
        self._alive = session.liveliness().declare_subscriber("factory/@agent/*/alive/*", self._presence, history=True)

    @staticmethod
    def _agent(key: Any) -> str:
        return str(key).split("/")[2]

    def _presence(self, sample: Any) -> None:
        name = self._agent(sample.key_expr)
        with self._cv:
            if sample.kind == self._delete:
                if name in self.present:
                    self.vanished.add(name)
                    channel = self.channels.get(name)
                    if channel is not None:
                        channel.gone.set()
            else:
                self.present.add(name)
            self._cv.notify_all()

    def channel(self, name: str) -> KernelChannel:
        """The channel to agent ``name`` (made once)."""
        ch = self.channels.get(name)
        if ch is None:
            ch = self.channels[name] = KernelChannel(self, name)
        return ch

    def wait_for(self, names: list[str], timeout_s: float) -> None:
        """Wait until every agent of ``names`` is connected; raises ``TimeoutError`` naming
        those that are not after ``timeout_s`` wall-clock seconds."""
        deadline = time.monotonic() + timeout_s
        with self._cv:
            while True:
                missing = sorted(set(names) - self.present)
                if not missing:
                    return
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"agent(s) {', '.join(missing)} did not connect within {timeout_s:g} s")
                self._cv.wait(left)

    def wait_gone(self, names: list[str], timeout_s: float) -> bool:
        """Wait until the agents of ``names`` have left (their tokens vanished); False if
        some are still there after ``timeout_s`` wall-clock seconds."""
        deadline = time.monotonic() + timeout_s
        with self._cv:
            while not set(names) <= self.vanished:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(left)
        return True

    def close(self) -> None:
        """Undeclare everything (the session stays the bus's)."""
        for ch in self.channels.values():
            ch.close()
        for thing in (self._alive, self._token):
            try:
                thing.undeclare()
            except Exception:  # pragma: no cover - closing anyway
                log.debug("agent hub: undeclare failed", exc_info=True)


class AgentChannel:
    """The agent's end: a client session to the kernel's hub (see :func:`connect_agent`)."""

    def __init__(self, session: Any, name: str) -> None:
        import zenoh

        self.session = session
        self.name = name
        self.inbox: queue.Queue[bytes | None] = queue.Queue()
        prefix = AGENT_KEY.format(name=name)
        self._prefix = prefix
        self._delete = zenoh.SampleKind.DELETE
        self._kernels: set[str] = set()
        self._sub = session.declare_subscriber(f"{prefix}/k2a", lambda s: self.inbox.put(s.payload.to_bytes()))
        self._pub = session.declare_publisher(f"{prefix}/a2k", congestion_control=zenoh.CongestionControl.BLOCK)
        self._kernel = session.liveliness().declare_subscriber("factory/@kernel/*", self._presence, history=True)
        self._tokens = [session.liveliness().declare_token(f"{prefix}/alive/agent")]

    def _presence(self, sample: Any) -> None:
        if sample.kind == self._delete:
            self.inbox.put(_GONE)

    def declare(self, controller: str) -> None:
        """Declare the liveliness token of a controller this agent runs (``cim/c-f1`` -> ``c-f1``)."""
        leaf = controller.rsplit("/", 1)[-1]
        self._tokens.append(self.session.liveliness().declare_token(f"{self._prefix}/alive/{leaf}"))

    def send(self, data: bytes) -> None:
        self._pub.put(data)

    def recv(self, timeout_s: float) -> bytes | None:
        try:
            data = self.inbox.get(timeout=timeout_s)
        except queue.Empty:
            return None
        return None if data is _GONE else data

    def close(self) -> None:
        """Undeclare everything and close the session."""
        for thing in (*self._tokens, self._sub, self._pub, self._kernel):
            try:
                thing.undeclare()
            except Exception:  # pragma: no cover - closing anyway
                log.debug("agent: undeclare failed", exc_info=True)
        self.session.close()


def connect_agent(endpoint: str, name: str, wait_s: float = 30.0) -> AgentChannel:
    """Connect agent ``name`` to the kernel's hub at ``endpoint`` (a client session, no
    scouting), trying again for up to ``wait_s`` wall-clock seconds while there is no hub
    there yet (an agent may be started before its run); then the last error is raised."""
    import zenoh

    from .zenoh_bus import client_config

    deadline = time.monotonic() + wait_s
    while True:
        try:
            session = zenoh.open(client_config(endpoint))
            break
        except Exception:
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.2)
    try:
        return AgentChannel(session, name)
    except BaseException:
        session.close()
        raise

"""An agent's window: its events and the inputs the kernel announced, in the kernel's order."""

from __future__ import annotations

import json
from collections import deque
from types import SimpleNamespace
from typing import Any

import pytest

from factory.cim.agent import AgentError, AgentSession
from factory.cim.remote import AgentLink
from factory.sim.simulation import Simulation


class ScriptedChannel:
    """Hands the session a fixed list of requests and keeps its replies."""

    def __init__(self, requests: list[dict[str, Any]]) -> None:
        self.requests = deque(json.dumps(r).encode() for r in requests)
        self.replies: list[dict[str, Any]] = []

    def send(self, data: bytes) -> None:
        self.replies.append(json.loads(data))

    def recv(self, timeout_s: float) -> bytes | None:
        return self.requests.popleft() if self.requests else None


def _session(requests: list[dict[str, Any]]) -> tuple[AgentSession, ScriptedChannel, list[tuple[float, str]]]:
    channel = ScriptedChannel(requests)
    session = AgentSession(channel, build=lambda hello, env: (None, {}))
    env = session.env
    seen: list[tuple[float, str]] = []

    def receive(message: dict[str, Any]) -> None:
        seen.append((env.now, message["op"]))
        if message["op"] == "x1":  # a zero-delay event: after the whole admission of the instant
            env.timeout(0).callbacks.append(lambda _: seen.append((env.now, "after-x1")))

    session.computers = {"c": SimpleNamespace(io=SimpleNamespace(receive=receive))}
    env.timeout(1.0).callbacks.append(lambda _: seen.append((env.now, "ev1")))
    env.effects.clear()
    return session, channel, seen


def test_events_come_before_the_inputs_of_their_instant_and_inputs_go_in_source_order() -> None:
    inputs = [
        [1.0, "io/b", 0, "b", ["c", {"op": "x2"}]],
        [1.0, "io/a", 5, "b", ["c", {"op": "x1"}]],
        [0.5, "io/z", 0, "b", ["c", {"op": "x0"}]],
        [2.0, "io/a", 6, "b", ["c", {"op": "x3"}]],
    ]
    session, channel, seen = _session(
        [
            {"op": "window", "t": 0.5, "end": 1.5, "inputs": inputs},
            {"op": "window", "t": 2.0, "end": 3.0, "inputs": []},
            {"op": "bye", "t": 3.0},
        ]
    )
    assert session.serve() == 0
    assert seen == [(0.5, "x0"), (1.0, "ev1"), (1.0, "x1"), (1.0, "x2"), (1.0, "after-x1"), (2.0, "x3")]
    first, second = (r["ret"] for r in channel.replies)
    assert [seg[:-1] for seg in first] == [["i", "io/z", 0], ["g", 1.0], ["i", "io/a", 5], ["i", "io/b", 0], ["g", 1.0]]
    # the zero-delay event scheduled while admitting x1 is an effect of x1's segment (the kernel
    # schedules its ghost there, so it comes after x2 there too)
    assert first[2][-1] == [["s", 1.0, 1]]
    assert [seg[:-1] for seg in second] == [["i", "io/a", 6]]


def test_an_input_before_the_agents_clock_is_a_protocol_error() -> None:
    session, channel, _ = _session(
        [
            {"op": "window", "t": 0.0, "end": 1.5, "inputs": []},
            {"op": "window", "t": 1.5, "end": 2.0, "inputs": [[0.5, "io/a", 0, "b", ["c", {"op": "x0"}]]]},
        ]
    )
    assert session.serve() == 1
    assert channel.replies[-1]["op"] == "error" and "before the agent's clock" in channel.replies[-1]["error"]


def test_the_kernel_refuses_a_segment_out_of_order() -> None:
    link = AgentLink(Simulation(), "a", ScriptedChannel([]), windowed=True)
    link.segments.extend([["i", "io/a", 1, []], ["g", 0.0, []]])
    with pytest.raises(AgentError, match="desynchronised"):
        link.replay("g", 0.0)

"""Messages over Eclipse Zenoh: same digest as the local bus, safe defaults, watching,
injection from outside, journal replay. Unix sockets only, a fresh endpoint per test."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import psutil
import pytest

import factory
from factory.faults.live import LiveFaultOptions
from factory.network.messages import CustomerOrder, decode
from factory.network.zenoh_bus import ZenohBus, ZenohTransport, frame, private_endpoint, unframe
from factory.network.zenoh_tools import inject, watch

ROOT = Path(__file__).resolve().parents[2]
BANDIT = ROOT / "scenarios" / "bandit.toml"
FLEX = ROOT / "scenarios" / "flexible_cell.toml"


@pytest.mark.timeout(240)
@pytest.mark.parametrize(("scenario", "until"), [(FLEX, "8h"), (BANDIT, "2h")])
def test_a_zenoh_run_has_the_digest_of_the_local_run(scenario: Path, until: str) -> None:
    local = factory.run(scenario, until=until, events="none")
    buses: list[Any] = []
    over = factory.run(scenario, until=until, events="none", bus="zenoh", on_model=lambda m: buses.append(m.bus))
    assert over.digest() == local.digest()
    assert over.kpis["messages_sent"] == local.kpis["messages_sent"] > 100
    # every message went over zenoh, each in a put of its own
    bus = buses[0]
    assert bus.n_published == bus.n_puts >= over.kpis["messages_sent"]
    pd_cols = ["seq", "source", "dest", "type", "sent_s", "delivered_s", "status"]
    assert over.messages[pd_cols].equals(local.messages[pd_cols])


@pytest.mark.timeout(120)
def test_receivers_are_fed_only_by_what_zenoh_delivers(monkeypatch: pytest.MonkeyPatch) -> None:
    """Remove what the zenoh sessions deliver and the run fails: nothing takes a local shortcut."""
    monkeypatch.setattr(ZenohBus, "_received", lambda self, sample: None)
    with pytest.raises(RuntimeError, match=r"did not arrive within 0\.5 s"):
        factory.run(FLEX, until="1h", warmup="0s", bus=ZenohTransport(wait_s=0.5))


def test_a_batch_unframes_into_the_messages_it_was_framed_from() -> None:
    keys = [f"cells/R{i:02d}\x1f{i * 7}" for i in range(5)]
    payloads = [b'{"body":{"x":"a\\u001eb"},"type":"t","v":1}', b"{}", b'{"a":[1,2]}', b'"\xc3\xa9"', b"[]"]
    puts = frame(keys, payloads)
    assert len(puts) == 1  # one put for the five
    got = unframe(puts[0][0], puts[0][1].encode())
    assert got == [((f"cells/R{i:02d}", i * 7), payloads[i]) for i in range(5)]
    # bytes that hold the separator (not canonical JSON) go one message per put, unchanged
    odd = [b"x\x1ey", b"z"]
    puts = frame(keys[:2], odd)
    assert [unframe(p, a.encode()) for p, a in puts] == [[(("cells/R00", 0), odd[0])], [(("cells/R01", 7), odd[1])]]
    with pytest.raises(ValueError):
        unframe(b"a\x1eb\x1ec", b"s\x1f1\x1fs\x1f2")  # three messages, two keys
    with pytest.raises(ValueError):
        unframe(b"a", b"s\x1fone")
    # canonical JSON escapes control characters: a message's bytes never hold the separator
    order = CustomerOrder(order_id="O\x1e1", variant="v\x1f", options=(), placed_s=0.0, due_s=1.0)
    assert b"\x1e" not in order.encode() and decode(order.encode()) == order


@pytest.mark.timeout(120)
def test_the_default_endpoint_is_a_private_unix_socket_and_nothing_listens_on_the_network() -> None:
    ep = private_endpoint()
    path = ep.removeprefix("unixsock-stream/")
    assert ep.startswith("unixsock-stream/") and len(path.encode()) < 108
    me = psutil.Process()
    before = {c.laddr for c in me.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN}
    seen: list[Any] = []

    def look(model: Any) -> None:
        seen.append(model.bus.listening_on())
        listening = {c.laddr for c in me.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN}
        seen.append(listening - before)

    factory.run(FLEX, until="10m", warmup="0s", bus="zenoh", on_model=look)
    assert str(seen[0]).startswith("unixsock-stream/") and seen[1] == set()


def _paced_run(endpoint: str, result: dict[str, Any], **kw: Any) -> threading.Thread:
    def go() -> None:
        try:
            live = LiveFaultOptions(pace=kw.pop("pace"))
            result["res"] = factory.run(
                BANDIT, bus=ZenohTransport(listen=endpoint, **kw.pop("opts", {})), live=live, **kw
            )
        except BaseException as exc:  # pragma: no cover - reported by the test
            result["error"] = exc

    t = threading.Thread(target=go, daemon=True)
    t.start()
    return t


def _wait_for_socket(endpoint: str, timeout_s: float = 20.0) -> None:
    path = endpoint.removeprefix("unixsock-stream/")
    deadline = time.monotonic() + timeout_s
    while not os.path.exists(path):
        assert time.monotonic() < deadline, "the hub never listened"
        time.sleep(0.02)
    time.sleep(0.3)


class _Lines:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def write(self, text: str) -> int:
        self.lines.append(text)
        return len(text)


@pytest.mark.timeout(180)
def test_a_watcher_sees_every_delivery_after_it_joined() -> None:
    endpoint = private_endpoint()
    result: dict[str, Any] = {}
    t = _paced_run(endpoint, result, until="2h", warmup="0s", pace=1800.0, events="none")
    _wait_for_socket(endpoint)
    out = _Lines()
    stats = watch(endpoint, "factory/**", out, timeout_s=3.0)
    t.join(60)
    assert "error" not in result, result.get("error")
    res = result["res"]
    lines = [json.loads(x) for x in out.lines]
    assert stats.missed == 0 and len(lines) > 1000
    first = lines[0]["t_s"]
    m = res.messages
    after = m[(m["status"] == "delivered") & (m["delivered_s"] >= first)]
    # every line published reached the watcher (running numbers 1..n without a gap), and
    # they are every delivery from the first one on (publishing starts when the watcher
    # is matched, so at the first instant some may come before it)
    assert [x["n"] for x in lines] == list(range(1, len(lines) + 1))
    at_first = int((after["delivered_s"] == first).sum())
    assert len(after) - at_first < len(lines) <= len(after)
    assert {x["type"] for x in lines} == set(after["type"])
    assert all(x["key"].startswith("factory/bandit/") for x in lines)


@pytest.mark.timeout(180)
def test_a_stalled_watcher_loses_lines_but_not_the_run() -> None:
    endpoint = private_endpoint()
    result: dict[str, Any] = {}
    t = _paced_run(endpoint, result, until="1h", warmup="0s", pace=1200.0, events="none")
    _wait_for_socket(endpoint)
    stats = watch(endpoint, "factory/**", _Lines(), timeout_s=2.0, ring=8, stall_s=0.01)
    t.join(60)
    assert "error" not in result, result.get("error")
    assert stats.missed > 0  # the ring buffer dropped what the slow watcher could not take
    local = factory.run(BANDIT, until="1h", warmup="0s", events="none")
    assert result["res"].digest() == local.digest()


@pytest.mark.timeout(240)
def test_injections_are_validated_applied_journaled_and_replayed(tmp_path: Path) -> None:
    endpoint = private_endpoint()
    result: dict[str, Any] = {}
    t = _paced_run(endpoint, result, until="1h", warmup="0s", pace=300.0, opts={"allow_inject": True})
    _wait_for_socket(endpoint)
    inject(endpoint, {"kind": "station-breakdown", "target": "cells/R01", "duration": "10m"}, settle_s=0.3)
    for bad in (
        {"kind": "station-fire", "target": "cells/R01", "duration": "1m"},
        {"kind": "station-breakdown", "target": "cells/nowhere", "duration": "1m"},
        {"kind": "station-breakdown", "target": "cells/R01", "duration": "1m", "at": "2h"},
    ):
        inject(endpoint, bad, settle_s=0.1)
    import zenoh

    from factory.network.zenoh_tools import client_config  # garbage bytes, not even JSON

    with zenoh.open(client_config(endpoint)) as s:
        time.sleep(0.2)
        s.put("factory/bandit/@inject", b"\xff not json")
        time.sleep(0.2)
    t.join(60)
    assert "error" not in result, result.get("error")
    live = result["res"]
    assert live.kpis["injections_applied"] == 1 and live.kpis["injections_malformed"] == 4
    assert len(live.faults) == 1 and live.faults["target"].iloc[0] == "cells/R01"
    live.save(tmp_path / "live")
    journal = tmp_path / "live" / "injections.jsonl"
    replay = factory.run(BANDIT, until="1h", warmup="0s", live=LiveFaultOptions(replay=journal))
    assert replay.digest() == live.digest()
    plain = factory.run(BANDIT, until="1h", warmup="0s")
    assert plain.digest() != live.digest()


@pytest.mark.timeout(180)
def test_without_allow_inject_injections_are_refused() -> None:
    endpoint = private_endpoint()
    result: dict[str, Any] = {}
    t = _paced_run(endpoint, result, until="30m", warmup="0s", pace=300.0, events="none")
    _wait_for_socket(endpoint)
    inject(endpoint, {"kind": "station-breakdown", "target": "cells/R01", "duration": "10m"}, settle_s=0.3)
    t.join(60)
    assert "error" not in result, result.get("error")
    res = result["res"]
    assert res.kpis["injections_refused"] == 1 and res.faults.empty
    assert res.digest() == factory.run(BANDIT, until="30m", warmup="0s", events="none").digest()


@pytest.mark.timeout(120)
def test_the_command_exits_cleanly_and_on_ctrl_c(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "factory", "run", str(FLEX), "--until", "2h", "--bus", "zenoh", "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=90, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert "listening on unixsock-stream/" in done.stderr
    slow = subprocess.Popen([*cmd[:-1], "--until", "8h", "--pace", "60"], stderr=subprocess.PIPE, text=True, cwd=ROOT)
    assert slow.stderr is not None
    # interrupt the run itself (not the start-up, which takes seconds on a busy machine)
    assert "listening on" in slow.stderr.readline()
    time.sleep(0.5)
    slow.send_signal(signal.SIGINT)
    assert slow.wait(timeout=30) == 130
    assert "interrupted: nothing was written" in slow.stderr.read()

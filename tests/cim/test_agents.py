"""Cell controllers in agent processes (`factory agent`): the same digest as the
single-process run, presence (a killed agent is noticed), clear errors.
Unix sockets only, a fresh endpoint per test, real agent processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import factory
from factory.cli import main
from factory.faults.live import JOURNAL_FORMAT, LiveFaultOptions
from factory.network.zenoh_bus import ZenohTransport, private_endpoint

ROOT = Path(__file__).resolve().parents[2]
BANDIT = ROOT / "scenarios" / "bandit.toml"
#: Crashes of every HP controller about every 20 minutes: the agents' own crash processes,
#: restarts, resends and device stops all take part.
CRASHY = ["templates.hp.crashes.ttf.mean=20m"]
#: ... and a crash injected by the kernel's fault framework into a controller an agent runs.
FAULTS = [{"kind": "computer-crash", "target": "cim/c-f1", "at": "25m", "duration": "3m"}]
AGENTS = {"a1": ["c-asrs", "c-f1", "c-f2"], "a2": ["c-b1", "c-m1", "c-pack"]}


def _agent(endpoint: str, name: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "factory", "agent", "--connect", endpoint, "--name", name],
        cwd=ROOT,
        stderr=subprocess.PIPE,
    )


@pytest.mark.timeout(240)
def test_the_bandit_line_with_two_agent_processes_has_the_single_process_digest() -> None:
    local = factory.run(BANDIT, until="1h", warmup="0s", overrides=CRASHY, faults=FAULTS, events="none")
    endpoint = private_endpoint()
    procs = {name: _agent(endpoint, name) for name in AGENTS}
    kinds: dict[str, str] = {}
    try:
        res = factory.run(
            BANDIT,
            until="1h",
            warmup="0s",
            overrides=CRASHY,
            faults=FAULTS,
            events="none",
            bus=ZenohTransport(listen=endpoint, agents=AGENTS),
            on_model=lambda m: kinds.update({n: type(c).__name__ for n, c in m.computers.items()}),
        )
        codes = {name: p.wait(timeout=30) for name, p in procs.items()}
    finally:
        for p in procs.values():
            p.kill()
    assert codes == {"a1": 0, "a2": 0}
    # the kernel ran none of those controllers: stand-ins took their place
    remote = sorted(n for names in AGENTS.values() for n in names)
    assert sorted(n for n, k in kinds.items() if k == "RemoteComputer") == remote
    assert res.digest() == local.digest()
    assert res.events_processed == local.events_processed
    cols = ["seq", "source", "dest", "type", "sent_s", "delivered_s", "status"]
    assert res.messages[cols].equals(local.messages[cols])
    # what the agents' controllers counted is what the single-process controllers counted
    mine = res.computers.set_index("computer").loc[remote]
    theirs = local.computers.set_index("computer").loc[remote]
    stats = ["crashes", "down_s", "retries", "given_up", "resent", "duplicates", "units", "downloads"]
    assert mine[stats].equals(theirs[stats])
    assert (mine.loc[["c-asrs", "c-f1", "c-f2", "c-m1"], "units"] > 0).all() and mine.loc["c-f1", "crashes"] >= 2
    assert dict(mine["agent"]) == {n: a for a, names in AGENTS.items() for n in names}
    assert local.kpis["faults_injected"] == res.kpis["faults_injected"] == 1
    assert res.kpis["agents"] == 2 and res.kpis["agents_lost"] == 0


#: The six controllers with a 1 ms fieldbus: the agents then run them in windows of 0.5 ms
#: (the areas' LAN latency, the last hop of every message to them).
FIELDBUS = [f"computers.{n}.io_latency=1ms" for names in AGENTS.values() for n in names]


def _journal(path: Path, faults: list[dict[str, object]]) -> Path:
    lines = [{"journal": JOURNAL_FORMAT, "poll_s": 60.0}]
    lines += [{"t_s": 60.0 * k, "k": k, "fault": f} for k, f in enumerate(faults, 1)]
    path.write_text("".join(json.dumps(line) + "\n" for line in lines), encoding="utf-8")
    return path


@pytest.mark.timeout(240)
def test_agents_in_windows_have_the_single_process_digest(tmp_path: Path) -> None:
    overrides = CRASHY + FIELDBUS
    # the same poll process in both runs; in the agent run its one injection, a crash of a
    # controller an agent runs, is refused (the kernel cannot reach into an agent's window)
    quiet = _journal(tmp_path / "quiet.jsonl", [])
    refused = _journal(tmp_path / "refused.jsonl", [{"kind": "computer-crash", "target": "cim/c-f1", "duration": 60}])
    local = factory.run(
        BANDIT, until="1h", warmup="0s", overrides=overrides, events="none", live=LiveFaultOptions(replay=quiet)
    )
    endpoint = private_endpoint()
    procs = {name: _agent(endpoint, name) for name in AGENTS}
    try:
        res = factory.run(
            BANDIT,
            until="1h",
            warmup="0s",
            overrides=overrides,
            events="none",
            bus=ZenohTransport(listen=endpoint, agents=AGENTS),
            live=LiveFaultOptions(replay=refused),
        )
        codes = {name: p.wait(timeout=30) for name, p in procs.items()}
    finally:
        for p in procs.values():
            p.kill()
    assert codes == {"a1": 0, "a2": 0}
    assert res.kpis["agent_window_s"] == 0.0005
    # windows jump from event to event: a few thousand, not the 7.2 million ticks of 0.5 ms in 1 h
    assert 100 < res.kpis["agent_windows"] < 20_000
    assert res.kpis["injections_target_refused"] == 1 and res.kpis["injections_applied"] == 0
    assert res.digest() == local.digest()
    # a message to a controller an agent runs is announced when it starts its last hop, so
    # it goes hop by hop (one kernel event per hop) where the local run delivers it with one
    # timer (network/links.py): the same times (the messages below), more kernel events
    assert res.events_processed > local.events_processed
    cols = ["seq", "source", "dest", "type", "sent_s", "delivered_s", "status"]
    assert res.messages[cols].equals(local.messages[cols])
    remote = sorted(n for names in AGENTS.values() for n in names)
    mine = res.computers.set_index("computer").loc[remote]
    theirs = local.computers.set_index("computer").loc[remote]
    stats = ["crashes", "down_s", "retries", "given_up", "resent", "duplicates", "units", "downloads"]
    assert mine[stats].equals(theirs[stats])
    assert (mine.loc[["c-asrs", "c-f1", "c-f2", "c-m1"], "units"] > 0).all() and mine.loc["c-f1", "crashes"] >= 2
    # and the fieldbus really changed the run: without it, it is another one
    assert local.digest() != factory.run(BANDIT, until="1h", warmup="0s", overrides=CRASHY, events="none").digest()


@pytest.mark.timeout(120)
def test_a_fieldbus_controller_next_to_one_without_runs_in_lock_step_with_the_same_digest() -> None:
    # c-f1 has a fieldbus, c-f2 none: no window is wider than zero, so the agent runs in
    # lock-step and c-f1's fieldbus messages reach it as requests at their instants
    overrides = [*CRASHY, "computers.c-f1.io_latency=1ms"]
    local = factory.run(BANDIT, until="20m", warmup="0s", overrides=overrides, events="none")
    endpoint = private_endpoint()
    proc = _agent(endpoint, "front")
    try:
        res = factory.run(
            BANDIT,
            until="20m",
            warmup="0s",
            overrides=overrides,
            events="none",
            bus=ZenohTransport(listen=endpoint, agents={"front": ["c-f1", "c-f2"]}),
        )
        assert proc.wait(timeout=30) == 0
    finally:
        proc.kill()
    assert res.kpis["agent_window_s"] == 0.0 and res.kpis["agent_windows"] == 0
    assert res.digest() == local.digest() and res.events_processed == local.events_processed


def test_a_fault_into_a_controller_an_agent_runs_in_windows_is_refused_before_the_run() -> None:
    with pytest.raises(ValueError, match=r"faults\[0\]\.target: 'cim/c-f\*' hits cim/c-f1, which agent 'a1' runs"):
        factory.run(
            BANDIT,
            until="10m",
            warmup="0s",
            overrides=FIELDBUS,
            faults=[{"kind": "computer-crash", "target": "cim/c-f*", "at": "5m", "duration": 60}],
            bus=ZenohTransport(listen=private_endpoint(), agents=AGENTS, agent_connect_s=0.5),
        )


@pytest.mark.timeout(240)
@pytest.mark.parametrize("fieldbus", [False, True], ids=["lock-step", "windows"])
def test_a_killed_agent_is_noticed_its_controllers_crash_and_the_run_goes_on(fieldbus: bool) -> None:
    endpoint = private_endpoint()
    proc = _agent(endpoint, "front")
    killed: list[float] = []

    def progress(now: float, until: float) -> None:
        if now >= 1200.0 and not killed:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
            killed.append(now)

    try:
        res = factory.run(
            BANDIT,
            until="1h",
            warmup="0s",
            events="full",
            bus=ZenohTransport(listen=endpoint, agents={"front": ["c-f1", "c-f2"]}),
            progress=progress,
            overrides=["computers.c-f1.io_latency=1ms", "computers.c-f2.io_latency=1ms"] if fieldbus else [],
        )
    finally:
        proc.kill()
    assert killed and proc.returncode == -signal.SIGKILL
    assert res.kpis["agents"] == 1 and res.kpis["agents_lost"] == 1
    ev = res.events
    gone = ev[ev["kind"] == "vanished"]
    assert sorted(gone["entity"]) == ["cim/c-f1", "cim/c-f2"]
    t_gone = float(gone["time_s"].min())
    assert t_gone >= killed[0]
    crash = ev[(ev["kind"] == "crash") & (ev["entity"] == "cim/c-f1")]
    assert list(crash["info"]) == ["agent vanished"] and float(crash["time_s"].iloc[0]) == t_gone
    alarms = ev[(ev["kind"] == "alarm") & (ev["entity"] == "cim/front")]
    assert {"controller-lost:cim/c-f1", "controller-lost:cim/c-f2"} <= set(alarms["info"])
    # the cells' robots stopped for good, booked as the controller's failure
    fails = ev[(ev["kind"] == "fail") & (ev["info"] == "controller:c-f1")]
    assert {e.rsplit("/", 1)[0] for e in fails["entity"]} == {"cells/R01", "cells/R02", "cells/R03"}
    row = res.computers.set_index("computer").loc["c-f1"]
    assert row["crashes"] == 1 and row["down_s"] == pytest.approx(3600.0 - t_gone)
    # the run went on to its horizon: the rest of the line kept working
    assert ev["time_s"].max() > 3000.0 and res.kpis["parts_out"] > 0


@pytest.mark.timeout(60)
def test_a_kernel_waits_for_its_agents_a_bounded_time() -> None:
    with pytest.raises(TimeoutError, match=r"agent\(s\) nobody did not connect within 0\.5 s"):
        factory.run(
            BANDIT,
            until="10m",
            warmup="0s",
            bus=ZenohTransport(listen=private_endpoint(), agents={"nobody": ["c-f1"]}, agent_connect_s=0.5),
        )


def test_a_listen_endpoint_that_is_not_one_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(BANDIT), "--bus", "zenoh", "--zenoh-listen", "EP"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --zenoh-listen: 'EP' is not a zenoh endpoint") and err.count("\n") == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--agent", "a1=c-f1"], "--agent needs --bus zenoh and --zenoh-listen ENDPOINT"),
        (["--bus", "zenoh", "--zenoh-listen", "tcp/127.0.0.1:9", "--agent", "a1"], "expected NAME=CELL[,CELL...]"),
        (
            ["--bus", "zenoh", "--zenoh-listen", "tcp/127.0.0.1:9", "--agent", "a1=nope"],
            "the scenario has no computer 'nope'",
        ),
        (["--bus", "zenoh", "--zenoh-listen", "tcp/127.0.0.1:9", "--agent", "a1=mes"], "'mes' is a mes computer"),
        (
            ["--bus", "zenoh", "--zenoh-listen", "tcp/127.0.0.1:9", "--agent", "a1=c-f1", "--agent", "a2=c-f1"],
            "'c-f1' is already run by agent 'a1'",
        ),
    ],
)
def test_bad_agent_arguments_are_one_line_and_exit_2(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", str(BANDIT), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and err.startswith("error: --agent")


@pytest.mark.timeout(60)
def test_an_agent_with_no_simulation_to_connect_to_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    endpoint = f"unixsock-stream//tmp/fz-none-{os.getpid()}.sock"
    assert main(["agent", "--connect", endpoint, "--name", "a1", "--wait", "0.5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --connect: cannot connect to") and err.count("\n") == 1


def test_an_agent_name_is_checked(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["agent", "--connect", "unixsock-stream//tmp/x.sock", "--name", "a/b"]) == 2
    assert "--name" in capsys.readouterr().err


@pytest.mark.timeout(120)
def test_an_agent_whose_kernel_dies_exits_1_instead_of_waiting() -> None:
    endpoint = private_endpoint()
    kernel = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "factory",
            "run",
            str(BANDIT),
            "--bus",
            "zenoh",
            "--zenoh-listen",
            endpoint,
            "--agent",
            "a1=c-f1",
            "--pace",
            "60",
            "--progress",
            "never",
        ],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    agent = _agent(endpoint, "a1")
    try:
        assert kernel.stderr is not None
        line = kernel.stderr.readline().decode()  # printed once the agent is connected and the run starts
        assert line.startswith("zenoh: run bandit listening on"), line
        time.sleep(1.0)
        assert agent.poll() is None  # serving the paced run
        kernel.send_signal(signal.SIGKILL)
        kernel.wait(timeout=30)
        assert agent.wait(timeout=60) == 1
        assert agent.stderr is not None and b"the kernel is gone" in agent.stderr.read()
    finally:
        kernel.kill()
        agent.kill()


def test_a_scenario_fault_into_a_windowed_agents_controller_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scn = tmp_path / "cell.toml"
    scn.write_text(
        '[scenario]\nname = "cell"\nuntil = "1h"\n'
        '[[sources]]\nname = "in"\npart = "w"\ninterarrival = "1s"\nto = "m1"\n'
        '[[stations]]\nname = "m1"\nprocess = "2s"\nto = "out"\n[[sinks]]\nname = "out"\n'
        "[network.areas.a]\n"
        '[[computers]]\nname = "c1"\nkind = "cell"\narea = "a"\ncontrols = ["m1"]\nio_latency = "1ms"\n'
        '[[faults]]\nkind = "computer-crash"\ntarget = "cim/c1"\nat = "10m"\nduration = "1m"\n',
        encoding="utf-8",
    )
    args = ["run", str(scn), "--bus", "zenoh", "--zenoh-listen", "tcp/127.0.0.1:9", "--agent", "a1=c1"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "faults[0].target: 'cim/c1' hits cim/c1, which agent 'a1' runs in windows" in err
    # without the fieldbus the agent runs in lock-step, where faults reach it: no such error
    # (the run then waits for its agent, which is not there)
    scn.write_text(scn.read_text(encoding="utf-8").replace('io_latency = "1ms"\n', ""), encoding="utf-8")
    args[5] = private_endpoint()
    assert main([*args, "--agent-wait", "0.2"]) == 1
    assert "did not connect" in capsys.readouterr().err

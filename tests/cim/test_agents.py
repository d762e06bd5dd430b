"""Cell controllers in agent processes (`factory agent`): the same digest as the
single-process run, presence (a killed agent is noticed), clear errors.
Unix sockets only, a fresh endpoint per test, real agent processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import factory
from factory.cli import main
from factory.network.zenoh_bus import ZenohOptions, private_endpoint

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
            bus="zenoh",
            zenoh=ZenohOptions(listen=endpoint),
            agents=AGENTS,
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


@pytest.mark.timeout(240)
def test_a_killed_agent_is_noticed_its_controllers_crash_and_the_run_goes_on() -> None:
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
            bus="zenoh",
            zenoh=ZenohOptions(listen=endpoint),
            agents={"front": ["c-f1", "c-f2"]},
            progress=progress,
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
            bus="zenoh",
            zenoh=ZenohOptions(listen=private_endpoint()),
            agents={"nobody": ["c-f1"]},
            agent_connect_s=0.5,
        )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--agent", "a1=c-f1"], "--agent needs --bus zenoh and --zenoh-listen ENDPOINT"),
        (["--bus", "zenoh", "--zenoh-listen", "EP", "--agent", "a1"], "expected NAME=CELL[,CELL...]"),
        (["--bus", "zenoh", "--zenoh-listen", "EP", "--agent", "a1=nope"], "the scenario has no computer 'nope'"),
        (["--bus", "zenoh", "--zenoh-listen", "EP", "--agent", "a1=mes"], "'mes' is a mes computer"),
        (
            ["--bus", "zenoh", "--zenoh-listen", "EP", "--agent", "a1=c-f1", "--agent", "a2=c-f1"],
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

"""Transports: names as shorthand, typed options, a new transport as a new class (in
``factory.run``, the ``run`` command and campaigns), and what campaigns refuse."""

from __future__ import annotations

import argparse
import pickle
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import factory
from factory.campaign import CampaignError, run_campaign
from factory.cli import main
from factory.config import Count
from factory.network import (
    TRANSPORTS,
    LocalBus,
    LocalTransport,
    Transport,
    TransportError,
    TransportOptions,
    ZenohTransport,
    register_transport,
    transport_of,
)
from factory.network.bus import Bus

ROOT = Path(__file__).resolve().parents[2]
FLEX = ROOT / "scenarios" / "flexible_cell.toml"


class TallyOptions(TransportOptions):
    """A test transport's option: a number every KPI of it carries."""

    tag: Count = 0


class TallyBus(LocalBus):
    """A local bus that counts what it carries (its own KPIs)."""

    def __init__(self, *args: Any, tag: int, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.tag = tag
        self.carried = 0

    def transport(self, *args: Any) -> None:
        self.carried += 1
        super().transport(*args)

    def kpis(self) -> dict[str, Any]:
        return {"tally_carried": self.carried, "tally_tag": self.tag}


class TallyTransport(Transport):
    name = "tally"
    description = "the plant network, counted"
    options_type = TallyOptions
    options: TallyOptions

    def open(self, sim: Any, network: Any, run: str) -> Bus:
        return TallyBus(sim, network, run=run, tag=self.options.tag)

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--tally-tag", type=int, default=None)

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> Transport:
        return cls() if args.tally_tag is None else cls(tag=args.tally_tag)

    @classmethod
    def refuse_args(cls, args: argparse.Namespace) -> None:
        if args.tally_tag is not None:
            raise TransportError("--tally-tag needs --bus tally")


@pytest.fixture
def tally() -> Iterator[type[TallyTransport]]:
    register_transport(TallyTransport)
    try:
        yield TallyTransport
    finally:
        del TRANSPORTS["tally"]


def test_a_name_is_the_registered_transport_with_its_default_options() -> None:
    assert list(TRANSPORTS)[:2] == ["local", "zenoh"]
    assert transport_of("local") == LocalTransport()
    assert transport_of("zenoh") == ZenohTransport() != ZenohTransport(allow_inject=True)
    assert transport_of(ZenohTransport(wait_s=5)).options.wait_s == 5.0
    with pytest.raises(ValueError, match=r"bus 'pigeon' is not available \(expected one of: local, zenoh\)"):
        transport_of("pigeon")
    with pytest.raises(ValueError, match="is not available"):
        factory.run(FLEX, until="1m", bus="pigeon")


@pytest.mark.parametrize(
    ("values", "option", "message"),
    [
        ({"listen": "EP"}, "listen", "'EP' is not a zenoh endpoint"),
        ({"wait_s": 0}, "wait_s", "expected a duration > 0"),
        ({"agent_connect_s": "soon"}, "agent_connect_s", "soon"),
        ({"allow_inject": "yes"}, "allow_inject", "bool"),
        ({"listn": "tcp/127.0.0.1:1"}, "listn", "unknown key (expected one of: agent_connect_s, agents, allow_inject"),
    ],
)
def test_options_are_validated_and_the_error_names_the_option(
    values: dict[str, Any], option: str, message: str
) -> None:
    with pytest.raises(TransportError) as err:
        ZenohTransport(**values)
    assert err.value.option == option and message in err.value.message
    assert str(err.value).startswith(f"{option}: ")


def test_a_transport_is_immutable_picklable_configuration() -> None:
    t = ZenohTransport(wait_s="1m", agents={"a1": ["c-f1"]}, listen="tcp/127.0.0.1:7447")
    again = pickle.loads(pickle.dumps(t))
    assert again == t and again.options.wait_s == 60.0 and hash(again) == hash(t)
    assert repr(t).startswith("ZenohTransport(") and "wait_s=60.0" in repr(t)
    agents = t.agents()
    assert agents is not None and agents.cells == {"a1": ["c-f1"]} and agents.connect_s == 60.0
    assert ZenohTransport().agents() is None and LocalTransport().agents() is None
    assert not LocalTransport().accepts_injections() and ZenohTransport(allow_inject=True).accepts_injections()
    with pytest.raises(TypeError):
        ZenohTransport(TallyOptions())


@pytest.mark.timeout(180)
def test_a_new_transport_is_a_new_class_for_run_the_command_and_campaigns(
    tally: type[TallyTransport], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    local = factory.run(FLEX, until="30m", warmup="0s", events="none")
    res = factory.run(FLEX, until="30m", warmup="0s", events="none", bus=tally(tag=7))
    # its bus carried every message, reported its own KPIs, and changed nothing else
    assert res.kpis["tally_carried"] == res.kpis["messages_sent"] == local.kpis["messages_sent"] > 10
    assert res.kpis["tally_tag"] == 7 and res.digest() == local.digest()
    assert factory.run(FLEX, until="30m", warmup="0s", events="none", bus="tally").kpis["tally_tag"] == 0
    # the run command offers its option, builds it from the flags and refuses them with another bus
    out = tmp_path / "out"
    args = ["run", str(FLEX), "--until", "30m", "--warmup", "0s", "--events", "none", "--out", str(out)]
    assert main([*args, "--bus", "tally", "--tally-tag", "3"]) == 0
    assert '"tally_tag": 3' in (out / "summary.json").read_text()
    capsys.readouterr()
    assert main([*args, "--tally-tag", "3"]) == 2
    assert capsys.readouterr().err == "error: --tally-tag needs --bus tally\n"
    # a campaign ships it to its replications
    camp = tmp_path / "c.toml"
    camp.write_text(
        f'[campaign]\nname = "t"\nscenario = "{FLEX.as_posix()}"\nreplications = 2\nuntil = "30m"\nwarmup = "0s"\n'
    )
    rows = run_campaign(camp, bus=tally(tag=5))
    assert list(rows["tally_tag"]) == [5, 5] and list(rows["tally_carried"]) == list(rows["messages_sent"])
    assert rows["digest"].iloc[0] == local.digest()


@pytest.mark.parametrize(
    ("bus", "message"),
    [
        (ZenohTransport(listen="tcp/127.0.0.1:7447"), "--bus: zenoh: listen: a campaign's replications cannot"),
        (ZenohTransport(allow_inject=True), "--bus: zenoh: allow_inject: a campaign's replications cannot"),
        (ZenohTransport(agents={"a1": ["c-f1"]}), "--bus: zenoh: agents: a campaign's replications cannot"),
        ("pigeon", "--bus: bus 'pigeon' is not available"),
    ],
)
def test_a_campaign_refuses_a_transport_it_cannot_use(bus: Any, message: str, tmp_path: Path) -> None:
    with pytest.raises(CampaignError) as err:
        run_campaign(tmp_path / "never-read.toml", bus=bus)
    assert str(err.value).startswith(message)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--zenoh-listen", "tcp/127.0.0.1:9"], "--zenoh-listen, --zenoh-config and --allow-inject need --bus zenoh"),
        (["--allow-inject"], "--zenoh-listen, --zenoh-config and --allow-inject need --bus zenoh"),
        (["--bus", "zenoh", "--agent-wait", "-1"], "--agent-wait: got -1.0 (expected a duration >= 0)"),
    ],
)
def test_transport_flags_are_checked_by_their_transport(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", str(FLEX), *args]) == 2
    assert capsys.readouterr().err == f"error: {message}\n"

"""Controllers in other processes: ``factory run --agent`` and ``factory agent``.

A run with ``agents={"a1": ["c-f1", "c-f2"], ...}`` (CLI: ``--agent a1=c-f1,c-f2``,
zenoh bus only) does not run those cell controllers itself: the agent process
``a1`` (``factory agent --connect ENDPOINT --name a1``) does, in its own SimPy
environment, connected to the run's zenoh hub. The kernel waits for every agent
to connect (their liveliness tokens), tells each what to build (the scenario
file, its overrides, the seed) and which controllers to run, and then drives
the one global schedule: see :mod:`factory.cim.agent` and
:mod:`factory.cim.remote`. The run has the same digest as the single-process
run of the same scenario and seed. An agent that dies during the run is noticed
(its tokens vanish): its controllers are marked crashed, the areas raise
``controller-lost``, and the run goes on.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from .cim.agent import AgentBus, AgentEnvironment, AgentError, AgentSession, EffectRecorder
from .cim.computers import CimContext, Computer, ComputerConfig
from .cim.remote import AgentLink, RemoteComputer
from .network.agent_channel import AgentHub, connect_agent
from .scenario.build import RemoteFactory, build, run_key
from .scenario.loader import load
from .scenario.schema import Scenario
from .sim.simulation import Simulation

__all__ = ["AgentPlan", "check_agents", "hello_of", "serve"]

log = logging.getLogger(__name__)

_NAME = re.compile(r"^[A-Za-z0-9_-]+$")


def check_agents(scn: Scenario, agents: Mapping[str, Sequence[str]]) -> dict[str, list[str]]:
    """``agents`` (agent name -> cell controller names) checked against ``scn``; raises
    ``ValueError`` with one line naming what is wrong."""
    kinds = {c.name: str(getattr(c, "kind", "")) for c in scn.computers}
    owner: dict[str, str] = {}
    plan: dict[str, list[str]] = {}
    for agent, names in agents.items():
        if not _NAME.match(agent):
            raise ValueError(f"agent name {agent!r}: use letters, digits, _ and - only")
        if not names:
            raise ValueError(f"agent {agent!r} runs no controller")
        for name in names:
            if name not in kinds:
                raise ValueError(f"agent {agent!r}: the scenario has no computer {name!r}")
            if kinds[name] != "cell":
                raise ValueError(f"agent {agent!r}: {name!r} is a {kinds[name]} computer; agents run cell controllers")
            if name in owner:
                raise ValueError(f"agent {agent!r}: {name!r} is already run by agent {owner[name]!r}")
            owner[name] = agent
        plan[agent] = sorted(names)
    return plan


@dataclass
class AgentPlan:
    """The kernel's side of a run with agents: the hub, a link per agent, the stand-ins' factories.

    Args:
        sim: the kernel's simulation.
        agents: agent name -> the cell controllers it runs (checked, see :func:`check_agents`).
        hello: what every agent is told to build (scenario path, overrides, seed, sha256, run).
        connect_s: wall-clock seconds to wait for the agents to connect.
        reply_s: wall-clock seconds to wait for an agent's answer before it counts as lost.
    """

    sim: Simulation
    agents: dict[str, list[str]]
    hello: dict[str, Any]
    connect_s: float = 60.0
    reply_s: float = 60.0
    links: dict[str, AgentLink] = field(default_factory=dict)
    hub: AgentHub | None = None

    def factories(self) -> dict[str, RemoteFactory]:
        """For :func:`~factory.scenario.build.build`: the stand-in maker of each remote computer."""
        out: dict[str, RemoteFactory] = {}
        for agent, names in self.agents.items():
            for name in names:
                out[name] = self._maker(agent)
        return out

    def _maker(self, agent: str) -> RemoteFactory:
        def make(sim: Simulation, config: ComputerConfig, ctx: CimContext) -> Computer:
            link = self._link(agent, ctx)
            return RemoteComputer(sim, config, ctx, link)

        return make

    def _link(self, agent: str, ctx: CimContext) -> AgentLink:
        link = self.links.get(agent)
        if link is None:
            if self.hub is None:
                session = getattr(ctx.bus, "hub", None)
                if session is None:
                    raise ValueError("agents need the zenoh bus (bus='zenoh')")
                self.hub = AgentHub(session, str(self.hello["run"]))
            link = AgentLink(self.sim, agent, self.hub.channel(agent), self.reply_s, before_first=self.greet)
            self.links[agent] = link
        return link

    def greet(self, link: AgentLink) -> None:
        """Before the first request to ``link``'s agent: wait for it to connect and tell it
        what to build."""
        assert self.hub is not None
        self.hub.wait_for([link.name], self.connect_s)
        answer = link.hello(self.hello)
        log.info("agent %s runs %s", link.name, ", ".join(answer.get("computers", [])))

    def lost(self) -> list[str]:
        """Agents whose process vanished during the run (sorted)."""
        return sorted(link.name for link in self.links.values() if link.lost_at is not None)

    def close(self) -> None:
        """Tell every agent the run is over; undeclare the hub's keys."""
        greeted = [link for link in self.links.values() if link.greeted and link.alive]
        for link in greeted:
            link.bye()
        if self.hub is not None:
            # let them go first, so none mistakes the kernel's leaving for a crash
            self.hub.wait_gone([link.name for link in greeted], 5.0)
            self.hub.close()


# -- the agent process ------------------------------------------------------------
def serve(
    endpoint: str,
    name: str,
    *,
    scenario: str | None = None,
    connect_s: float = 30.0,
    wait_s: float = 600.0,
    on_ready: Callable[[str, list[str]], None] | None = None,
) -> int:
    """Run agent ``name``: connect to the hub at ``endpoint`` and serve the kernel until
    the run ends (returns 0) or the kernel vanishes (returns 1).

    Args:
        scenario: the scenario file to build (default: the path the kernel names; it
            must have the same sha256 as the kernel's).
        connect_s: wall-clock seconds to keep trying to connect (the run may not be up yet).
        wait_s: wall-clock seconds to wait for the kernel's next request.
        on_ready: called with the run's key and the controllers it runs once it has built
            the model.
    """
    channel = connect_agent(endpoint, name, connect_s)
    try:

        def make(hello: dict[str, Any], env: AgentEnvironment) -> tuple[Any, dict[str, Any]]:
            path = scenario or str(hello["scenario"])
            scn = load(path, list(hello.get("overrides", [])))
            if scn.sha256 != hello["sha256"]:
                raise AgentError(f"{path}: not the kernel's scenario file (sha256 differs)")
            sim = Simulation(int(hello["seed"]), events="none", env=env)
            sim.recorder = EffectRecorder(env)
            bus = AgentBus(env, sim, run=str(hello["run"]))
            model = build(scn, sim, bus=bus, start=False)
            for comp in hello["computers"]:
                channel.declare(f"cim/{comp}")
            if on_ready is not None:
                on_ready(str(hello["run"]), list(hello["computers"]))
            return model, model.computers

        session = AgentSession(channel, make)
        session.wait_s = wait_s
        return session.serve()
    finally:
        channel.close()


def hello_of(scn: Scenario, seed: int, overrides: Sequence[str]) -> dict[str, Any]:
    """What agents are told to build for a run of ``scn`` with ``seed``."""
    return {
        "scenario": scn.path,
        "overrides": list(overrides),
        "seed": seed,
        "sha256": scn.sha256,
        "run": run_key(scn.name),
    }

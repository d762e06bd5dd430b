"""Controllers in other processes: ``factory run --agent`` and ``factory agent``.

A run over ``ZenohTransport(listen=..., agents={"a1": ["c-f1", "c-f2"], ...})`` (CLI:
``--bus zenoh --zenoh-listen ENDPOINT --agent a1=c-f1,c-f2``; any transport whose
:meth:`~factory.network.transport.Transport.agents` names them, its bus giving the
hub: :meth:`~factory.network.bus.Bus.agent_hub`) does not run those cell controllers
itself: the agent process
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

import contextlib
import logging
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from .cim.agent import AgentBus, AgentEnvironment, AgentError, AgentSession, EffectRecorder
from .cim.cell import CellControllerConfig
from .cim.computers import CimContext, Computer, ComputerConfig
from .cim.remote import AgentLink, AgentLost, RemoteComputer, WindowedEnvironment
from .faults.registry import FAULT_KINDS
from .faults.spec import FaultSpec, matches
from .network.agent_channel import connect_agent
from .network.transport import AgentHost
from .scenario.build import RemoteFactory, build, run_key
from .scenario.loader import load
from .scenario.schema import Scenario
from .sim.simulation import Simulation

__all__ = ["AgentPlan", "check_agent_faults", "check_agents", "hello_of", "serve", "window_of"]

log = logging.getLogger(__name__)

_NAME = re.compile(r"^[A-Za-z0-9_-]+$")


def check_agents(scn: Scenario, agents: Mapping[str, Sequence[str]]) -> dict[str, list[str]]:
    """``agents`` (agent name -> cell controller names) checked against ``scn``; raises
    ``ValueError`` with one line naming what is wrong."""
    kinds = {c.name: c.kind for c in scn.computers}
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


def window_of(scn: Scenario, agents: Mapping[str, Sequence[str]]) -> float:
    """The width, seconds, of the windows in which the kernel and these agents advance:
    the least of the agents' controllers' fieldbus latencies (``io_latency``) and of the
    latencies of their hosts' links (the last hop of every message to them). Nothing the
    kernel does reaches an agent's controller sooner, so within a window an agent needs
    nothing from the kernel. 0 (some controller has instantaneous I/O): lock-step."""
    names = {n for ns in agents.values() for n in ns}
    width = math.inf
    for comp in scn.computers:
        if comp.name not in names:
            continue
        width = min(width, comp.io_latency if isinstance(comp, CellControllerConfig) else 0.0)
        area = comp.area
        link = scn.network.areas[area].lan if area is not None else scn.network.backbone
        width = min(width, float(link.latency))
    return 0.0 if width == math.inf else width


def check_agent_faults(faults: Sequence[FaultSpec], agents: Mapping[str, Sequence[str]], field: str = "faults") -> None:
    """Refuse faults that would hit a controller an agent runs in windows (raises
    ``ValueError`` naming ``field[i].target``): the kernel cannot reach into an agent's
    window, so only the controller's own ``crashes`` (which the agent runs) can crash it."""
    owner = {f"cim/{n}": a for a, names in agents.items() for n in names}
    for i, spec in enumerate(faults):
        if FAULT_KINDS[spec.kind].target != "computer":
            continue
        for path in sorted(owner):
            if spec.target == path or matches(spec.target, path):
                raise ValueError(
                    f"{field}[{i}].target: {spec.target!r} hits {path}, which agent {owner[path]!r} runs in windows"
                    " (io_latency > 0): faults cannot reach it there; use its `crashes`, or io_latency = 0"
                )


@dataclass
class AgentPlan:
    """The kernel's side of a run with agents: the hub, a link per agent, the stand-ins' factories.

    Args:
        sim: the kernel's simulation.
        agents: agent name -> the cell controllers it runs (checked, see :func:`check_agents`).
        hello: what every agent is told to build (scenario path, overrides, seed, sha256, run).
        connect_s: wall-clock seconds to wait for the agents to connect.
        reply_s: wall-clock seconds to wait for an agent's answer before it counts as lost.
        window_s: the width of the windows, seconds (:func:`window_of`; 0: lock-step). With
            windows, the kernel's simulation must run on a :class:`WindowedEnvironment`.
    """

    sim: Simulation
    agents: dict[str, list[str]]
    hello: dict[str, Any]
    connect_s: float = 60.0
    reply_s: float = 60.0
    window_s: float = 0.0
    links: dict[str, AgentLink] = field(default_factory=dict)
    hub: AgentHost | None = None
    #: Windows opened, and windows in which at least one agent ran.
    n_windows: int = 0
    n_busy: int = 0
    horizon_s: float = math.inf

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
                self.hub = ctx.bus.agent_hub()  # TransportError if the bus hosts no agents
            link = AgentLink(
                self.sim,
                agent,
                self.hub.channel(agent),
                self.reply_s,
                before_first=self.greet,
                windowed=self.window_s > 0,
            )
            self.links[agent] = link
        return link

    def greet(self, link: AgentLink) -> None:
        """Before the first request to ``link``'s agent: wait for it to connect and tell it
        what to build."""
        assert self.hub is not None
        self.hub.wait_for([link.name], self.connect_s)
        answer = link.hello(self.hello)
        log.info("agent %s runs %s", link.name, ", ".join(answer.get("computers", [])))

    def open_windows(self, horizon_s: float) -> None:
        """Start advancing in windows (when :attr:`window_s` > 0), up to ``horizon_s``."""
        if self.window_s <= 0:
            return
        env = self.sim.env
        if not isinstance(env, WindowedEnvironment):
            raise TypeError("a run with agents in windows needs a WindowedEnvironment")
        self.horizon_s = horizon_s
        env.open_windows(self.sync)

    def sync(self, start_s: float) -> float:
        """Open the window [``start_s``, end): the agents with an event or an input in it run
        it (all at once, each in its process) while the kernel runs its own events up to
        the first it needs an agent's segment for. Returns the end: ``start_s + window_s``,
        or the horizon."""
        end = min(start_s + self.window_s, self.horizon_s)
        self.n_windows += 1
        busy = False
        for link in self.links.values():
            if link.due(end):
                busy = True
                with contextlib.suppress(AgentLost):
                    link.window(end)
        self.n_busy += busy
        return end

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
            must have the same sha256 and inputs_sha256 as the kernel's).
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
            if scn.inputs_sha256 != hello.get("inputs_sha256"):
                raise AgentError(f"{path}: not the kernel's scenario inputs (inputs_sha256 differs)")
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
        "inputs_sha256": scn.inputs_sha256,
        "run": run_key(scn.name),
    }

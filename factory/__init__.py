"""factory: discrete-event simulation of automated factories and of the
fault-tolerant computers that run them.

The public API::

    import factory
    scn = factory.load_scenario("scenarios/flexible_cell.toml")  # raises factory.ScenarioError
    res = factory.run(scn, seed=7, until="8h")                  # -> factory.RunResult
    res.kpis, res.stations, res.events, res.digest(), res.save("out/")
    df = factory.run_campaign("scenarios/campaigns/robot_roi.toml", workers=2)  # one row per replication

``import factory`` imports none of this: each name is imported from its module when it is
first used (PEP 562), so the ``factory`` command starts at once and a program pays only
for what it uses. The registries (:data:`NODE_KINDS`, :data:`FAULT_KINDS`) come with
every built-in kind registered (:mod:`factory.scenario.kinds`), as does every loaded
scenario.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from ._lazy import lazy_namespace
from ._version import __version__

if TYPE_CHECKING:
    from .api import RESULTS_SCHEMA_VERSION, RunResult, run
    from .campaign.errors import CampaignError
    from .campaign.runner import run_campaign
    from .campaign.spec import load_campaign
    from .cells.core.node import NODE_KINDS, register_node_kind
    from .cells.core.queues import ModelError
    from .faults.registry import FAULT_KINDS, FaultKind, register_fault_kind
    from .faults.spec import FaultSpec
    from .scenario.build import Model, build
    from .scenario.errors import ScenarioError
    from .scenario.loader import load as load_scenario
    from .scenario.loader import loads as loads_scenario
    from .scenario.schema import Scenario
    from .sim.distributions import DISTRIBUTIONS, Distribution, distribution_from_spec
    from .sim.simulation import Simulation
    from .sim.states import State
    from .sim.timeparse import format_duration, parse_duration

__all__ = [
    "DISTRIBUTIONS",
    "FAULT_KINDS",
    "NODE_KINDS",
    "RESULTS_SCHEMA_VERSION",
    "CampaignError",
    "Distribution",
    "FaultKind",
    "FaultSpec",
    "Model",
    "ModelError",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "State",
    "__version__",
    "build",
    "distribution_from_spec",
    "format_duration",
    "load_campaign",
    "load_scenario",
    "loads_scenario",
    "parse_duration",
    "register_fault_kind",
    "register_node_kind",
    "run",
    "run_campaign",
]

#: Where each public name is defined (module, name): it is imported on first use.
_LAZY: dict[str, tuple[str, str]] = {
    "DISTRIBUTIONS": (".sim.distributions", "DISTRIBUTIONS"),
    "FAULT_KINDS": (".faults.registry", "FAULT_KINDS"),
    "NODE_KINDS": (".cells.core.node", "NODE_KINDS"),
    "RESULTS_SCHEMA_VERSION": (".api", "RESULTS_SCHEMA_VERSION"),
    "CampaignError": (".campaign.errors", "CampaignError"),
    "Distribution": (".sim.distributions", "Distribution"),
    "FaultKind": (".faults.registry", "FaultKind"),
    "FaultSpec": (".faults.spec", "FaultSpec"),
    "Model": (".scenario.build", "Model"),
    "ModelError": (".cells.core.queues", "ModelError"),
    "RunResult": (".api", "RunResult"),
    "Scenario": (".scenario.schema", "Scenario"),
    "ScenarioError": (".scenario.errors", "ScenarioError"),
    "Simulation": (".sim.simulation", "Simulation"),
    "State": (".sim.states", "State"),
    "build": (".scenario.build", "build"),
    "distribution_from_spec": (".sim.distributions", "distribution_from_spec"),
    "format_duration": (".sim.timeparse", "format_duration"),
    "load_campaign": (".campaign.spec", "load_campaign"),
    "load_scenario": (".scenario.loader", "load"),
    "loads_scenario": (".scenario.loader", "loads"),
    "parse_duration": (".sim.timeparse", "parse_duration"),
    "register_fault_kind": (".faults.registry", "register_fault_kind"),
    "register_node_kind": (".cells.core.node", "register_node_kind"),
    "run": (".api", "run"),
    "run_campaign": (".campaign.runner", "run_campaign"),
}

#: Registries handed out with every built-in kind in them (importing them registers none).
_REGISTRIES = frozenset({"FAULT_KINDS", "NODE_KINDS"})


def _kinds_first(name: str) -> None:
    if name in _REGISTRIES:
        importlib.import_module(".scenario.kinds", __name__)


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals(), before=_kinds_first)

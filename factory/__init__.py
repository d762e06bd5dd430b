"""factory: discrete-event simulation of automated factories and of the
fault-tolerant computers that run them.

The public API::

    import factory
    scn = factory.load_scenario("scenarios/flexible_cell.toml")  # raises factory.ScenarioError
    res = factory.run(scn, seed=7, until="8h")                  # -> factory.RunResult
    res.kpis, res.stations, res.events, res.digest(), res.save("out/")
    df = factory.run_campaign("scenarios/campaigns/robot_roi.toml", workers=2)  # one row per replication
"""

from . import urpp  # noqa: F401  (registers the URPP's fault kinds: every kind is known once factory is imported)
from ._version import __version__
from .api import RESULTS_SCHEMA_VERSION, RunResult, run
from .campaign import CampaignError, load_campaign, run_campaign
from .cells import NODE_KINDS, ModelError, register_node_kind
from .faults import FAULT_KINDS, FaultKind, FaultSpec, register_fault_kind
from .scenario import Model, Scenario, ScenarioError, build
from .scenario import load as load_scenario
from .scenario import loads as loads_scenario
from .sim import (
    DISTRIBUTIONS,
    Distribution,
    Simulation,
    State,
    distribution_from_spec,
    format_duration,
    parse_duration,
)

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

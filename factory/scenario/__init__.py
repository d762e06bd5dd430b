"""Scenario files: TOML -> validated, frozen :class:`Scenario` -> built model."""

from .build import Model, build
from .check import flow_graph
from .errors import ScenarioError, format_path
from .loader import apply_overrides, load, loads, parse_override
from .schema import ResultsConfig, Scenario, ScenarioMeta, registry_key, scenario_model

__all__ = [
    "Model",
    "ResultsConfig",
    "Scenario",
    "ScenarioError",
    "ScenarioMeta",
    "apply_overrides",
    "build",
    "flow_graph",
    "format_path",
    "load",
    "loads",
    "parse_override",
    "registry_key",
    "scenario_model",
]

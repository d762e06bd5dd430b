"""Scenario files: TOML -> validated, frozen :class:`Scenario` -> built model."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

if TYPE_CHECKING:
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

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "Model": (".build", "Model"),
    "build": (".build", "build"),
    "flow_graph": (".check", "flow_graph"),
    "ScenarioError": (".errors", "ScenarioError"),
    "format_path": (".errors", "format_path"),
    "apply_overrides": (".loader", "apply_overrides"),
    "load": (".loader", "load"),
    "loads": (".loader", "loads"),
    "parse_override": (".loader", "parse_override"),
    "ResultsConfig": (".schema", "ResultsConfig"),
    "Scenario": (".schema", "Scenario"),
    "ScenarioMeta": (".schema", "ScenarioMeta"),
    "registry_key": (".schema", "registry_key"),
    "scenario_model": (".schema", "scenario_model"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())

"""Scenario files: TOML -> validated, frozen :class:`Scenario` -> built model."""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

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


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use, or a sub-module."""
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module, __name__), attr)
    elif not name.startswith("__") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})

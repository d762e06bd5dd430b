"""Faults: specifications, the kinds registry, schedules and the injector.

Every subsystem registers the fault kinds whose effect it models
(:func:`register_fault_kind`); a scenario's ``[[faults]]`` and a campaign's
fault sets are :class:`FaultSpec` lists, scheduled by a :class:`FaultInjector`.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .injector import FAULT_COLUMNS, FaultError, FaultInjector, FaultRow
    from .registry import (
        FAULT_KINDS,
        TARGET_CLASSES,
        FaultContext,
        FaultKind,
        Injected,
        NoParams,
        kind_names,
        register_fault_kind,
    )
    from .spec import FaultSpec, TriggerConfig, matches

__all__ = [
    "FAULT_COLUMNS",
    "FAULT_KINDS",
    "TARGET_CLASSES",
    "FaultContext",
    "FaultError",
    "FaultInjector",
    "FaultKind",
    "FaultRow",
    "FaultSpec",
    "Injected",
    "NoParams",
    "TriggerConfig",
    "kind_names",
    "matches",
    "register_fault_kind",
]

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "FAULT_COLUMNS": (".injector", "FAULT_COLUMNS"),
    "FaultError": (".injector", "FaultError"),
    "FaultInjector": (".injector", "FaultInjector"),
    "FaultRow": (".injector", "FaultRow"),
    "FAULT_KINDS": (".registry", "FAULT_KINDS"),
    "TARGET_CLASSES": (".registry", "TARGET_CLASSES"),
    "FaultContext": (".registry", "FaultContext"),
    "FaultKind": (".registry", "FaultKind"),
    "Injected": (".registry", "Injected"),
    "NoParams": (".registry", "NoParams"),
    "kind_names": (".registry", "kind_names"),
    "register_fault_kind": (".registry", "register_fault_kind"),
    "FaultSpec": (".spec", "FaultSpec"),
    "TriggerConfig": (".spec", "TriggerConfig"),
    "matches": (".spec", "matches"),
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

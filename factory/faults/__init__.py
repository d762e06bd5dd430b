"""Faults: specifications, the kinds registry, schedules and the injector.

Every subsystem registers the fault kinds whose effect it models
(:func:`register_fault_kind`); a scenario's ``[[faults]]`` and a campaign's
fault sets are :class:`FaultSpec` lists, scheduled by a :class:`FaultInjector`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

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


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())

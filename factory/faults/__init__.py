"""Faults: specifications, the kinds registry, schedules and the injector.

Every subsystem registers the fault kinds whose effect it models
(:func:`register_fault_kind`); a scenario's ``[[faults]]`` and a campaign's
fault sets are :class:`FaultSpec` lists, scheduled by a :class:`FaultInjector`.
"""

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

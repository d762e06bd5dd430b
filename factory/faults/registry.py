"""Fault kinds: what a fault does to what it hits, registered where the effect is modelled.

A fault kind is a small class with a ``name`` (``station-breakdown``), the class of
entity it hits (``target``: ``station``, ``conveyor``, ``feeder``, ``link`` or
``computer``), a parameters model and one method, :meth:`FaultKind.inject`,
that starts the effect on one entity and returns an :class:`Injected`: the
event that fires when the effect is over and the paths of what the fault
stopped (used to tell whether the control system noticed it).

Kinds register themselves with :func:`register_fault_kind` in the module that
models their effect (``factory.cells.core.downtime`` registers ``station-breakdown``,
``factory.network.topology`` registers ``link-cut``, ...). A scenario naming a
kind that nobody registered is an error, never a no-op.

The built-in kinds are all registered once a scenario is loaded, or when the registry is
taken from the package (:mod:`factory.scenario.kinds` imports their modules):

>>> import factory
>>> sorted(k for k in factory.FAULT_KINDS if k.startswith("station"))
['station-breakdown']
>>> factory.FAULT_KINDS is FAULT_KINDS
True
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import simpy

from ..config import Config
from ..sim.simulation import Simulation

__all__ = [
    "FAULT_KINDS",
    "TARGET_CLASSES",
    "FaultContext",
    "FaultKind",
    "Injected",
    "NoParams",
    "kind_names",
    "load_builtin_kinds",
    "register_fault_kind",
]

#: The classes of entity a fault may hit, and what their paths look like.
TARGET_CLASSES: dict[str, str] = {
    "station": "cells/<station> (any node with servers)",
    "conveyor": "cells/<conveyor>",
    "feeder": "cells/<station>/feeders/<part number>",
    "link": "network/<link>",
    "computer": "cim/<computer>",
    "urpp": "urpp/sw/<stage>-<index>, urpp/link/<from>-<to>, urpp/node/<i> or urpp/version/<task>/<v> (URPP parts)",
}


class NoParams(Config):
    """A fault kind without parameters."""

    doc_title = "no parameters"


@dataclass
class FaultContext:
    """What a fault kind may use besides its target: the simulation and named services
    (``crews``: the repair crews, ``network``: the plant network), set by ``scenario.build``."""

    sim: Simulation
    services: Mapping[str, Any] = field(default_factory=dict)

    def service(self, name: str) -> Any:
        """The service called ``name``, or ``None`` when the model has none."""
        return self.services.get(name)


@dataclass(frozen=True)
class Injected:
    """A fault in effect: ``done`` fires when its effect is over; ``affected`` are the paths
    of the entities it stopped (an alarm naming one of them detects the fault)."""

    done: simpy.Event
    affected: tuple[str, ...]


class FaultKind:
    """Base of fault kinds (subclass, set the class attributes, implement :meth:`inject`)."""

    #: The name scenarios use (``kind = "station-breakdown"``).
    name: ClassVar[str] = ""
    #: One line for docs/scenarios.md.
    description: ClassVar[str] = ""
    #: The class of entity it hits (a key of :data:`TARGET_CLASSES`).
    target: ClassVar[str] = ""
    #: Its parameters (the ``params`` table of a fault).
    params_model: ClassVar[type[Config]] = NoParams

    def accepts(self, entity: Any) -> bool:
        """Whether ``entity`` (from the simulation's entity registry) is something it can hit."""
        raise NotImplementedError

    def refusal(self, entity: Any) -> str | None:
        """Why ``entity``, which is of the class it hits, refuses this fault now (None: it takes
        it); :meth:`accepts` is False for it. The default: it always takes it."""
        return None

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        """Start the fault on ``entity`` now; it lasts ``duration_s`` seconds (for a breakdown:
        the repair time once a crew has started)."""
        raise NotImplementedError


#: Registered fault kinds by name.
FAULT_KINDS: dict[str, FaultKind] = {}

K = TypeVar("K", bound=type[FaultKind])


def register_fault_kind(cls: K) -> K:
    """Class decorator: make the fault kind ``cls`` available to scenarios and campaigns."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    if cls.target not in TARGET_CLASSES:
        raise ValueError(
            f"{cls.__name__}: unknown target class {cls.target!r} (expected one of {list(TARGET_CLASSES)})"
        )
    old = FAULT_KINDS.get(cls.name)
    if old is not None and type(old) is not cls and type(old).__qualname__ != cls.__qualname__:
        raise ValueError(f"fault kind {cls.name!r} is already registered")
    FAULT_KINDS[cls.name] = cls()
    return cls


def kind_names() -> list[str]:
    """The registered kinds, sorted (every built-in one among them: :func:`load_builtin_kinds`)."""
    load_builtin_kinds()
    return sorted(FAULT_KINDS)


def load_builtin_kinds() -> None:
    """Register every built-in kind (of faults and of the rest: stations, computers, voters).

    They register themselves in the rooms that model them (``cells``, ``cim``, ``network``,
    ``urpp``), which this room may not import, and the packages import their modules only
    when asked; :mod:`factory.scenario.kinds` names them all, so it is imported here by name.
    """
    importlib.import_module("factory.scenario.kinds")

"""The special cells of the seed's lines: the AS/RS of bar-coded order pallets
(:mod:`.asrs`), pretest of key components (:mod:`.pretest`) and sensor-guided robotic
drilling of airframe panels (:mod:`.drilling`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..._lazy import lazy_namespace

if TYPE_CHECKING:
    from .asrs import Asrs, AsrsConfig
    from .drilling import Drilling, DrillingConfig, InterpolationConfig
    from .pretest import Pretest, PretestConfig

__all__ = ["Asrs", "AsrsConfig", "Drilling", "DrillingConfig", "InterpolationConfig", "Pretest", "PretestConfig"]

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "Asrs": (".asrs", "Asrs"),
    "AsrsConfig": (".asrs", "AsrsConfig"),
    "Drilling": (".drilling", "Drilling"),
    "DrillingConfig": (".drilling", "DrillingConfig"),
    "InterpolationConfig": (".drilling", "InterpolationConfig"),
    "Pretest": (".pretest", "Pretest"),
    "PretestConfig": (".pretest", "PretestConfig"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())

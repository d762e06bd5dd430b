"""The special cells of the seed's lines: the AS/RS of bar-coded order pallets
(:mod:`.asrs`), pretest of key components (:mod:`.pretest`) and sensor-guided robotic
drilling of airframe panels (:mod:`.drilling`)."""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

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

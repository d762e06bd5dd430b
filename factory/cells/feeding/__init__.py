"""Parts presentation: vibratory bowl feeders (a station kind, :mod:`.bowl`) and the
counted component feeders of placement robots — reels, magazines, trays — with their
lots and jams (:mod:`.components`)."""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .bowl import BowlFeeder, BowlFeederConfig, HopperConfig, JamConfig
    from .components import FEEDER_COLUMNS, Feeder, FeederConfig, FeederJam, Take

__all__ = [
    "FEEDER_COLUMNS",
    "BowlFeeder",
    "BowlFeederConfig",
    "Feeder",
    "FeederConfig",
    "FeederJam",
    "HopperConfig",
    "JamConfig",
    "Take",
]

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "BowlFeeder": (".bowl", "BowlFeeder"),
    "BowlFeederConfig": (".bowl", "BowlFeederConfig"),
    "HopperConfig": (".bowl", "HopperConfig"),
    "JamConfig": (".bowl", "JamConfig"),
    "FEEDER_COLUMNS": (".components", "FEEDER_COLUMNS"),
    "Feeder": (".components", "Feeder"),
    "FeederConfig": (".components", "FeederConfig"),
    "FeederJam": (".components", "FeederJam"),
    "Take": (".components", "Take"),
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

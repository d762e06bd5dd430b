"""Parts presentation: vibratory bowl feeders (a station kind, :mod:`.bowl`) and the
counted component feeders of placement robots — reels, magazines, trays — with their
lots and jams (:mod:`.components`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..._lazy import lazy_namespace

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


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())

"""Parts presentation: vibratory bowl feeders (a station kind, :mod:`.bowl`) and the
counted component feeders of placement robots — reels, magazines, trays — with their
lots and jams (:mod:`.components`)."""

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

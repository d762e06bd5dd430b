"""The simulation kernel: time, randomness, distributions, states, records.

``factory.sim`` imports nothing else of ``factory``: only simpy and numpy.
"""

from .distributions import (
    DISTRIBUTIONS,
    Distribution,
    DistributionError,
    Empirical,
    Exponential,
    Fixed,
    LogNormal,
    Normal,
    Sampler,
    Triangular,
    Uniform,
    Weibull,
    distribution_from_spec,
)
from .part import Part
from .recorder import EVENT_LEVELS, Recorder
from .simulation import Simulation
from .states import DOWN_STATES, STATE_NAMES, State, StateTracker, TimeWeighted
from .streams import Streams, stream_entropy
from .timeparse import MAX_DURATION_S, DurationError, format_duration, parse_duration

__all__ = [
    "DISTRIBUTIONS",
    "DOWN_STATES",
    "EVENT_LEVELS",
    "MAX_DURATION_S",
    "STATE_NAMES",
    "Distribution",
    "DistributionError",
    "DurationError",
    "Empirical",
    "Exponential",
    "Fixed",
    "LogNormal",
    "Normal",
    "Part",
    "Recorder",
    "Sampler",
    "Simulation",
    "State",
    "StateTracker",
    "Streams",
    "TimeWeighted",
    "Triangular",
    "Uniform",
    "Weibull",
    "distribution_from_spec",
    "format_duration",
    "parse_duration",
    "stream_entropy",
]

"""The simulation kernel: time, randomness, distributions, states, records.

``factory.sim`` imports nothing else of ``factory``: only simpy and numpy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

if TYPE_CHECKING:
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

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "DISTRIBUTIONS": (".distributions", "DISTRIBUTIONS"),
    "Distribution": (".distributions", "Distribution"),
    "DistributionError": (".distributions", "DistributionError"),
    "Empirical": (".distributions", "Empirical"),
    "Exponential": (".distributions", "Exponential"),
    "Fixed": (".distributions", "Fixed"),
    "LogNormal": (".distributions", "LogNormal"),
    "Normal": (".distributions", "Normal"),
    "Sampler": (".distributions", "Sampler"),
    "Triangular": (".distributions", "Triangular"),
    "Uniform": (".distributions", "Uniform"),
    "Weibull": (".distributions", "Weibull"),
    "distribution_from_spec": (".distributions", "distribution_from_spec"),
    "Part": (".part", "Part"),
    "EVENT_LEVELS": (".recorder", "EVENT_LEVELS"),
    "Recorder": (".recorder", "Recorder"),
    "Simulation": (".simulation", "Simulation"),
    "DOWN_STATES": (".states", "DOWN_STATES"),
    "STATE_NAMES": (".states", "STATE_NAMES"),
    "State": (".states", "State"),
    "StateTracker": (".states", "StateTracker"),
    "TimeWeighted": (".states", "TimeWeighted"),
    "Streams": (".streams", "Streams"),
    "stream_entropy": (".streams", "stream_entropy"),
    "MAX_DURATION_S": (".timeparse", "MAX_DURATION_S"),
    "DurationError": (".timeparse", "DurationError"),
    "format_duration": (".timeparse", "format_duration"),
    "parse_duration": (".timeparse", "parse_duration"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())

"""What one pick-and-place of a robot sub-simulation yields, and the pools of random values its
re-picks draw from.

:class:`RobotOutcome` is the result of one operation (grip outcome, attempts, durations in s, placement
error in m, insertion outcome, defect). :class:`SlotPool` holds the values of one random stream by slot,
so that an operation's re-picks always take the same values however often its outcome is worked out
again (:class:`factory.cells.robotics.subsim.RobotSubsim`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .surrogate import GRIP_OUTCOMES, INSERT_OUTCOMES

__all__ = [
    "BLOCK",
    "CLEAN_PLACEMENT",
    "GRIP_NAMES",
    "INSERT_NAMES",
    "FloatArray",
    "RobotOutcome",
    "SlotPool",
    "new_outcome",
]

#: Operations per block of random draws (and of vectorised surrogate outcomes).
BLOCK = 8192
#: Re-pick values a pool draws at least at a time.
_CHUNK = 256
FloatArray = NDArray[np.float64]


class RobotOutcome(NamedTuple):
    """One pick-and-place: final ``grip`` outcome (held / dropped / crushed), grip ``attempts``, total grip
    episode time ``duration_s`` (s), ``extra_s`` (s) the time of the re-picks (attempts after the first), placement
    ``error_m`` (m, nan unless held), ``insertion`` outcome (or None) and whether the placement is a
    ``defect`` (error beyond the tolerance or a failed insertion).

    A named tuple (immutable): the surrogate keeps a block of plain tuples of the fields and makes each
    outcome from its tuple with ``tuple.__new__`` (no Python-level call per operation)."""

    grip: str
    attempts: int
    duration_s: float
    extra_s: float
    error_m: float
    insertion: str | None
    defect: bool


#: What :meth:`RobotSubsim.place` gives for placements without a defect or re-pick time.
CLEAN_PLACEMENT = (0, 0.0)
#: ``tuple.__new__``: a :class:`RobotOutcome` from a tuple of its fields, without a Python call.
new_outcome = tuple.__new__
#: Outcome names by code, as object arrays (a block of codes becomes a list of names in one step).
GRIP_NAMES = np.array(GRIP_OUTCOMES, dtype=object)
INSERT_NAMES = np.array((None, *INSERT_OUTCOMES), dtype=object)  # index: code + 1 (-1: no insertion)


class SlotPool:
    """The values of one random stream by slot: slot ``k`` holds the ``k``-th value ``draw`` makes. They
    are drawn in chunks as they are needed (a chunk of ``n`` values is the next ``n`` single values, so the
    chunking changes no slot); the slots before the one asked for last are let go.

    >>> import numpy as np
    >>> pool = SlotPool(np.random.default_rng(3).random)
    >>> bool(pool.take(300, 2)[1] == np.random.default_rng(3).random(302)[301])
    True
    """

    __slots__ = ("_buf", "_draw", "_start")

    def __init__(self, draw: Callable[[int], FloatArray]) -> None:
        self._draw = draw
        self._buf: FloatArray = np.zeros(0)
        self._start = 0

    def take(self, pos: int, n: int) -> FloatArray:
        """The values of slots ``[pos, pos + n)``; ``pos`` is never below the one asked for last."""
        assert pos >= self._start
        need = pos + n - self._start - len(self._buf)
        if need > 0:
            self._buf = np.concatenate([self._buf, self._draw(max(need, _CHUNK))])
        buf = self._buf[pos - self._start :]
        self._buf, self._start = buf, pos
        return buf[:n]

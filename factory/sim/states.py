"""Equipment states (SEMI E10 style) and exact time-weighted accounting.

Every server of a station is, at every instant, in exactly one :class:`State`.
A :class:`StateTracker` accumulates the time spent in each state from the
moments of change (no sampling), can be reset at the end of the warm-up, and
reports shares that sum to 1 over the observed period.

>>> t = StateTracker(0.0)
>>> t.set(State.PRODUCTIVE, 2.0)
>>> t.set(State.BLOCKED, 5.0)
>>> t.close(10.0)
>>> t.shares()[State.PRODUCTIVE], t.shares()[State.STARVED]
(0.3, 0.2)
"""

from __future__ import annotations

import enum

__all__ = ["DOWN_STATES", "STATE_NAMES", "State", "StateTracker", "TimeWeighted"]


class State(enum.IntEnum):
    """The eight equipment states. Values index accumulator arrays."""

    PRODUCTIVE = 0
    SETUP = 1
    STARVED = 2
    BLOCKED = 3
    DOWN_WAITING_REPAIR = 4
    DOWN_IN_REPAIR = 5
    SCHEDULED_DOWN = 6
    OFF_SHIFT = 7

    @property
    def label(self) -> str:
        """The state's name as written in tables and logs (``down-in-repair``)."""
        return STATE_NAMES[self]


#: Lower-case hyphenated names, as used in tables, logs and docs.
STATE_NAMES: tuple[str, ...] = (
    "productive",
    "setup",
    "starved",
    "blocked",
    "down-waiting-repair",
    "down-in-repair",
    "scheduled-down",
    "off-shift",
)

DOWN_STATES = (State.DOWN_WAITING_REPAIR, State.DOWN_IN_REPAIR)

_N = len(STATE_NAMES)


class StateTracker:
    """Time spent in each :class:`State` by one server, in seconds.

    ``set(state, now)`` closes the current interval and opens one in ``state``;
    ``reset(now)`` zeroes the accumulators (warm-up) keeping the current state;
    ``close(now)`` books the open interval up to ``now``.
    """

    __slots__ = ("acc", "since", "start", "state")

    def __init__(self, now: float, state: State = State.STARVED) -> None:
        self.acc = [0.0] * _N
        self.state = state
        self.since = now
        self.start = now

    def set(self, state: State, now: float) -> None:
        """Enter ``state`` at time ``now`` (seconds)."""
        self.acc[self.state] += now - self.since
        self.since = now
        self.state = state

    def reset(self, now: float) -> None:
        """Forget the time accumulated before ``now``; the current state continues."""
        self.acc = [0.0] * _N
        self.since = now
        self.start = now

    def close(self, now: float) -> None:
        """Book the current state up to ``now`` (the tracker stays usable)."""
        self.acc[self.state] += now - self.since
        self.since = now

    def total(self) -> float:
        """Seconds observed since the last reset (up to the last close or set)."""
        return self.since - self.start

    def shares(self) -> list[float]:
        """Share of observed time in each state, indexed by :class:`State`."""
        total = self.since - self.start
        if total <= 0:
            return [0.0] * _N
        return [a / total for a in self.acc]


class TimeWeighted:
    """Time-weighted integral of a piecewise-constant level (queue length, WIP)."""

    __slots__ = ("area", "last", "level", "start")

    def __init__(self, now: float, level: float = 0.0) -> None:
        self.level = level
        self.area = 0.0
        self.last = now
        self.start = now

    def add(self, delta: float, now: float) -> None:
        """Change the level by ``delta`` at time ``now``."""
        self.area += self.level * (now - self.last)
        self.last = now
        self.level += delta

    def reset(self, now: float) -> None:
        """Start a new observation period at ``now`` with the current level."""
        self.area = 0.0
        self.last = now
        self.start = now

    def close(self, now: float) -> None:
        """Book the current level up to ``now``."""
        self.area += self.level * (now - self.last)
        self.last = now

    def mean(self) -> float:
        """Time average over the observation period (0 if it is empty)."""
        total = self.last - self.start
        return self.area / total if total > 0 else 0.0

"""Voters of n-version programs: a registry of named voting rules.

The seed's URPP runs every task in ``n`` versions at once and votes on their results
("n versions of m results, one voter per result"); the votes also test the antecedent
processors, so a result carries the indices of the versions that disagreed with it
(``dissenters``) for the distributed diagnosis.

Built-in voters (``VOTERS``; add one with :func:`register_voter`):

* ``exact-majority`` — a value shared by strictly more than ``n/2`` versions;
* ``plurality`` — the value shared by the most versions, if no other value is shared by
  as many (a tie is no agreement);
* ``consensus`` — all ``n`` versions give the same value (unanimity);
* ``median`` — the (elementwise) median of the numeric values; agreed if more than
  ``n/2`` versions lie within ``tolerance`` of it;
* ``formalised-majority`` (Lorczak, Caglayan and Eckhardt; Avizienis) — the largest set
  of versions whose values lie pairwise within ``tolerance`` of each other (a maximum
  clique of the agreement graph) wins if it has more than ``n/2`` members and no other
  set of that size exists; its value is the median of the set.

Equality and closeness:

* the exact voters compare values with ``==``; sequences and arrays (tuples, lists,
  numpy arrays) compare as arrays (same shape, equal elements);
* the tolerance voters (``median``, ``formalised-majority``) take numbers or
  sequences/arrays of numbers; two values are close when they have the same shape and
  ``max |a - b| <= tolerance`` (elementwise, in float64). Their voted value is a
  ``float`` for scalars, a ``tuple`` of floats for 1-d values and an ``ndarray``
  otherwise. For an even count the median is the mean of the two middle values.
* ``None`` (a version that produced no result), NaN (or a sequence holding one), a
  value that cannot be compared (or, for the tolerance voters, is not numeric or has
  another shape than the majority) agrees with nothing: it always dissents.

A vote that does not agree has ``value=None``, ``support=0`` and no dissenters (no
version can be blamed without a result).

>>> vote([3, 3, 4]).value, vote([3, 3, 4]).dissenters
(3, (2,))
>>> vote([1.0, 1.05, 7.0], method="median", tolerance=0.1)
VoteResult(value=1.05, agreed=True, support=2, n=3, method='median', dissenters=(2,))
>>> vote([1, 2, 2, 1], method="plurality").agreed
False
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np

__all__ = [
    "VOTERS",
    "VoteResult",
    "Voter",
    "make_result",
    "register_voter",
    "vote",
    "voter_names",
]


@dataclass(frozen=True, slots=True)
class VoteResult:
    """The outcome of one vote over ``n`` versions' values.

    ``value`` is the voted value (``None`` if the versions did not agree); ``support``
    how many versions agree with it; ``dissenters`` the indices (into the values voted
    on, sorted) of the versions that disagree with it.
    """

    value: Any
    agreed: bool
    support: int
    n: int
    method: str
    dissenters: tuple[int, ...]


class Voter(Protocol):
    """A voting rule: ``voter(values, tolerance) -> VoteResult`` (``values`` holds at least one value)."""

    def __call__(self, values: tuple[Any, ...], tolerance: float | None, /) -> VoteResult: ...


#: The registered voters, by name.
VOTERS: dict[str, Voter] = {}

V = TypeVar("V", bound=Callable[..., VoteResult])


def register_voter(name: str) -> Callable[[V], V]:
    """Decorator: register a voter under ``name`` (for ``vote(..., method=name)`` and scenarios).

    Registering another function under a taken name raises ``ValueError``.

    >>> @register_voter("first")
    ... def first(values, tolerance):
    ...     return make_result("first", values, [0], values[0])
    >>> vote(["a", "b", "c"], method="first").dissenters
    (1, 2)
    >>> del VOTERS["first"]
    """
    if not name or not isinstance(name, str):
        raise ValueError(f"a voter needs a non-empty name, got {name!r}")

    def decorate(fn: V) -> V:
        old = VOTERS.get(name)
        if old is not None and old is not fn and _qualname(old) != _qualname(fn):
            raise ValueError(f"voter {name!r} is already registered")
        VOTERS[name] = fn
        return fn

    return decorate


def _qualname(fn: object) -> tuple[str, str]:
    return getattr(fn, "__module__", ""), getattr(fn, "__qualname__", repr(fn))


def voter_names() -> list[str]:
    """The registered voters, sorted."""
    return sorted(VOTERS)


def make_result(method: str, values: Sequence[Any], members: Sequence[int], value: Any) -> VoteResult:
    """The agreed result of a vote: ``value`` supported by the versions ``members``; the rest dissent."""
    chosen = set(members)
    return VoteResult(
        value=value,
        agreed=True,
        support=len(chosen),
        n=len(values),
        method=method,
        dissenters=tuple(i for i in range(len(values)) if i not in chosen),
    )


def _no_agreement(method: str, values: Sequence[Any]) -> VoteResult:
    return VoteResult(value=None, agreed=False, support=0, n=len(values), method=method, dissenters=())


def vote(values: Sequence[Any], method: str = "exact-majority", tolerance: float | None = None) -> VoteResult:
    """Vote on the versions' ``values`` with the registered voter ``method``.

    ``tolerance`` (same unit as the values) is required by the tolerance voters
    (``median``, ``formalised-majority``) and ignored by the exact ones. Raises
    ``ValueError`` for an unknown method (listing the registered ones), no values, or
    a missing, negative or non-finite tolerance where one is needed.

    >>> vote([(0.0, 1.0), (0.0, 1.0), (0.5, 1.0)], method="formalised-majority", tolerance=0.01).value
    (0.0, 1.0)
    >>> vote([1, 2], method="coin")
    Traceback (most recent call last):
    ...
    ValueError: unknown voter 'coin'; registered: consensus, exact-majority, formalised-majority, median, plurality
    """
    voter = VOTERS.get(method)
    if voter is None:
        raise ValueError(f"unknown voter {method!r}; registered: {', '.join(voter_names())}")
    vals = tuple(values)
    if not vals:
        raise ValueError("no values to vote on")
    return voter(vals, tolerance)


# --- exact voters -------------------------------------------------------------------------------


def _is_array_like(v: Any) -> bool:
    return isinstance(v, (tuple, list, np.ndarray))


def _same(a: Any, b: Any) -> bool:
    """Exact equality; sequences and arrays compare as arrays (shape and elements)."""
    try:
        if _is_array_like(a) or _is_array_like(b):
            return bool(np.array_equal(np.asarray(a), np.asarray(b)))
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def _valid(v: Any) -> bool:
    """Whether a value can agree with anything: not None and equal to itself (no NaN)."""
    return v is not None and _same(v, v)


def _classes(values: tuple[Any, ...]) -> list[list[int]]:
    """The classes of identical valid values (lists of indices), in order of first appearance."""
    classes: list[list[int]] = []
    for i, v in enumerate(values):
        if not _valid(v):
            continue
        for c in classes:
            if _same(values[c[0]], v):
                c.append(i)
                break
        else:
            classes.append([i])
    return classes


@register_voter("exact-majority")
def exact_majority(values: tuple[Any, ...], tolerance: float | None) -> VoteResult:
    """A value shared (exactly) by strictly more than ``n/2`` versions."""
    n = len(values)
    for c in _classes(values):
        if 2 * len(c) > n:
            return make_result("exact-majority", values, c, values[c[0]])
    return _no_agreement("exact-majority", values)


@register_voter("plurality")
def plurality(values: tuple[Any, ...], tolerance: float | None) -> VoteResult:
    """The value shared (exactly) by the most versions, if it is the only one shared by that many."""
    classes = _classes(values)
    if not classes:
        return _no_agreement("plurality", values)
    top = max(len(c) for c in classes)
    best = [c for c in classes if len(c) == top]
    if len(best) > 1:
        return _no_agreement("plurality", values)
    return make_result("plurality", values, best[0], values[best[0][0]])


@register_voter("consensus")
def consensus(values: tuple[Any, ...], tolerance: float | None) -> VoteResult:
    """All versions give the same (valid) value."""
    classes = _classes(values)
    if len(classes) == 1 and len(classes[0]) == len(values):
        return make_result("consensus", values, classes[0], values[0])
    return _no_agreement("consensus", values)


# --- tolerance voters ---------------------------------------------------------------------------


def _tolerance(method: str, tolerance: float | None) -> float:
    if tolerance is None:
        raise ValueError(f"voter {method!r} needs a tolerance (same unit as the values)")
    tol = float(tolerance)
    if not math.isfinite(tol) or tol < 0.0:
        raise ValueError(f"tolerance must be finite and >= 0, got {tolerance!r}")
    return tol


def _numeric(values: tuple[Any, ...]) -> dict[int, np.ndarray]:
    """The values usable by a tolerance voter, as float64 arrays, by index: numeric, no NaN, modal shape."""
    arrays: dict[int, np.ndarray] = {}
    for i, v in enumerate(values):
        if v is None or isinstance(v, (str, bytes)):
            continue
        try:
            a = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            continue
        if not np.isnan(a).any():
            arrays[i] = a
    shapes: dict[tuple[int, ...], int] = {}
    for a in arrays.values():
        shapes[a.shape] = shapes.get(a.shape, 0) + 1
    if not shapes:
        return {}
    top = max(shapes.values())
    modal = [s for s, count in shapes.items() if count == top]
    if len(modal) > 1:  # no shape is held by a majority: nothing can agree
        return {}
    return {i: a for i, a in arrays.items() if a.shape == modal[0]}


def _median(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """Elementwise median; the mean of the two middle values for an even count."""
    s = np.sort(np.stack(arrays), axis=0)
    m = len(arrays)
    if m % 2:
        return s[m // 2]
    return (s[m // 2 - 1] + s[m // 2]) / 2.0


def _out(a: np.ndarray) -> Any:
    if a.ndim == 0:
        return float(a)
    if a.ndim == 1:
        return tuple(float(x) for x in a)
    return a


def _close(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return a.shape == b.shape and (a.size == 0 or float(np.max(np.abs(a - b))) <= tol)


@register_voter("median")
def median(values: tuple[Any, ...], tolerance: float | None) -> VoteResult:
    """The median of the numeric values, agreed if more than ``n/2`` versions lie within tolerance of it."""
    tol = _tolerance("median", tolerance)
    arrays = _numeric(values)
    if 2 * len(arrays) <= len(values):
        return _no_agreement("median", values)
    med = _median(list(arrays.values()))
    members = [i for i, a in arrays.items() if _close(a, med, tol)]
    if 2 * len(members) <= len(values):
        return _no_agreement("median", values)
    return make_result("median", values, members, _out(med))


@register_voter("formalised-majority")
def formalised_majority(values: tuple[Any, ...], tolerance: float | None) -> VoteResult:
    """The unique largest set of pairwise-close values, if it holds more than ``n/2``; its median."""
    tol = _tolerance("formalised-majority", tolerance)
    arrays = _numeric(values)
    if 2 * len(arrays) <= len(values):
        return _no_agreement("formalised-majority", values)
    import networkx as nx  # here, not with the module: the other voters need no graph

    agree = nx.Graph()
    agree.add_nodes_from(arrays)
    idx = sorted(arrays)
    agree.add_edges_from((i, j) for p, i in enumerate(idx) for j in idx[p + 1 :] if _close(arrays[i], arrays[j], tol))
    cliques = [sorted(c) for c in nx.find_cliques(agree)]
    top = max(len(c) for c in cliques)
    best = [c for c in cliques if len(c) == top]
    if 2 * top <= len(values) or len(best) > 1:
        return _no_agreement("formalised-majority", values)
    members = best[0]
    return make_result("formalised-majority", values, members, _out(_median([arrays[i] for i in members])))

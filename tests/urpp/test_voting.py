"""Voters against brute-force references written here, independent of the order of the
inputs, and exact at the tolerance (values one ulp either side of it)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from factory.urpp.voting import VOTERS, VoteResult, make_result, register_voter, vote, voter_names

# --- references -----------------------------------------------------------------------------------


def _canon(v: Any) -> Any:
    """A value as a hashable key, or None if it agrees with nothing (None, NaN inside)."""
    if v is None:
        return None
    if isinstance(v, (tuple, list, np.ndarray)):
        items = tuple(float(x) for x in np.asarray(v).ravel())
        if any(x != x for x in items):
            return None
        return ("vec", np.asarray(v).shape, items)
    if isinstance(v, float) and v != v:
        return None
    return ("num", float(v))


def ref_exact(values: Sequence[Any], method: str) -> tuple[Any, bool, int, tuple[int, ...]]:
    """(key of the value, agreed, support, dissenters) by counting every candidate."""
    n = len(values)
    keys = [_canon(v) for v in values]
    counts = {k: sum(1 for j in keys if j == k) for k in keys if k is not None}
    if method == "exact-majority":
        winners = [k for k, c in counts.items() if c > n / 2]
    elif method == "plurality":
        top = max(counts.values(), default=0)
        winners = [k for k, c in counts.items() if c == top]
        winners = winners if len(winners) == 1 else []
    else:  # consensus
        winners = [k for k, c in counts.items() if c == n]
    if not winners:
        return None, False, 0, ()
    (k,) = winners
    return k, True, counts[k], tuple(i for i, j in enumerate(keys) if j != k)


def _numeric(values: Sequence[Any]) -> list[tuple[int, tuple[float, ...]]]:
    """Valid numeric values as (index, flat tuple) — these tests use one shape per vote."""
    out = []
    for i, v in enumerate(values):
        if v is None:
            continue
        flat = tuple(float(x) for x in np.atleast_1d(np.asarray(v, dtype=float)))
        if all(x == x for x in flat):
            out.append((i, flat))
    return out


def _ref_median(vectors: list[tuple[float, ...]]) -> tuple[float, ...]:
    m = len(vectors)
    med = []
    for coord in zip(*vectors, strict=True):
        s = sorted(coord)
        med.append(s[m // 2] if m % 2 else (s[m // 2 - 1] + s[m // 2]) / 2.0)
    return tuple(med)


def _near(a: tuple[float, ...], b: tuple[float, ...], tol: float) -> bool:
    return max(abs(x - y) for x, y in zip(a, b, strict=True)) <= tol


def ref_median(values: Sequence[Any], tol: float) -> tuple[Any, bool, int, tuple[int, ...]]:
    n = len(values)
    num = _numeric(values)
    if 2 * len(num) <= n:
        return None, False, 0, ()
    med = _ref_median([v for _, v in num])
    members = {i for i, v in num if _near(v, med, tol)}
    if 2 * len(members) <= n:
        return None, False, 0, ()
    return med, True, len(members), tuple(i for i in range(n) if i not in members)


def ref_formalised(values: Sequence[Any], tol: float) -> tuple[Any, bool, int, tuple[int, ...]]:
    """Every subset of the valid values, largest first; the unique largest pairwise-close one."""
    n = len(values)
    num = dict(_numeric(values))
    for size in range(len(num), 0, -1):
        found = [
            c
            for c in itertools.combinations(sorted(num), size)
            if all(_near(num[a], num[b], tol) for a, b in itertools.combinations(c, 2))
        ]
        if found:
            if len(found) > 1 or 2 * size <= n:
                return None, False, 0, ()
            (c,) = found
            med = _ref_median([num[i] for i in c])
            return med, True, size, tuple(i for i in range(n) if i not in c)
    return None, False, 0, ()


def _check(res: VoteResult, ref: tuple[Any, bool, int, tuple[int, ...]], values: Sequence[Any], method: str) -> None:
    value, agreed, support, dissenters = ref
    assert (res.agreed, res.support, res.dissenters, res.n, res.method) == (
        agreed,
        support,
        dissenters,
        len(values),
        method,
    )
    if not agreed:
        assert res.value is None
    elif method in ("median", "formalised-majority"):
        got = res.value if isinstance(res.value, tuple) else (res.value,)
        assert got == value
    else:
        assert _canon(res.value) == value


# --- strategies -----------------------------------------------------------------------------------

EXACT = ["exact-majority", "plurality", "consensus"]
POOL = [0.0, 1.0, 2, -3.5, (1.0, 2.0), (1.0, 2.5), None, math.nan, (math.nan, 1.0)]
exact_values = st.lists(st.sampled_from(POOL), min_size=1, max_size=7)


@st.composite
def near_tolerance(draw: st.DrawFn, dim: int = 0) -> tuple[list[Any], float]:
    """Values on a grid of half tolerances around a base, some one ulp off; the tolerance maybe one ulp off."""
    tol = draw(st.sampled_from([0.1, 0.25, 1.0, 3.0]))
    base = draw(st.floats(-1e3, 1e3, allow_nan=False))

    def one() -> float:
        x = base + draw(st.integers(-4, 4)) * tol / 2
        nudge = draw(st.sampled_from([0, 0, 1, -1]))
        return math.nextafter(x, math.inf) if nudge > 0 else math.nextafter(x, -math.inf) if nudge < 0 else x

    n = draw(st.integers(1, 7))
    values: list[Any] = []
    for _ in range(n):
        kind = draw(st.sampled_from(["v", "v", "v", "v", "none", "nan"]))
        if kind == "none":
            values.append(None)
        elif kind == "nan":
            values.append(math.nan if dim == 0 else (math.nan,) * dim)
        else:
            values.append(one() if dim == 0 else tuple(one() for _ in range(dim)))
    # the tolerance exactly at, or one ulp either side of, a difference present in the values
    nums = [v for v in values if isinstance(v, float) and v == v]
    if len(nums) >= 2 and draw(st.booleans()):
        a, b = draw(st.sampled_from(list(itertools.combinations(nums, 2))))
        d = abs(a - b)
        tol = draw(st.sampled_from([d, math.nextafter(d, math.inf), math.nextafter(d, 0.0)]))
    return values, tol


# --- exact voters ---------------------------------------------------------------------------------


@pytest.mark.parametrize("method", EXACT)
@settings(max_examples=150, deadline=None)
@given(values=exact_values, data=st.data())
def test_exact_voters_match_reference_in_any_order(method: str, values: list[Any], data: st.DataObject) -> None:
    res = vote(values, method=method)
    _check(res, ref_exact(values, method), values, method)
    order = data.draw(st.permutations(range(len(values))))
    permuted = [values[i] for i in order]
    res2 = vote(permuted, method=method)
    assert (res2.agreed, res2.support) == (res.agreed, res.support)
    assert _canon(res2.value) == _canon(res.value)
    assert sorted(order[i] for i in res2.dissenters) == list(res.dissenters)


def test_exact_voters_examples() -> None:
    assert vote([1, 1, 2]).value == 1 and vote([1, 1, 2]).dissenters == (2,)
    assert not vote([1, 1, 2, 2]).agreed  # 2 of 4 is not more than half
    assert vote([1, 1, 2, 3], method="plurality").value == 1
    assert not vote([1, 1, 2, 2], method="plurality").agreed
    assert not vote([None, None, None], method="plurality").agreed
    assert vote([None, None, 4], method="plurality").support == 1
    assert vote([5, 5, 5], method="consensus").support == 3
    assert not vote([5, 5, None], method="consensus").agreed
    assert not vote([math.nan] * 3).agreed  # NaN agrees with nothing, not even NaN
    assert vote([1, 1.0, True]).support == 3  # numeric equality
    arrays = [np.array([1.0, 2.0]), (1.0, 2.0), [1.0, 2.0], np.array([[1.0, 2.0]])]
    res = vote(arrays)
    assert res.support == 3 and res.dissenters == (3,)  # same elements, other shape
    assert vote(["up", "up", "down"]).value == "up"
    ragged = vote([(1, (2, 3)), (1, (2, 3)), 4])
    assert not ragged.agreed


# --- tolerance voters -----------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(case=near_tolerance(), data=st.data())
def test_median_matches_reference_in_any_order(case: tuple[list[Any], float], data: st.DataObject) -> None:
    values, tol = case
    res = vote(values, method="median", tolerance=tol)
    _check(res, ref_median(values, tol), values, "median")
    order = data.draw(st.permutations(range(len(values))))
    res2 = vote([values[i] for i in order], method="median", tolerance=tol)
    assert (res2.value, res2.agreed, res2.support) == (res.value, res.agreed, res.support)
    assert sorted(order[i] for i in res2.dissenters) == list(res.dissenters)


@settings(max_examples=300, deadline=None)
@given(case=near_tolerance(), data=st.data())
def test_formalised_majority_matches_reference_in_any_order(case: tuple[list[Any], float], data: st.DataObject) -> None:
    values, tol = case
    res = vote(values, method="formalised-majority", tolerance=tol)
    _check(res, ref_formalised(values, tol), values, "formalised-majority")
    order = data.draw(st.permutations(range(len(values))))
    res2 = vote([values[i] for i in order], method="formalised-majority", tolerance=tol)
    assert (res2.value, res2.agreed, res2.support) == (res.value, res.agreed, res.support)
    assert sorted(order[i] for i in res2.dissenters) == list(res.dissenters)


@pytest.mark.parametrize("method", ["median", "formalised-majority"])
@settings(max_examples=150, deadline=None)
@given(case=near_tolerance(dim=2))
def test_tolerance_voters_on_vectors(method: str, case: tuple[list[Any], float]) -> None:
    values, tol = case
    ref = ref_median(values, tol) if method == "median" else ref_formalised(values, tol)
    _check(vote(values, method=method, tolerance=tol), ref, values, method)
    arrays = [None if v is None else np.array(v) for v in values]
    res = vote(arrays, method=method, tolerance=tol)
    _check(res, ref, arrays, method)


@pytest.mark.parametrize("method", ["median", "formalised-majority"])
@pytest.mark.parametrize("x", [0.0, 1.0, -7.3, 123.456, 1e6])
@pytest.mark.parametrize("d", [0.1, 0.3, 1e-9, 2.5])
def test_one_ulp_either_side_of_the_tolerance(method: str, x: float, d: float) -> None:
    a, b = x, x + d
    gap = abs(b - a)  # the difference as float arithmetic sees it
    values = [a, b, b + 1e3]
    at = vote(values, method=method, tolerance=gap)
    above = vote(values, method=method, tolerance=math.nextafter(gap, math.inf))
    below = vote(values, method=method, tolerance=math.nextafter(gap, 0.0))
    assert at.agreed and above.agreed and at.dissenters == (2,)
    assert not below.agreed
    # the same with the values moved one ulp: the gap grows or shrinks past the tolerance
    wider = vote([a, math.nextafter(b, math.inf), b + 1e3], method=method, tolerance=gap)
    narrower = vote([a, math.nextafter(b, -math.inf), b + 1e3], method=method, tolerance=gap)
    assert narrower.agreed
    assert wider.agreed == (abs(math.nextafter(b, math.inf) - a) <= gap)


def test_tolerance_voter_examples() -> None:
    res = vote([1.0, 1.05, 7.0], method="median", tolerance=0.1)
    assert res.value == 1.05 and res.dissenters == (2,)
    res = vote([0.0, 0.6, 1.2], method="median", tolerance=1.0)
    assert res.agreed and res.value == 0.6 and res.support == 3
    # two pairs within tolerance, none of three: two largest classes tie
    assert not vote([0.0, 0.6, 1.2], method="formalised-majority", tolerance=1.0).agreed
    res = vote([10.0, 10.2, 10.1, 55.0, None], method="formalised-majority", tolerance=0.25)
    assert res.value == 10.1 and res.support == 3 and res.dissenters == (3, 4)
    res = vote([1, 2, 3, 4], method="median", tolerance=1.5)
    assert res.value == 2.5 and res.support == 4
    res = vote([(0.0, 1.0), (0.0, 1.0), (0.0, 1.0, 2.0)], method="median", tolerance=0.0)
    assert res.value == (0.0, 1.0) and res.dissenters == (2,)  # another shape dissents
    res = vote([np.eye(2), np.eye(2), np.zeros((2, 2))], method="formalised-majority", tolerance=0.1)
    assert isinstance(res.value, np.ndarray) and np.array_equal(res.value, np.eye(2))
    assert not vote(["a", "a", "a"], method="median", tolerance=1.0).agreed
    assert not vote([(1.0,), 1.0], method="median", tolerance=1.0).agreed  # shapes tie


# --- registry and errors --------------------------------------------------------------------------


def test_registry_and_errors() -> None:
    assert set(voter_names()) >= {"exact-majority", "plurality", "consensus", "median", "formalised-majority"}
    with pytest.raises(ValueError, match="unknown voter 'nope'; registered: consensus, exact-majority"):
        vote([1], method="nope")
    for method in ("median", "formalised-majority"):
        with pytest.raises(ValueError, match="needs a tolerance"):
            vote([1.0, 1.0], method=method)
        with pytest.raises(ValueError, match="tolerance must be finite"):
            vote([1.0, 1.0], method=method, tolerance=-1.0)
        with pytest.raises(ValueError, match="tolerance must be finite"):
            vote([1.0, 1.0], method=method, tolerance=math.inf)
    with pytest.raises(ValueError, match="no values"):
        vote([])
    assert vote([1, 1, 2], tolerance=5.0).support == 2  # exact voters ignore a tolerance


def test_register_a_voter() -> None:
    @register_voter("test-last")
    def last(values: tuple[Any, ...], tolerance: float | None) -> VoteResult:
        return make_result("test-last", values, [len(values) - 1], values[-1])

    try:
        assert VOTERS["test-last"] is last
        res = vote([1, 2, 3], method="test-last")
        assert (res.value, res.support, res.dissenters, res.n) == (3, 1, (0, 1), 3)
        register_voter("test-last")(last)  # the same function again is fine

        def other(values: tuple[Any, ...], tolerance: float | None) -> VoteResult:
            raise AssertionError

        with pytest.raises(ValueError, match="already registered"):
            register_voter("test-last")(other)
    finally:
        VOTERS.pop("test-last", None)


def test_result_is_frozen() -> None:
    res = vote([1, 1, 1])
    with pytest.raises(AttributeError):
        res.value = 2  # type: ignore[misc]

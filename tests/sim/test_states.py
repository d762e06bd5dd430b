"""Exact time-weighted state accounting."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from factory.sim.states import STATE_NAMES, State, StateTracker, TimeWeighted


def test_state_names_cover_the_eight_states() -> None:
    assert [s.label for s in State] == list(STATE_NAMES)
    assert len(State) == 8


@given(st.lists(st.tuples(st.floats(0, 1000), st.sampled_from(list(State))), min_size=1, max_size=60))
def test_shares_sum_to_one_and_equal_the_intervals(changes: list[tuple[float, State]]) -> None:
    tr = StateTracker(0.0)
    t = 0.0
    expected = [0.0] * 8
    current = State.STARVED
    for dt, st_ in changes:
        expected[current] += dt
        t += dt
        tr.set(st_, t)
        current = st_
    expected[current] += 7.0
    tr.close(t + 7.0)
    total = t + 7.0
    shares = tr.shares()
    assert sum(shares) == pytest.approx(1.0, abs=1e-9)
    for i in range(8):
        assert tr.acc[i] == pytest.approx(expected[i], rel=1e-9, abs=1e-9)
        assert shares[i] == pytest.approx(expected[i] / total, abs=1e-9)


def test_reset_forgets_the_past_but_keeps_the_state() -> None:
    tr = StateTracker(0.0)
    tr.set(State.PRODUCTIVE, 10.0)
    tr.reset(15.0)
    tr.set(State.BLOCKED, 20.0)
    tr.close(30.0)
    assert tr.total() == 15.0
    assert tr.acc[State.PRODUCTIVE] == 5.0 and tr.acc[State.BLOCKED] == 10.0 and tr.acc[State.STARVED] == 0.0


def test_time_weighted_mean() -> None:
    tw = TimeWeighted(0.0)
    tw.add(2, 1.0)
    tw.add(-1, 3.0)
    tw.close(5.0)
    assert tw.area == 2 * 2 + 1 * 2
    assert tw.mean() == pytest.approx(6 / 5)
    tw.reset(5.0)
    tw.close(9.0)
    assert tw.mean() == 1.0

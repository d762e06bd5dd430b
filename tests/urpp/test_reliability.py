"""Analytic references: closed forms to 1e-12, the Markov chain against a Monte Carlo of
the same chain (seeded Generator), and the bounds from zero-failure missions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from factory.reports.campaign import clopper_pearson
from factory.urpp import reliability
from factory.urpp.reliability import (
    absorption_times,
    nmr_mttf,
    nmr_reliability,
    rule_of_three,
    tmr_reliability,
)


@pytest.mark.parametrize("r", [0.0, 0.1, 0.5, 0.9, 0.99, 0.999999, 1.0])
def test_tmr_closed_form(r: float) -> None:
    assert tmr_reliability(r) == pytest.approx(3 * r**2 - 2 * r**3, abs=1e-12)
    assert nmr_reliability(3, 2, r) == tmr_reliability(r)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 7, 9])
@pytest.mark.parametrize("r", [0.3, 0.9, 0.999])
def test_nmr_reliability_against_enumeration(n: int, r: float) -> None:
    # every up/down pattern of the n modules, counted
    m = n // 2 + 1
    total = 0.0
    for pattern in range(2**n):
        up = bin(pattern).count("1")
        if up >= m:
            total += r**up * (1 - r) ** (n - up)
    assert nmr_reliability(n, r=r) == pytest.approx(total, abs=1e-12)
    assert nmr_reliability(n, 1, r) == pytest.approx(1 - (1 - r) ** n, abs=1e-12)
    assert nmr_reliability(n, n, r) == pytest.approx(r**n, abs=1e-12)


def test_nmr_beats_simplex_only_above_one_half() -> None:
    assert nmr_reliability(5, r=0.6) > 0.6 and nmr_reliability(5, r=0.4) < 0.4


@pytest.mark.parametrize("lam", [1e-6, 1e-3, 0.5, 2.0])
@pytest.mark.parametrize("mu", [0.0, 1e-3, 0.1, 10.0])
def test_tmr_mttf_closed_forms(lam: float, mu: float) -> None:
    expected = (5 * lam + mu) / (6 * lam**2)  # mu = 0: 5 / (6 lam)
    for repairers in (1, None, 3):
        got = nmr_mttf(3, lam, mu, repairers=repairers)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-12)
    if mu == 0.0:
        assert nmr_mttf(3, lam) == pytest.approx(5 / (6 * lam), rel=1e-12)


@pytest.mark.parametrize("n", [1, 3, 5, 7])
def test_mttf_without_repair_is_a_sum_of_stage_means(n: int) -> None:
    lam = 0.01
    m = n // 2 + 1
    expected = sum(1 / (k * lam) for k in range(m, n + 1))
    assert nmr_mttf(n, lam) == pytest.approx(expected, rel=1e-12)


def _monte_carlo(n: int, m: int, lam: float, mu: float, repairers: int | None, runs: int, seed: int) -> np.ndarray:
    """Absorption times of the chain: jump by jump, competing exponential clocks."""
    rng = np.random.default_rng(seed)
    times = np.empty(runs)
    for i in range(runs):
        down, t = 0, 0.0
        while n - down >= m:
            fail = (n - down) * lam
            repair = (down if repairers is None else min(down, repairers)) * mu
            total = fail + repair
            t += rng.exponential(1.0 / total)
            down += 1 if rng.random() * total < fail else -1
        times[i] = t
    return times


@pytest.mark.parametrize(
    ("n", "m", "lam", "mu", "repairers"),
    [(5, 3, 1.0, 3.0, 1), (5, 3, 1.0, 3.0, None), (7, 4, 0.5, 1.0, 2), (4, 2, 1.0, 2.0, 1), (3, 2, 1.0, 0.0, 1)],
)
def test_mttf_against_monte_carlo(n: int, m: int, lam: float, mu: float, repairers: int | None) -> None:
    times = _monte_carlo(n, m, lam, mu, repairers, runs=4000, seed=20240 + n + m)
    se = times.std(ddof=1) / math.sqrt(len(times))
    assert abs(times.mean() - nmr_mttf(n, lam, mu, m=m, repairers=repairers)) < 4 * se


def test_absorption_times_against_numpy_solve() -> None:
    rng = np.random.default_rng(7)
    for size in (1, 2, 5, 9):
        for _ in range(20):
            rates = rng.uniform(0.0, 2.0, (size, size)) * (rng.random((size, size)) < 0.6)
            exits = rng.uniform(0.1, 1.0, size)
            Q = rates - np.diag(rates.sum(axis=1) - np.diag(rates) + exits + np.diag(rates))
            np.fill_diagonal(Q, -(rates.sum(axis=1) - np.diag(rates) + exits))
            expected = np.linalg.solve(Q, -np.ones(size))
            assert np.allclose(absorption_times(rates, exits), expected, rtol=1e-10, atol=0.0)


def test_absorption_needs_a_way_out() -> None:
    with pytest.raises(ValueError, match="not certain"):
        absorption_times(np.array([[0.0, 1.0], [1.0, 0.0]]), np.array([0.0, 0.0]))
    with pytest.raises(ValueError, match=">= 0"):
        absorption_times(np.array([[0.0, -1.0], [1.0, 0.0]]), np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match="2x2"):
        absorption_times(np.zeros((2, 3)), np.array([1.0, 0.0]))


def test_more_repairers_never_hurt() -> None:
    one = nmr_mttf(7, 1e-3, 1e-1, repairers=1)
    two = nmr_mttf(7, 1e-3, 1e-1, repairers=2)
    every = nmr_mttf(7, 1e-3, 1e-1, repairers=None)
    assert one < two < every
    assert nmr_mttf(7, 1e-3, 1e-1, repairers=4) == pytest.approx(every, rel=1e-12)  # at most 4 can be down


@pytest.mark.parametrize("n", [1, 2, 10, 30, 300, 3000])
def test_rule_of_three(n: int) -> None:
    assert rule_of_three(n) == 3 / n
    exact = rule_of_three(n, exact=True)
    assert exact == pytest.approx(1 - 0.05 ** (1 / n), abs=1e-12)
    assert (1 - exact) ** n == pytest.approx(0.05, rel=1e-9)  # zero failures have probability 5 %
    # the one-sided 95 % bound is the upper end of the two-sided 90 % Clopper–Pearson interval
    assert clopper_pearson(0, n, confidence=0.90)[1] == pytest.approx(exact, rel=1e-9)
    if n >= 30:  # the rule of three is within 10 % of the exact bound, n x bound tends to -ln 0.05
        assert rule_of_three(n) == pytest.approx(exact, rel=0.1)
    if n >= 3000:
        assert n * exact == pytest.approx(-math.log(0.05), abs=0.01)


def test_urpp_does_not_import_reports() -> None:
    assert "clopper_pearson" not in reliability.__all__
    assert "reports" not in reliability.__dict__


def test_errors() -> None:
    with pytest.raises(ValueError, match=r"r .* required"):
        nmr_reliability(3)
    with pytest.raises(ValueError, match="probability"):
        nmr_reliability(3, r=1.5)
    with pytest.raises(ValueError, match="n \\(modules\\)"):
        nmr_reliability(0, r=0.5)
    with pytest.raises(ValueError, match="m \\(modules needed\\)"):
        nmr_reliability(3, 4, 0.5)
    with pytest.raises(ValueError, match="lam"):
        nmr_mttf(3, 0.0)
    with pytest.raises(ValueError, match="mu"):
        nmr_mttf(3, 1.0, -1.0)
    with pytest.raises(ValueError, match="repairers"):
        nmr_mttf(3, 1.0, 1.0, repairers=0)
    with pytest.raises(ValueError, match="n_missions"):
        rule_of_three(0)

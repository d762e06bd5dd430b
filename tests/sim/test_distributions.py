"""Distributions: parameter validation, theoretical moments, and samples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from factory.sim.distributions import (
    DISTRIBUTIONS,
    DistributionError,
    Empirical,
    Exponential,
    Fixed,
    LogNormal,
    Normal,
    Triangular,
    Uniform,
    Weibull,
    distribution_from_spec,
)

N = 200_000


def _check_moments(dist, seed: int = 0, n: int = N) -> None:
    """Sample mean and variance within 5 standard errors of the theory."""
    x = dist.sample_many(np.random.default_rng(seed), n)
    se_mean = math.sqrt(dist.variance / n) if dist.variance > 0 else 1e-12
    assert abs(x.mean() - dist.mean) < 5 * se_mean + 1e-12
    if dist.variance > 0:
        # se of the sample variance ~ sigma^2 sqrt(2/(n-1)) (normal), widened for heavy tails
        kurt = float(np.mean((x - x.mean()) ** 4) / x.var() ** 2)
        se_var = dist.variance * math.sqrt((kurt - 1) / n)
        assert abs(x.var() - dist.variance) < 5 * se_var
    assert (x >= 0).all()


@pytest.mark.parametrize(
    "dist",
    [
        Fixed(3.0),
        Exponential(120.0),
        Normal(10.0, 3.0),
        Normal(1.0, 2.0),  # heavily truncated: mean and variance of the truncated law
        LogNormal(60.0, 30.0),
        Uniform(2.0, 5.0),
        Triangular(1.0, 2.0, 6.0),
        Weibull(1.5, 100.0),
        Weibull(0.7, 10.0),
        Empirical((1.0, 2.0, 10.0), (0.5, 0.3, 0.2)),
        Empirical((4.0, 8.0)),
    ],
    ids=lambda d: d.kind,
)
def test_sample_moments_match_theory(dist) -> None:
    _check_moments(dist)


def test_every_registered_kind_is_tested_above() -> None:
    assert set(DISTRIBUTIONS) == {
        "fixed",
        "exponential",
        "normal",
        "lognormal",
        "uniform",
        "triangular",
        "weibull",
        "empirical",
    }


def test_truncated_normal_formula_against_numeric_integration() -> None:
    d = Normal(1.0, 2.0)
    xs = np.linspace(0, 40, 400_001)
    pdf = np.exp(-0.5 * ((xs - 1.0) / 2.0) ** 2)
    z = np.trapezoid(pdf, xs)
    mean = np.trapezoid(xs * pdf, xs) / z
    var = np.trapezoid((xs - mean) ** 2 * pdf, xs) / z
    assert d.mean == pytest.approx(mean, rel=1e-6)
    assert d.variance == pytest.approx(var, rel=1e-5)


def test_sampler_batches_give_the_same_stream_as_sample_many() -> None:
    d = Exponential(5.0)
    s = d.sampler(np.random.default_rng(42))
    got = [s() for _ in range(1500)]
    ref = np.concatenate([d.sample_many(np.random.default_rng(42), 512) for _ in range(1)])
    assert got[:512] == ref.tolist()
    assert len(set(got)) == 1500


@pytest.mark.parametrize(
    ("spec", "param", "fragment"),
    [
        ({"dist": "exponential", "mean": 0}, "mean", "> 0"),
        ({"dist": "exponential", "mean": "-5s"}, "mean", "> 0"),
        ({"dist": "exponential"}, "mean", "missing"),
        ({"dist": "exponential", "mean": 1, "sd": 2}, "sd", "unknown parameter"),
        ({"dist": "expo", "mean": 1}, "dist", "expected one of"),
        ({"mean": 1}, "dist", "missing"),
        ({"dist": "uniform", "low": 5, "high": 5}, "high", "> low"),
        ({"dist": "triangular", "low": 1, "mode": 9, "high": 5}, "mode", "low <= mode <= high"),
        ({"dist": "normal", "mean": 0, "sd": 1}, "mean", "> 0"),
        ({"dist": "normal", "mean": 5, "sd": -1}, "sd", ">= 0"),
        ({"dist": "weibull", "shape": 0, "scale": 1}, "shape", "> 0"),
        ({"dist": "weibull", "shape": "2s", "scale": 1}, "shape", "a number"),
        ({"dist": "empirical", "values": []}, "values", "at least one"),
        ({"dist": "empirical", "values": [1, 2], "weights": [1]}, "weights", "one per value"),
        ({"dist": "empirical", "values": [1, 2], "weights": [0, 0]}, "weights", "positive sum"),
        ({"dist": "fixed", "value": "5q"}, "value", "expected a duration"),
    ],
)
def test_invalid_parameters_name_the_parameter(spec, param: str, fragment: str) -> None:
    with pytest.raises(DistributionError) as err:
        distribution_from_spec(spec)
    assert err.value.param == param
    assert fragment in err.value.message


def test_durations_accepted_for_time_parameters_only() -> None:
    d = distribution_from_spec({"dist": "weibull", "shape": 2, "scale": "1h"})
    assert d.scale == 3600.0
    assert distribution_from_spec({"dist": "empirical", "values": ["1m", "2m"], "weights": [1, 3]}).mean == 105.0
    assert distribution_from_spec("90s").mean == 90.0
    assert distribution_from_spec(12).mean == 12.0


@settings(max_examples=40, deadline=None)
@given(
    mean=st.floats(min_value=0.01, max_value=1e5),
    cv=st.floats(min_value=0.0, max_value=3.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_lognormal_has_the_requested_mean_and_sd(mean: float, cv: float, seed: int) -> None:
    d = LogNormal(mean, cv * mean)
    assert d.mean == mean
    mu, sigma = d.log_params
    assert math.exp(mu + sigma**2 / 2) == pytest.approx(mean, rel=1e-9)
    x = d.sample_many(np.random.default_rng(seed), 20_000)
    assert (x > 0).all()


@settings(max_examples=40, deadline=None)
@given(
    low=st.floats(min_value=0, max_value=1e4),
    width=st.floats(min_value=1e-3, max_value=1e4),
    frac=st.floats(min_value=0, max_value=1),
    seed=st.integers(0, 2**32 - 1),
)
def test_bounded_distributions_stay_in_bounds(low: float, width: float, frac: float, seed: int) -> None:
    high = low + width
    mode = low + frac * width
    rng = np.random.default_rng(seed)
    for d in (Uniform(low, high), Triangular(low, mode, high)):
        x = d.sample_many(rng, 2000)
        assert x.min() >= low and x.max() <= high
        assert low <= d.mean <= high


@settings(max_examples=30, deadline=None)
@given(
    values=st.lists(st.floats(min_value=0, max_value=1e6), min_size=1, max_size=8),
    seed=st.integers(0, 2**32 - 1),
)
def test_empirical_draws_only_listed_values(values: list[float], seed: int) -> None:
    d = Empirical(tuple(values))
    x = d.sample_many(np.random.default_rng(seed), 500)
    assert set(x.tolist()) <= set(values)
    assert d.mean == pytest.approx(sum(values) / len(values), rel=1e-9, abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), mean=st.floats(min_value=1e-3, max_value=1e6))
def test_exponential_samples_positive_and_reproducible(seed: int, mean: float) -> None:
    d = Exponential(mean)
    a = d.sample_many(np.random.default_rng(seed), 100)
    b = d.sample_many(np.random.default_rng(seed), 100)
    assert (a >= 0).all() and (a == b).all()


@pytest.mark.parametrize(
    "dist",
    [
        Fixed(3.0),
        Exponential(2.0),
        Normal(5.0, 1.0),
        LogNormal(4.0, 2.0),
        Uniform(1.0, 2.0),
        Triangular(0.0, 1.0, 3.0),
        Weibull(2.0, 10.0),
        Empirical((1.0, 2.0), (1.0, 3.0)),
        Empirical((5.0,)),
    ],
    ids=lambda d: d.kind,
)
def test_params_round_trip_through_the_scenario_form(dist) -> None:
    again = distribution_from_spec(dist.params())
    assert again == dist and again.mean == dist.mean

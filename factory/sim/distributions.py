"""Random-variate distributions as declared in scenario tables.

Each distribution is a frozen dataclass with its parameters, its theoretical
``mean`` and ``variance`` (used by tests against queueing theory and by capacity
calculations), ``sample(rng)`` for one draw and ``sampler(rng)`` for a fast
callable that draws in batches from one stream.

Parameter names (what a scenario writes after ``dist = "..."``):

=============  =====================================================
``fixed``      ``value``
``exponential``  ``mean``
``normal``     ``mean``, ``sd`` (truncated at 0 by rejection; ``mean > 0``)
``lognormal``  ``mean``, ``sd`` (of the variable itself, not of its log)
``uniform``    ``low``, ``high``
``triangular`` ``low``, ``mode``, ``high``
``weibull``    ``shape``, ``scale``
``empirical``  ``values``, optional ``weights``
=============  =====================================================

Time-valued parameters (all but ``shape`` and ``weights``) accept duration
strings when built with :func:`distribution_from_spec` (``time=True``), and are at
most 100 years (:data:`~factory.sim.timeparse.MAX_DURATION_S`). The other
parameters are finite numbers of magnitude at most :data:`MAX_PARAMETER`; a
Weibull ``shape`` is at least :data:`MIN_WEIBULL_SHAPE` and a lognormal ``sd`` at
most :data:`MAX_LOGNORMAL_CV` times its ``mean``, so means, variances and draws stay
finite.

>>> d = distribution_from_spec({"dist": "exponential", "mean": "2m"})
>>> d.mean
120.0
>>> import numpy as np
>>> s = d.sampler(np.random.default_rng(1))
>>> s() > 0
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .timeparse import DurationError, parse_duration

__all__ = [
    "DISTRIBUTIONS",
    "MAX_LOGNORMAL_CV",
    "MAX_PARAMETER",
    "MIN_WEIBULL_SHAPE",
    "Distribution",
    "DistributionError",
    "Empirical",
    "Exponential",
    "Fixed",
    "LogNormal",
    "Normal",
    "Sampler",
    "Triangular",
    "Uniform",
    "Weibull",
    "distribution_from_spec",
]

#: Draws fetched from the generator at once by a :class:`Sampler`.
BATCH = 512
#: Largest magnitude of a parameter that is not a time (``shape``, ``weights``).
MAX_PARAMETER = 1e12
#: Smallest Weibull shape: below it ``Gamma(1 + 2/shape)`` (the variance) overflows.
MIN_WEIBULL_SHAPE = 0.1
#: Largest coefficient of variation (``sd / mean``) of a lognormal.
MAX_LOGNORMAL_CV = 1e6


class DistributionError(ValueError):
    """Invalid distribution parameters; ``param`` names the offending key."""

    def __init__(self, param: str, message: str) -> None:
        super().__init__(f"{param}: {message}")
        self.param = param
        self.message = message


Sampler = Callable[[], float]


class _BatchSampler:
    """Draws ``BATCH`` variates at a time and hands them out one by one."""

    __slots__ = ("_dist", "_it", "_rng")

    def __init__(self, dist: Distribution, rng: np.random.Generator) -> None:
        self._dist = dist
        self._rng = rng
        self._it: Iterator[float] = iter(())

    def __call__(self) -> float:
        try:
            return next(self._it)
        except StopIteration:
            self._it = iter(self._dist.sample_many(self._rng, BATCH).tolist())
            return next(self._it)


class _ConstSampler:
    __slots__ = ("value",)

    def __init__(self, value: float) -> None:
        self.value = value

    def __call__(self) -> float:
        return self.value


@dataclass(frozen=True)
class Distribution:
    """Base class. Subclasses set ``kind`` and implement ``sample_many``."""

    kind: ClassVar[str] = ""
    #: Parameters that are durations (accept "90s" etc. when ``time=True``).
    time_params: ClassVar[tuple[str, ...]] = ()
    #: Parameters that are plain numbers (or lists of numbers).
    plain_params: ClassVar[tuple[str, ...]] = ()
    #: Parameters that may be omitted.
    optional_params: ClassVar[tuple[str, ...]] = ()

    @property
    def mean(self) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def variance(self) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def scv(self) -> float:
        """Squared coefficient of variation ``variance / mean**2``."""
        m = self.mean
        return self.variance / (m * m) if m else math.inf

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def sample(self, rng: np.random.Generator) -> float:
        """One draw."""
        return float(self.sample_many(rng, 1)[0])

    def sampler(self, rng: np.random.Generator) -> Sampler:
        """A callable returning successive draws from ``rng`` (batched)."""
        return _BatchSampler(self, rng)

    def params(self) -> dict[str, Any]:
        """The parameters as a scenario would write them (``dist`` included)."""
        out: dict[str, Any] = {"dist": self.kind}
        for name in (*self.time_params, *self.plain_params):
            value = getattr(self, name)
            if value is None:
                continue
            out[name] = list(value) if isinstance(value, tuple) else value
        return out


def _positive(param: str, v: float) -> None:
    if not v > 0:
        raise DistributionError(param, f"got {v!r} (expected a value > 0)")


def _nonneg(param: str, v: float) -> None:
    if not v >= 0:
        raise DistributionError(param, f"got {v!r} (expected a value >= 0)")


@dataclass(frozen=True)
class Fixed(Distribution):
    """Always ``value``."""

    value: float
    kind: ClassVar[str] = "fixed"
    time_params: ClassVar[tuple[str, ...]] = ("value",)

    def __post_init__(self) -> None:
        _nonneg("value", self.value)

    @property
    def mean(self) -> float:
        return self.value

    @property
    def variance(self) -> float:
        return 0.0

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return np.full(n, self.value)

    def sample(self, rng: np.random.Generator) -> float:
        return self.value

    def sampler(self, rng: np.random.Generator) -> Sampler:
        return _ConstSampler(self.value)


@dataclass(frozen=True)
class Exponential(Distribution):
    """Exponential with the given ``mean``."""

    mean_: float = field(metadata={"name": "mean"})
    kind: ClassVar[str] = "exponential"
    time_params: ClassVar[tuple[str, ...]] = ("mean",)

    def __post_init__(self) -> None:
        _positive("mean", self.mean_)

    @property
    def mean(self) -> float:
        return self.mean_

    @property
    def variance(self) -> float:
        return self.mean_ * self.mean_

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.exponential(self.mean_, n)

    def params(self) -> dict[str, Any]:
        return {"dist": self.kind, "mean": self.mean_}


@dataclass(frozen=True)
class Normal(Distribution):
    """Normal(``mean``, ``sd``) truncated at 0 (negative draws are redrawn)."""

    mu: float
    sd: float
    kind: ClassVar[str] = "normal"
    time_params: ClassVar[tuple[str, ...]] = ("mean", "sd")

    def __post_init__(self) -> None:
        _positive("mean", self.mu)
        _nonneg("sd", self.sd)

    def _trunc(self) -> tuple[float, float]:
        if self.sd == 0:
            return 0.0, 1.0
        alpha = -self.mu / self.sd
        z = 0.5 * math.erfc(alpha / math.sqrt(2.0))  # P(X > 0)
        pdf = math.exp(-0.5 * alpha * alpha) / math.sqrt(2.0 * math.pi)
        return alpha, pdf / z

    @property
    def mean(self) -> float:
        _, lam = self._trunc()
        return self.mu + self.sd * lam if self.sd else self.mu

    @property
    def variance(self) -> float:
        if self.sd == 0:
            return 0.0
        alpha, lam = self._trunc()
        return self.sd * self.sd * (1.0 + alpha * lam - lam * lam)

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:
        x = rng.normal(self.mu, self.sd, n)
        bad = x < 0
        while bad.any():
            x[bad] = rng.normal(self.mu, self.sd, int(bad.sum()))
            bad = x < 0
        return x

    def params(self) -> dict[str, Any]:
        return {"dist": self.kind, "mean": self.mu, "sd": self.sd}


@dataclass(frozen=True)
class LogNormal(Distribution):
    """Lognormal with the given ``mean`` and ``sd`` of the variable itself."""

    m: float
    sd: float
    kind: ClassVar[str] = "lognormal"
    time_params: ClassVar[tuple[str, ...]] = ("mean", "sd")

    def __post_init__(self) -> None:
        _positive("mean", self.m)
        _nonneg("sd", self.sd)
        if self.sd > MAX_LOGNORMAL_CV * self.m:
            raise DistributionError(
                "sd", f"got {self.sd!r} (expected at most {MAX_LOGNORMAL_CV:g} times the mean {self.m!r})"
            )

    @property
    def mean(self) -> float:
        return self.m

    @property
    def variance(self) -> float:
        return self.sd * self.sd

    @property
    def log_params(self) -> tuple[float, float]:
        """(mu, sigma) of the underlying normal."""
        s2 = math.log1p((self.sd / self.m) ** 2)
        return math.log(self.m) - 0.5 * s2, math.sqrt(s2)

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:
        mu, sigma = self.log_params
        return rng.lognormal(mu, sigma, n)

    def params(self) -> dict[str, Any]:
        return {"dist": self.kind, "mean": self.m, "sd": self.sd}


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform on [``low``, ``high``]."""

    low: float
    high: float
    kind: ClassVar[str] = "uniform"
    time_params: ClassVar[tuple[str, ...]] = ("low", "high")

    def __post_init__(self) -> None:
        _nonneg("low", self.low)
        if not self.high > self.low:
            raise DistributionError("high", f"got {self.high!r} (expected a value > low = {self.low!r})")

    @property
    def mean(self) -> float:
        return 0.5 * (self.low + self.high)

    @property
    def variance(self) -> float:
        return (self.high - self.low) ** 2 / 12.0

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(self.low, self.high, n)


@dataclass(frozen=True)
class Triangular(Distribution):
    """Triangular with ``low`` <= ``mode`` <= ``high`` (``low < high``)."""

    low: float
    mode: float
    high: float
    kind: ClassVar[str] = "triangular"
    time_params: ClassVar[tuple[str, ...]] = ("low", "mode", "high")

    def __post_init__(self) -> None:
        _nonneg("low", self.low)
        if not self.high > self.low:
            raise DistributionError("high", f"got {self.high!r} (expected a value > low = {self.low!r})")
        if not self.low <= self.mode <= self.high:
            raise DistributionError(
                "mode",
                f"got {self.mode!r} (expected low <= mode <= high, {self.low!r}..{self.high!r})",
            )

    @property
    def mean(self) -> float:
        return (self.low + self.mode + self.high) / 3.0

    @property
    def variance(self) -> float:
        a, c, b = self.low, self.mode, self.high
        return (a * a + b * b + c * c - a * b - a * c - b * c) / 18.0

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.triangular(self.low, self.mode, self.high, n)


@dataclass(frozen=True)
class Weibull(Distribution):
    """Weibull with ``shape`` k and ``scale`` lambda (a time)."""

    shape: float
    scale: float
    kind: ClassVar[str] = "weibull"
    time_params: ClassVar[tuple[str, ...]] = ("scale",)
    plain_params: ClassVar[tuple[str, ...]] = ("shape",)

    def __post_init__(self) -> None:
        _positive("shape", self.shape)
        _positive("scale", self.scale)
        if self.shape < MIN_WEIBULL_SHAPE:
            raise DistributionError("shape", f"got {self.shape!r} (expected a value >= {MIN_WEIBULL_SHAPE:g})")

    @property
    def mean(self) -> float:
        return self.scale * math.gamma(1.0 + 1.0 / self.shape)

    @property
    def variance(self) -> float:
        g1 = math.gamma(1.0 + 1.0 / self.shape)
        g2 = math.gamma(1.0 + 2.0 / self.shape)
        return self.scale * self.scale * (g2 - g1 * g1)

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return self.scale * rng.weibull(self.shape, n)


@dataclass(frozen=True)
class Empirical(Distribution):
    """Discrete choice among ``values`` with optional ``weights`` (default equal)."""

    values: tuple[float, ...]
    weights: tuple[float, ...] | None = None
    kind: ClassVar[str] = "empirical"
    time_params: ClassVar[tuple[str, ...]] = ("values",)
    plain_params: ClassVar[tuple[str, ...]] = ("weights",)
    optional_params: ClassVar[tuple[str, ...]] = ("weights",)

    def __post_init__(self) -> None:
        if len(self.values) == 0:
            raise DistributionError("values", "got an empty list (expected at least one value)")
        for v in self.values:
            if not v >= 0:
                raise DistributionError("values", f"got {v!r} (expected values >= 0)")
        if self.weights is not None:
            if len(self.weights) != len(self.values):
                raise DistributionError(
                    "weights",
                    f"got {len(self.weights)} weights (expected one per value, {len(self.values)})",
                )
            for w in self.weights:
                if not (w >= 0 and math.isfinite(w)):
                    raise DistributionError("weights", f"got {w!r} (expected weights >= 0)")
            if not sum(self.weights) > 0:
                raise DistributionError("weights", "all weights are 0 (expected a positive sum)")

    def _p(self) -> np.ndarray:
        if self.weights is None:
            return np.full(len(self.values), 1.0 / len(self.values))
        w = np.asarray(self.weights, dtype=float)
        return w / w.sum()

    @property
    def mean(self) -> float:
        return float(np.dot(self._p(), self.values))

    @property
    def variance(self) -> float:
        p = self._p()
        v = np.asarray(self.values, dtype=float)
        m = float(np.dot(p, v))
        return float(np.dot(p, (v - m) ** 2))

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:
        v = np.asarray(self.values, dtype=float)
        return v[rng.choice(len(v), size=n, p=self._p())]


#: Distribution classes by the name a scenario writes after ``dist``.
DISTRIBUTIONS: dict[str, type[Distribution]] = {
    cls.kind: cls for cls in (Fixed, Exponential, Normal, LogNormal, Uniform, Triangular, Weibull, Empirical)
}

# Scenario parameter name -> dataclass constructor argument, where they differ.
_ARG_NAMES: dict[str, dict[str, str]] = {
    "exponential": {"mean": "mean_"},
    "normal": {"mean": "mu"},
    "lognormal": {"mean": "m"},
}


def _number(param: str, value: object, time: bool) -> float:
    if time:
        try:
            return parse_duration(value)
        except DurationError as exc:
            raise DistributionError(param, str(exc)) from None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DistributionError(param, f"got {value!r} (expected a number)")
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range
        v = math.inf
    if not math.isfinite(v):
        raise DistributionError(param, f"got {value!r} (expected a finite number)")
    if abs(v) > MAX_PARAMETER:
        raise DistributionError(param, f"got {value!r} (expected a number of magnitude at most {MAX_PARAMETER:g})")
    return v


def _numbers(param: str, value: object, time: bool) -> tuple[float, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise DistributionError(param, f"got {value!r} (expected a list of numbers)")
    return tuple(_number(param, v, time) for v in value)


def distribution_from_spec(spec: Mapping[str, Any] | str | float, *, time: bool = True) -> Distribution:
    """Build a distribution from a scenario table such as ``{dist="exponential", mean="5m"}``.

    With ``time=True`` the time-valued parameters accept duration strings and
    must not be negative. A bare number or duration string is shorthand for
    ``fixed``.

    Raises:
        DistributionError: naming the offending parameter.
    """
    if not isinstance(spec, Mapping):
        value = _number("value", spec, time)
        return Fixed(value)
    kind = spec.get("dist")
    if kind is None:
        raise DistributionError("dist", f"missing (expected one of: {', '.join(DISTRIBUTIONS)})")
    cls = DISTRIBUTIONS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise DistributionError("dist", f"got {kind!r} (expected one of: {', '.join(DISTRIBUTIONS)})")
    allowed = (*cls.time_params, *cls.plain_params)
    for key in spec:
        if key != "dist" and key not in allowed:
            raise DistributionError(str(key), f"unknown parameter of {kind!r} (expected: {', '.join(allowed)})")
    kwargs: dict[str, Any] = {}
    names = _ARG_NAMES.get(kind, {})
    for param in allowed:
        if param not in spec:
            if param in cls.optional_params:
                continue
            raise DistributionError(param, f"missing (the {kind!r} distribution needs {', '.join(allowed)})")
        raw = spec[param]
        is_time = time and param in cls.time_params
        if param in ("values", "weights"):
            kwargs[names.get(param, param)] = _numbers(param, raw, is_time)
        else:
            kwargs[names.get(param, param)] = _number(param, raw, is_time)
    try:
        return cls(**kwargs)
    except DistributionError as exc:
        raw = spec.get(exc.param)
        if isinstance(raw, str) and exc.message.startswith("got ") and " (" in exc.message:
            # show the value as written ("-5s"), not as parsed (-5.0)
            raise DistributionError(exc.param, f"got {raw!r}{exc.message[exc.message.index(' (') :]}") from None
        raise

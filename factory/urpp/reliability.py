"""Analytic references for the URPP: n-modular redundancy, its mean time to failure, and
bounds of a failure probability from mission counts.

* :func:`nmr_reliability` — ``R_sys = sum_{k>=m} C(n,k) r^k (1-r)^(n-k)``: a system of
  ``n`` independent modules of reliability ``r`` that works while at least ``m`` work
  (majority voting: ``m = n // 2 + 1``); :func:`tmr_reliability` is ``3r^2 - 2r^3``.
* :func:`nmr_mttf` — the mean time to failure of the same system with exponential
  module lifetimes (rate ``lam``, 1/s) and exponential repairs (rate ``mu``, 1/s, per
  repairer), from its absorbing continuous-time Markov chain. Closed forms it
  reproduces: TMR without repair ``5 / (6 lam)``; with repair ``(5 lam + mu) / (6 lam^2)``.
* :func:`rule_of_three` — with no failure in ``n`` missions, ``3/n`` is an approximate
  95 % upper bound of the failure probability (``1 - 0.05^(1/n)`` exactly).

Monte Carlo estimates of mission reliability are compared with these in the
exact (Clopper–Pearson) interval of :func:`factory.reports.campaign.clopper_pearson`
(``urpp`` does not import ``reports``: the command that prints both does).

>>> round(tmr_reliability(0.9), 12), round(nmr_reliability(5, r=0.9), 6)
(0.972, 0.99144)
>>> lam, mu = 1e-4, 1e-2
>>> abs(nmr_mttf(3, lam, mu) - (5 * lam + mu) / (6 * lam**2)) < 1e-6 * nmr_mttf(3, lam, mu)
True
>>> rule_of_three(300), round(rule_of_three(300, exact=True), 6)
(0.01, 0.009936)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "absorption_times",
    "nmr_mttf",
    "nmr_reliability",
    "rule_of_three",
    "tmr_reliability",
]


def _majority(n: int, m: int | None) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n (modules) must be an integer >= 1, got {n!r}")
    if m is None:
        return n // 2 + 1
    if isinstance(m, bool) or not isinstance(m, int) or not 1 <= m <= n:
        raise ValueError(f"m (modules needed) must be an integer in [1, n={n}], got {m!r}")
    return m


def nmr_reliability(n: int, m: int | None = None, r: float | None = None) -> float:
    """Probability that at least ``m`` of ``n`` independent modules, each working with probability ``r``, work.

    ``m`` defaults to the majority ``n // 2 + 1``; ``r`` (dimensionless, in [0, 1]) is
    required: ``nmr_reliability(3, 2, 0.9)`` or ``nmr_reliability(3, r=0.9)``.

    >>> nmr_reliability(3, 2, 0.9) == nmr_reliability(3, r=0.9)
    True
    >>> nmr_reliability(4, 1, 0.5)
    0.9375
    """
    m = _majority(n, m)
    if r is None:
        raise ValueError("r (module reliability) is required")
    r = float(r)
    if not 0.0 <= r <= 1.0:
        raise ValueError(f"r must be a probability in [0, 1], got {r!r}")
    return math.fsum(math.comb(n, k) * r**k * (1.0 - r) ** (n - k) for k in range(m, n + 1))


def tmr_reliability(r: float) -> float:
    """Triple modular redundancy with a perfect voter: ``3 r^2 - 2 r^3`` (2 of 3 modules work).

    >>> tmr_reliability(0.5)
    0.5
    """
    return nmr_reliability(3, 2, r)


def nmr_mttf(n: int, lam: float, mu: float = 0.0, m: int | None = None, repairers: int | None = 1) -> float:
    """Mean time to failure (s) of ``n``-modular redundancy needing ``m`` working modules (majority by default).

    Each working module fails at rate ``lam`` (1/s, exponential lifetimes); a failed
    module is repaired at rate ``mu`` (1/s) by one of ``repairers`` repairers: with
    ``j`` modules down, ``min(j, repairers)`` are in repair (``repairers=None``: one per
    failed module). The default is a **single repairer** (``repairers=1``), the model of
    the closed form ``(5 lam + mu) / (6 lam^2)`` for TMR (for TMR, where only one module
    may be down, the number of repairers makes no difference). The system fails when
    fewer than ``m`` modules work; states ``j = 0 .. n - m`` modules down are transient,
    and the expected times to absorption ``t`` solve ``Q t = -1`` over them (``Q`` the
    generator restricted to the transient states; see :func:`absorption_times`),
    starting with all modules working.

    >>> lam = 2e-3
    >>> abs(nmr_mttf(3, lam) - 5 / (6 * lam)) < 1e-9
    True
    >>> round(nmr_mttf(1, 0.5), 12)  # simplex: 1 / lam
    2.0
    """
    m = _majority(n, m)
    lam, mu = float(lam), float(mu)
    if not (math.isfinite(lam) and lam > 0.0):
        raise ValueError(f"lam (failure rate, 1/s) must be finite and > 0, got {lam!r}")
    if not (math.isfinite(mu) and mu >= 0.0):
        raise ValueError(f"mu (repair rate, 1/s) must be finite and >= 0, got {mu!r}")
    if repairers is not None and (isinstance(repairers, bool) or not isinstance(repairers, int) or repairers < 1):
        raise ValueError(f"repairers must be an integer >= 1 or None (one per failed module), got {repairers!r}")
    size = n - m + 1  # transient states: 0 .. n - m modules down
    rates = np.zeros((size, size))  # rates between transient states
    exits = np.zeros(size)  # rates into the absorbing (failed) state
    for j in range(size):
        fail = (n - j) * lam
        if j + 1 < size:
            rates[j, j + 1] = fail
        else:
            exits[j] = fail
        if j > 0:
            rates[j, j - 1] = min(j, repairers if repairers is not None else j) * mu
    return float(absorption_times(rates, exits)[0])


def absorption_times(rates: np.ndarray, exits: np.ndarray) -> np.ndarray:
    """Expected times to absorption (s) of an absorbing CTMC, from each transient state.

    ``rates[i, j]`` (1/s) is the rate from transient state ``i`` to transient state
    ``j`` (the diagonal is ignored), ``exits[i]`` the rate from ``i`` into absorption.
    The times solve ``-Q t = 1`` with ``Q`` the generator over the transient states;
    the elimination is done the Grassmann–Taksar–Heyman way (each pivot recomputed as
    the sum of its state's outgoing rates in the reduced chain, so nothing is
    subtracted), which keeps full relative accuracy even when repairs are many orders
    of magnitude faster than failures (there ``Q`` is nearly singular and a plain
    ``numpy.linalg.solve`` loses about ``log10(mu / lam)`` digits).

    >>> t = absorption_times(np.array([[0.0, 3.0], [1.0, 0.0]]), np.array([0.0, 2.0]))  # TMR, lam = mu = 1
    >>> [round(float(x), 9) for x in t]  # (5 lam + mu) / (6 lam^2) = 1 from all up
    [1.0, 0.666666667]
    """
    R = np.array(rates, dtype=np.float64)
    e = np.array(exits, dtype=np.float64)
    size = len(e)
    if R.shape != (size, size):
        raise ValueError(f"rates must be a {size}x{size} matrix, got shape {R.shape}")
    if (R < 0).any() or (e < 0).any() or not (np.isfinite(R).all() and np.isfinite(e).all()):
        raise ValueError("rates and exits must be finite and >= 0")
    np.fill_diagonal(R, 0.0)
    b = np.ones(size)
    out = np.zeros(size)
    for k in range(size):  # eliminate state k from the states after it
        out[k] = e[k] + R[k, k + 1 :].sum()
        if out[k] <= 0.0:
            raise ValueError(f"absorption is not certain: state {k} cannot reach the absorbing state")
        w = R[k + 1 :, k] / out[k]
        R[k + 1 :, k + 1 :] += np.outer(w, R[k, k + 1 :])
        e[k + 1 :] += w * e[k]
        b[k + 1 :] += w * b[k]
        R[k + 1 :, k] = 0.0
        tail = R[k + 1 :, k + 1 :]
        np.fill_diagonal(tail, 0.0)  # a return to the same state is not a transition
    t = np.zeros(size)
    for k in range(size - 1, -1, -1):
        t[k] = (b[k] + R[k, k + 1 :] @ t[k + 1 :]) / out[k]
    return t


def rule_of_three(n_missions: int, exact: bool = False) -> float:
    """95 % upper confidence bound of a failure probability after ``n_missions`` missions without failure.

    ``3 / n`` (the rule of three, good for ``n`` beyond about 30); ``exact=True`` gives
    ``1 - 0.05^(1/n)``, the one-sided 95 % (Clopper–Pearson) bound, whose ``n`` times
    tends to ``-ln 0.05 = 2.996``.

    >>> rule_of_three(1, exact=True)
    0.95
    """
    if isinstance(n_missions, bool) or not isinstance(n_missions, int) or n_missions < 1:
        raise ValueError(f"n_missions must be an integer >= 1, got {n_missions!r}")
    if exact:
        return -math.expm1(math.log(0.05) / n_missions)
    return 3.0 / n_missions

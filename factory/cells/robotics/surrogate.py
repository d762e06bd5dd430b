"""Surrogate outcome tables of the robot sub-simulations, built from physics runs and cached on disk.

A station at ``fidelity = "surrogate"`` does not run pymunk or the insertion model per operation: it
looks its outcome up in a table built once from physics runs on sampled inputs and stored as ``.npz``
under a cache folder, keyed by the sha256 of the physics parameters (and of the table layout), so every
run and replication with the same parameters reuses it.

* **Grip table** (:class:`GripTable`): inputs part mass ``m`` (kg), friction ``mu`` and squeeze force
  ``F`` (N, after wear). Axes: ``m`` and ``F`` on coarse grids spanning their ranges, and the safety
  factor ``r = 2 mu F / (m (g + a))`` (1 at the Coulomb hold limit) on a fine grid. Along every ``r``
  line the physics is sampled on a coarse grid and every change of outcome is located by bisection to
  the fine spacing, so the held / dropped / crushed boundaries are sharp. A query interpolates the
  one-hot outcomes multilinearly (a probability for each outcome, sampled by the station from its
  ``outcome`` stream) and the episode duration (s).
* **Insertion table** (:class:`InsertTable`): inputs the tilt (rad, coarse grid) and the lateral error
  (mm, fine grid with bisected boundaries); outcome probabilities of success / jam / wedge / miss.

Values outside a table's ranges are clamped to its edge.

>>> import numpy as np
>>> nodes = np.array([0.0, 1.0, 2.0])
>>> [(int(i), round(float(w), 2)) for i, w in zip(*_frac(np.array([0.5, 2.5]), nodes))]
[(0, 0.5), (1, 1.0)]
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...atomic import atomic_path
from ...robots.gripping import GRAVITY_M_S2, grip_trial
from ...robots.insertion import RCC, Hole, Peg, insert

__all__ = [
    "GRIP_OUTCOMES",
    "INSERT_OUTCOMES",
    "GripSpec",
    "GripTable",
    "InsertSpec",
    "InsertTable",
    "default_cache_dir",
    "grip_physics",
    "insert_physics",
    "load_or_build",
    "table_path",
]

FloatArray = NDArray[np.float64]
GRIP_OUTCOMES = ("held", "dropped", "crushed")
INSERT_OUTCOMES = ("success", "jam", "wedge", "miss")
#: Layout version of the tables (part of the cache key).
TABLE_VERSION = 1
#: Coarse physics samples along a bisected axis, and fine nodes of the table along it.
COARSE = 12
FINE = 129


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/factory/surrogates``, else ``~/.cache/factory/surrogates``."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "factory" / "surrogates"


def _key(kind: str, params: dict[str, Any]) -> str:
    text = json.dumps(
        {"kind": kind, "version": TABLE_VERSION, "coarse": COARSE, "fine": FINE, **params}, sort_keys=True
    )
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class GripSpec:
    """Physics parameters of the grip episodes and the input ranges of the table (SI units)."""

    mode: str
    crush_limit_n: float
    accel_m_s2: float
    lift_m: float
    transfer_m: float
    mass_kg: tuple[float, float]
    mu: tuple[float, float]
    force_n: tuple[float, float]
    n_mass: int = 3
    n_force: int = 5

    def key(self) -> str:
        """sha256 of the physics parameters and the table layout."""
        return _key("grip", asdict(self))

    def g_a(self) -> float:
        return GRAVITY_M_S2 + self.accel_m_s2


@dataclass(frozen=True)
class InsertSpec:
    """Physics parameters of the peg-in-hole insertion and the input ranges of the table (mm, rad, N)."""

    peg: Peg
    hole: Hole
    rcc: RCC
    mu: float
    depth_mm: float
    max_push_n: float
    lateral_mm: float
    tilt_rad: float
    n_tilt: int = 9

    def key(self) -> str:
        """sha256 of the physics parameters and the table layout."""
        return _key("insert", asdict(self))


def grip_physics(spec: GripSpec, mass_kg: float, mu: float, force_n: float) -> tuple[int, float]:
    """One pymunk grip episode: (index into :data:`GRIP_OUTCOMES`, duration s)."""
    res = grip_trial(
        mass_kg=mass_kg,
        mu=mu,
        force_n=force_n,
        mode=spec.mode,  # type: ignore[arg-type]
        crush_limit_n=spec.crush_limit_n,
        lift_accel_m_s2=spec.accel_m_s2,
        lift_height_m=spec.lift_m,
        transfer_m=spec.transfer_m,
    )
    return GRIP_OUTCOMES.index(res.outcome), res.duration_s


def insert_physics(spec: InsertSpec, lateral_mm: float, tilt_rad: float) -> int:
    """One quasi-static insertion: index into :data:`INSERT_OUTCOMES`."""
    res = insert(
        peg=spec.peg,
        hole=spec.hole,
        rcc=spec.rcc,
        lateral_error_mm=lateral_mm,
        tilt_rad=tilt_rad,
        mu=spec.mu,
        depth_mm=spec.depth_mm,
        max_push_n=spec.max_push_n,
    )
    return INSERT_OUTCOMES.index(res.outcome)


def _line(f: Callable[[float], tuple[int, float]], lo: float, hi: float) -> tuple[NDArray[np.int64], FloatArray]:
    """Outcome codes and values of ``f`` on ``FINE`` nodes of [lo, hi]: coarse samples, bisected changes."""
    xs = list(np.linspace(lo, hi, COARSE))
    samples = {x: f(x) for x in xs}
    tol = (hi - lo) / (FINE - 1) / 2
    for a, b in itertools.pairwise(xs):
        ca, cb = samples[a][0], samples[b][0]
        while ca != cb and b - a > tol:
            mid = 0.5 * (a + b)
            samples[mid] = f(mid)
            if samples[mid][0] == ca:
                a = mid
            else:
                b, cb = mid, samples[mid][0]
    sx = np.array(sorted(samples))
    fine = np.linspace(lo, hi, FINE)
    j = np.clip(np.searchsorted(sx, fine), 1, len(sx) - 1)
    nearest = np.where(fine - sx[j - 1] <= sx[j] - fine, j - 1, j)
    codes = np.array([samples[float(sx[i])][0] for i in nearest], dtype=np.int64)
    vals = np.array([samples[float(sx[i])][1] for i in nearest], dtype=float)
    return codes, vals


def _frac(x: FloatArray, nodes: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
    """Lower node index and weight of the upper node for ``x`` on the uniform grid ``nodes`` (clamped)."""
    n = len(nodes)
    if n == 1:
        return np.zeros(np.shape(x), dtype=np.intp), np.zeros(np.shape(x))
    t = np.subtract(x, nodes[0])
    t /= nodes[-1] - nodes[0]
    t *= n - 1
    t = np.minimum(np.maximum(t, 0.0, out=t), n - 1, out=t) if np.ndim(t) else min(max(t, 0.0), n - 1.0)
    i = np.minimum(np.asarray(t).astype(np.intp), n - 2)
    return i, t - i


def _frac_uniform(x: FloatArray, nodes: FloatArray, weight: bool = True) -> Any:
    """:func:`_frac` of a 1-D array on a grid of at least 2 nodes, in fewer passes (up to rounding); only
    the lower node index without ``weight``."""
    n = len(nodes)
    scale = (n - 1) / float(nodes[-1] - nodes[0])
    t = np.multiply(x, scale)
    t -= float(nodes[0]) * scale
    np.maximum(t, 0.0, out=t)
    np.minimum(t, n - 1.0, out=t)
    i = t.astype(np.intp)
    np.minimum(i, n - 2, out=i)
    if not weight:
        return i
    t -= i
    return i, t


def _corners(size: int, weight: Any) -> tuple[int, ...]:
    """The corners (0 lower, 1 upper) of one axis that can carry weight: both, unless the axis has a
    single node or the upper node's weight is one number, exactly 0 or 1 (the other corner adds 0)."""
    if size == 1:
        return (0,)
    if np.ndim(weight) == 0:
        if weight == 0.0:
            return (0,)
        if weight == 1.0:
            return (1,)
    return (0, 1)


def _interp(table: FloatArray, coords: list[tuple[Any, Any]]) -> FloatArray:
    """Multilinear interpolation of ``table`` (axes first, then values) at fractional coordinates.

    ``coords`` holds one (lower node index, weight of the upper node) pair per axis, as :func:`_frac`
    gives them; the pairs broadcast against each other (a scalar pair: the same point on that axis).
    The corners are gathered from the flattened table by flat index (one ``take`` per corner); corners
    of weight 0 (see :func:`_corners`) are left out, which changes no sum.
    """
    d = len(coords)
    shape = table.shape[:d]
    flat = table.reshape(math.prod(shape), -1)
    strides = [math.prod(shape[ax + 1 :]) for ax in range(d)]
    base: Any = 0
    for (i, _), stride in zip(coords, strides, strict=True):
        base = base + i * stride
    out: FloatArray | None = None
    axes = [_corners(shape[ax], coords[ax][1]) for ax in range(d)]
    weights = [(1.0 - f if 0 in ax else None, f) for (_, f), ax in zip(coords, axes, strict=True)]
    for corner in itertools.product(*axes):
        w: Any = 1.0
        off = 0
        for ax, up in enumerate(corner):
            w = w * weights[ax][up]
            off += up * strides[ax]
        term = np.take(flat, base + off, axis=0)
        term *= np.asarray(w)[..., None]
        if out is None:
            out = term
        else:
            out += term
    assert out is not None
    return out if table.ndim > d else out[..., 0]


class _Table:
    kind = ""
    arrays: tuple[str, ...] = ()

    def __init__(self, key: str, **arrays: FloatArray) -> None:
        self.key = key
        for name in self.arrays:
            setattr(self, name, np.asarray(arrays[name], dtype=float))

    def save(self, path: Path) -> None:
        """Write the table to ``path`` (.npz, atomically)."""
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, key=np.array(self.key), **{n: getattr(self, n) for n in self.arrays})

    @classmethod
    def load(cls, path: Path, key: str) -> Any:
        """The table stored at ``path``, or ``None`` if it is missing, unreadable or for another key."""
        try:
            with np.load(path) as data:
                if str(data["key"]) != key:
                    return None
                return cls(key, **{n: data[n] for n in cls.arrays})
        except (OSError, KeyError, ValueError):
            return None


class GripTable(_Table):
    """Grip outcomes over (mass kg, force N, safety factor r): ``probs`` (n_m, n_f, FINE, 3), ``duration`` (s)."""

    kind = "grip"
    arrays = ("mass_nodes", "force_nodes", "r_nodes", "probs", "duration", "g_a")
    mass_nodes: FloatArray
    force_nodes: FloatArray
    r_nodes: FloatArray
    probs: FloatArray
    duration: FloatArray
    g_a: FloatArray

    @classmethod
    def build(cls, spec: GripSpec) -> GripTable:
        """Run the physics on the sampled inputs of ``spec``."""
        g_a = spec.g_a()
        m_nodes = np.linspace(*spec.mass_kg, spec.n_mass if spec.mass_kg[1] > spec.mass_kg[0] else 1)
        f_nodes = np.linspace(*spec.force_n, spec.n_force if spec.force_n[1] > spec.force_n[0] else 1)
        r_lo = 2 * spec.mu[0] * spec.force_n[0] / (spec.mass_kg[1] * g_a)
        r_hi = max(2 * spec.mu[1] * spec.force_n[1] / (spec.mass_kg[0] * g_a), 1.01 * r_lo)
        probs = np.zeros((len(m_nodes), len(f_nodes), FINE, len(GRIP_OUTCOMES)))
        dur = np.zeros((len(m_nodes), len(f_nodes), FINE))
        for a, m in enumerate(m_nodes):
            for b, force in enumerate(f_nodes):

                def f(r: float, m: float = float(m), force: float = float(force)) -> tuple[int, float]:
                    return grip_physics(spec, m, r * m * g_a / (2 * force), force)

                codes, vals = _line(f, r_lo, r_hi)
                probs[a, b, np.arange(FINE), codes] = 1.0
                dur[a, b] = vals
        r_nodes = np.linspace(r_lo, r_hi, FINE)
        return cls(
            spec.key(),
            mass_nodes=m_nodes,
            force_nodes=f_nodes,
            r_nodes=r_nodes,
            probs=probs,
            duration=dur,
            g_a=np.array(g_a),
        )

    def lookup(self, mass_kg: FloatArray, mu: FloatArray, force_n: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Outcome probabilities (..., 3) and episode durations (s) at the given inputs (arrays of one shape)."""
        r = 2 * mu * force_n / (mass_kg * float(self.g_a))
        coords = [_frac(mass_kg, self.mass_nodes), _frac(force_n, self.force_nodes), _frac(r, self.r_nodes)]
        return _interp(self.probs, coords), _interp(self.duration, coords)

    def lookup_cum(self, mass_kg: FloatArray, mu: FloatArray, force_n: FloatArray) -> FloatArray:
        """``(P(held), P(held) + P(dropped), duration s)`` stacked on a last axis of 3, at inputs that
        broadcast together (e.g. mass and force ``(n, 1)``, friction ``(n, attempts)``).

        The same multilinear interpolation as :meth:`lookup` (of the cumulative outcome probabilities),
        in one pass over the corners: a uniform ``u`` gives held if ``u < P(held)``, dropped if
        ``u < P(held) + P(dropped)``, else crushed.
        """
        m = np.asarray(mass_kg, dtype=float)
        f = np.asarray(force_n, dtype=float)
        r = (2.0 / float(self.g_a)) * np.asarray(mu, dtype=float) * (f / m)
        coords = [_frac(m, self.mass_nodes), _frac(f, self.force_nodes), _frac(r, self.r_nodes)]
        return _interp(self._cum_table(), coords)

    def lookup_cols(
        self, mass_kg: FloatArray, mu: FloatArray, force_n: float | FloatArray, cols: tuple[int, ...] = (0, 1, 2)
    ) -> list[FloatArray]:
        """Columns ``cols`` of :meth:`lookup_cum` (0: ``P(held)``, 1: ``P(held) + P(dropped)``, 2: duration
        s), each a 1-D array, at 1-D masses and frictions and one force (a number) or one per mass.

        The same multilinear interpolation as :meth:`lookup_cum` (up to rounding), made cheaper for one
        force: the table is interpolated along the force axis once (kept for the last force), then
        bilinearly in mass and safety factor, column by column, from four gathers per column.
        """
        if np.ndim(force_n):
            cum = self.lookup_cum(mass_kg, mu, np.asarray(force_n, dtype=float))
            return [cum[:, c] for c in cols]
        f = float(force_n)
        planes = self._planes(f)[0]
        m = np.asarray(mass_kg, dtype=float)
        r = np.divide(mu, m)
        r *= 2.0 * f / float(self.g_a)
        lower, wr = _frac_uniform(r, self.r_nodes)
        n_r = len(self.r_nodes)
        wm = None
        if len(self.mass_nodes) > 1:
            im, wm = _frac_uniform(m, self.mass_nodes)
            im *= n_r
            lower += im
            upper = lower + n_r
        out = []
        for c in cols:
            t = planes[c]
            v = t.take(lower)
            d = t[1:].take(lower)  # the next node along r
            d -= v
            d *= wr
            v += d
            if wm is not None:
                w = t.take(upper)
                d = t[1:].take(upper)
                d -= w
                d *= wr
                w += d
                w -= v
                w *= wm
                v += w
            out.append(v)
        return out

    def outcomes(self, mass_kg: FloatArray, mu: FloatArray, force_n: float | FloatArray, u: FloatArray) -> Any:
        """Grip outcome codes (int8: 0 held, 1 dropped, 2 crushed) for the uniforms ``u``: held if
        ``u < P(held)``, dropped if ``u < P(held) + P(dropped)``, else crushed, with the probabilities of
        :meth:`lookup_cols`. With one force, a (mass, safety factor) cell whose corners all have one
        outcome (most: the table's outcomes are one-hot) gives it without interpolating (the same code:
        the interpolation of equal corners is that corner); the others are interpolated."""
        if np.ndim(force_n):
            p_held, p_kept = self.lookup_cols(mass_kg, mu, force_n, (0, 1))
            return (u >= p_held).view(np.int8) + (u >= p_kept).view(np.int8)
        f = float(force_n)
        pure = self._planes(f)[1]
        m = np.asarray(mass_kg, dtype=float)
        r = np.divide(mu, m)
        r *= 2.0 * f / float(self.g_a)
        cell = _frac_uniform(r, self.r_nodes, weight=False)
        if len(self.mass_nodes) > 1:
            im = _frac_uniform(m, self.mass_nodes, weight=False)
            im *= len(self.r_nodes)
            cell += im
        code = pure.take(cell)
        mixed = np.flatnonzero(code < 0)
        if len(mixed):
            p_held, p_kept = self.lookup_cols(m[mixed], np.asarray(mu)[mixed], f, (0, 1))
            um = np.asarray(u)[mixed]
            code[mixed] = (um >= p_held).view(np.int8) + (um >= p_kept).view(np.int8)
        return code

    def _planes(self, force_n: float) -> tuple[list[FloatArray], NDArray[np.int8]]:
        """The table of :meth:`_cum_table` interpolated at ``force_n``, one flat (n_m x FINE) array per
        column, and the outcome code of every (mass, safety factor) cell ``i_m * FINE + i_r`` whose
        corners all have that one outcome (-1: mixed). The last force's are kept (and made again if
        ``probs`` or ``duration`` is replaced)."""
        key = (force_n, id(self.probs), id(self.duration))
        cached: tuple[tuple[float, int, int], list[FloatArray], NDArray[np.int8]] | None = getattr(self, "_plane", None)
        if cached is None or cached[0] != key:
            cum = self._cum_table()
            if len(self.force_nodes) > 1:
                i, w = _frac(np.array(force_n), self.force_nodes)
                k, wf = int(i), float(w)
                plane = cum[:, k] * (1.0 - wf) + cum[:, k + 1] * wf
            else:
                plane = cum[:, 0]
            planes = [np.ascontiguousarray(plane[..., c]).ravel() for c in range(plane.shape[-1])]
            held, kept = planes[0], planes[1]
            node = np.full(len(held), -1, dtype=np.int8)  # the outcome at a node, if certain there
            node[held == 1.0] = 0
            node[(held == 0.0) & (kept == 1.0)] = 1
            node[(held == 0.0) & (kept == 0.0)] = 2
            pure = np.where(node == np.append(node[1:], -1), node, -1)  # the next node along r agrees
            n_r = len(self.r_nodes)
            if len(self.mass_nodes) > 1:  # and so does the next mass node's
                pure = np.where(pure == np.append(pure[n_r:], np.full(n_r, -1)), pure, -1)
            cached = (key, planes, pure.astype(np.int8))
            self._plane = cached
        return cached[1], cached[2]

    def _cum_table(self) -> FloatArray:
        """The table of :meth:`lookup_cum` (n_m, n_f, FINE, 3), made from ``probs`` and ``duration`` (and
        made again if either array is replaced)."""
        src = (id(self.probs), id(self.duration))
        cached: tuple[tuple[int, int], FloatArray] | None = getattr(self, "_cum", None)
        if cached is None or cached[0] != src:
            p = self.probs
            cum = np.stack([p[..., 0], p[..., 0] + p[..., 1], self.duration], axis=-1)
            cached = (src, np.ascontiguousarray(cum))
            self._cum = cached
        return cached[1]


class InsertTable(_Table):
    """Insertion outcomes over (tilt rad, lateral error mm): ``probs`` (n_tilt, FINE, 4)."""

    kind = "insert"
    arrays = ("tilt_nodes", "lateral_nodes", "probs")
    tilt_nodes: FloatArray
    lateral_nodes: FloatArray
    probs: FloatArray

    @classmethod
    def build(cls, spec: InsertSpec) -> InsertTable:
        """Run the physics on the sampled inputs of ``spec``."""
        t_nodes = np.linspace(-spec.tilt_rad, spec.tilt_rad, spec.n_tilt)
        probs = np.zeros((len(t_nodes), FINE, len(INSERT_OUTCOMES)))
        for a, tilt in enumerate(t_nodes):

            def f(x: float, tilt: float = float(tilt)) -> tuple[int, float]:
                return insert_physics(spec, x, tilt), 0.0

            codes, _ = _line(f, 0.0, spec.lateral_mm)
            probs[a, np.arange(FINE), codes] = 1.0
        return cls(spec.key(), tilt_nodes=t_nodes, lateral_nodes=np.linspace(0.0, spec.lateral_mm, FINE), probs=probs)

    def lookup(self, lateral_mm: FloatArray, tilt_rad: FloatArray) -> FloatArray:
        """Outcome probabilities (..., 4) at the given lateral errors (mm, >= 0) and tilts (rad)."""
        return _interp(self.probs, [_frac(tilt_rad, self.tilt_nodes), _frac(lateral_mm, self.lateral_nodes)])


#: Tables loaded in this process, by (path, modification time, size): immutable, shared by runs.
_LOADED: dict[tuple[str, int, int], Any] = {}


def load_or_build(spec: GripSpec | InsertSpec, cache_dir: Path | None = None) -> Any:
    """The table for ``spec`` from ``<cache_dir>/<kind>-<sha256>.npz``; built (and stored) when missing."""
    cls: type[GripTable] | type[InsertTable] = GripTable if isinstance(spec, GripSpec) else InsertTable
    key = spec.key()
    path = (cache_dir or default_cache_dir()) / f"{cls.kind}-{key}.npz"
    memo: tuple[str, int, int] | None = None
    if path.exists():
        st = path.stat()
        memo = (str(path), st.st_mtime_ns, st.st_size)
    if memo is not None and memo in _LOADED:
        return _LOADED[memo]
    table = cls.load(path, key) if memo is not None else None
    if table is None:
        table = cls.build(spec)  # type: ignore[arg-type]
        table.save(path)
        st = path.stat()
        memo = (str(path), st.st_mtime_ns, st.st_size)
    assert memo is not None
    _LOADED[memo] = table
    return table


def table_path(spec: GripSpec | InsertSpec, cache_dir: Path | None = None) -> Path:
    """Where the table of ``spec`` is stored."""
    kind = "grip" if isinstance(spec, GripSpec) else "insert"
    return (cache_dir or default_cache_dir()) / f"{kind}-{spec.key()}.npz"

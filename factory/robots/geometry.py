"""Geometry of Circle Point Analysis: lines in Plücker coordinates, plane, circle and rigid fits (m, rad).

Used by :mod:`factory.robots.calibration`: a joint's axis is the line through the centre of the circle a
target describes while the joint turns, normal to its plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CircleFit", "Line", "classify_pair", "fit_circle", "fit_plane", "fit_rigid"]

FloatArray = NDArray[np.float64]


# -- geometry ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Line:
    """A directed line in Plücker coordinates: unit ``direction`` S and ``moment`` S0 = r x S (m).

    >>> import numpy as np
    >>> L = Line.through([1.0, 0, 0], [0, 0, 1.0])
    >>> (L.point + 0.0).tolist(), (L.moment + 0.0).tolist()
    ([1.0, 0.0, 0.0], [0.0, -1.0, 0.0])
    """

    direction: FloatArray
    moment: FloatArray

    @classmethod
    def through(cls, point: ArrayLike, direction: ArrayLike) -> Line:
        """The line through ``point`` (m) along ``direction`` (normalised)."""
        s = np.asarray(direction, dtype=float)
        s = s / np.linalg.norm(s)
        return cls(direction=s, moment=np.cross(np.asarray(point, dtype=float), s))

    @property
    def point(self) -> FloatArray:
        """The point of the line closest to the origin (m)."""
        return np.asarray(np.cross(self.direction, self.moment), dtype=float)

    def mutual_moment(self, other: Line) -> float:
        """``MM = S_j . S0_k + S_k . S0_j`` (m); equals ``-a sin(alpha)`` for the common normal."""
        return float(self.direction @ other.moment + other.direction @ self.moment)

    def feet(self, other: Line) -> tuple[FloatArray, FloatArray]:
        """Feet of the common perpendicular on this line and on ``other`` (m); needs non-parallel lines."""
        s1, s2 = self.direction, other.direction
        p1, p2 = self.point, other.point
        b = float(s1 @ s2)
        den = 1.0 - b * b
        if den < 1e-300:
            raise ValueError("parallel lines have no unique common normal")
        w = p1 - p2
        dd, ee = float(s1 @ w), float(s2 @ w)
        t = (b * ee - dd) / den
        u = (ee - b * dd) / den
        return p1 + t * s1, p2 + u * s2


def classify_pair(
    first: Line, second: Line, length_tol_m: float = 1e-6, angle_tol_rad: float = 1e-6
) -> Literal["skew", "parallel", "intersecting"]:
    """Skew, parallel or intersecting by the mutual moment (``|MM| = |a sin alpha|``) and ``|S_j x S_k|``.

    >>> classify_pair(Line.through([0, 0, 0], [0, 0, 1]), Line.through([1, 0, 0], [0, 1, 0]))
    'skew'
    """
    sin_a = float(np.linalg.norm(np.cross(first.direction, second.direction)))
    if sin_a < angle_tol_rad:
        return "parallel"
    if abs(first.mutual_moment(second)) / sin_a < length_tol_m:
        return "intersecting"
    return "skew"


def fit_plane(points: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Least-squares plane ``(centroid, unit normal)`` through (k, 3) points (m)."""
    P = np.asarray(points, dtype=float)
    c = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - c)
    return c, vt[2]


@dataclass(frozen=True)
class CircleFit:
    """A fitted circle: ``center`` (m), unit ``normal``, ``radius`` (m), RMS residual (m), point angles (rad)."""

    center: FloatArray
    normal: FloatArray
    radius: float
    rms_m: float
    angles: FloatArray

    @property
    def axis(self) -> Line:
        """The rotation axis: the line through the centre along the normal."""
        return Line.through(self.center, self.normal)


def fit_circle(points: ArrayLike, readings: ArrayLike | None = None) -> CircleFit:
    """Fit a plane, then a circle in it (algebraic start, geometric least squares), to (k, 3) points (m).

    With ``readings`` (joint values, rad, one per point) the normal is oriented so that the point angle grows
    with the reading (right-handed rotation about the normal).

    >>> import numpy as np
    >>> t = np.linspace(0, 2, 7)
    >>> fit = fit_circle(np.c_[0.5 * np.cos(t), 0.5 * np.sin(t), np.full(7, 0.2)], readings=t)
    >>> round(fit.radius, 12), fit.normal.round(12).tolist()
    (0.5, [0.0, 0.0, 1.0])
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 3:
        raise ValueError("fit_circle needs at least three 3-D points")
    c0, normal = fit_plane(P)
    u = np.linalg.svd(P - c0)[2][0]
    v = np.cross(normal, u)
    x, y = (P - c0) @ u, (P - c0) @ v
    scale = float(np.sqrt(np.mean(x * x + y * y)))
    if scale == 0.0:
        raise ValueError("all points coincide: the target is on the axis")
    xs, ys = x / scale, y / scale
    A = np.c_[xs, ys, np.ones_like(xs)]
    D, E, F = np.linalg.lstsq(A, -(xs * xs + ys * ys), rcond=None)[0]
    cx, cy = -D / 2, -E / 2
    r = math.sqrt(max(cx * cx + cy * cy - F, 0.0))

    def resid(p: FloatArray) -> FloatArray:
        return np.asarray(np.hypot(xs - p[0], ys - p[1]) - p[2], dtype=float)

    p0 = np.array([cx, cy, r])
    if float(np.abs(resid(p0)).max()) > 1e-13:
        from scipy.optimize import least_squares  # only for a noisy fit: importing robots costs no scipy

        p0 = least_squares(resid, p0, xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    cx, cy, r = (float(val) * scale for val in p0)
    if r < 1e-9:
        raise ValueError("circle radius is zero: the target is on the axis")
    center = c0 + cx * u + cy * v
    ang = np.arctan2(y - cy, x - cx)
    if readings is not None:
        qr = np.asarray(readings, dtype=float)
        order = np.argsort(qr)
        ua = np.unwrap(ang[order])
        slope = np.polyfit(qr[order], ua, 1)[0] if np.ptp(qr) > 0 else 1.0
        if slope < 0:
            normal, ang = -normal, -ang
    rms = float(np.sqrt(np.mean(np.square(np.hypot(x - cx, y - cy) - r)) + np.mean(np.square((P - c0) @ normal))))
    return CircleFit(center=center, normal=normal, radius=r, rms_m=rms, angles=ang)


def fit_rigid(local: ArrayLike, measured: ArrayLike) -> FloatArray:
    """Least-squares rigid transform T (4x4) with ``measured ~ T @ local`` (Kabsch; >= 3 non-collinear points)."""
    A = np.asarray(local, dtype=float)
    B = np.asarray(measured, dtype=float)
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    H = (A - ca).T @ (B - cb)
    U, S, Vt = np.linalg.svd(H)
    if S[1] < 1e-12 * max(S[0], 1e-300):
        raise ValueError("the targets are collinear: the flange pose is not observable")
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(Vt.T @ U.T)))])
    R = Vt.T @ D @ U.T
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = cb - R @ ca
    return T

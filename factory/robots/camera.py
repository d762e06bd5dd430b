"""Pinhole cameras, DLT calibration and stereo triangulation (world in m, image in px).

A camera is a 3x4 perspective matrix ``P`` with ``[u, v, 1]^T ~ P [X, Y, Z, 1]^T``. :func:`dlt_calibrate` finds
``P`` (11 unknowns up to scale) by linear least squares from at least six non-coplanar points, with Hartley
normalisation of both point sets; coplanar or otherwise degenerate sets are refused with ``ValueError``.
:func:`triangulate` intersects the rays of two or more cameras (linear DLT). :class:`StereoInstrument` is a
3-D measuring system (the calibration ``Instrument`` protocol) built from a stereo rig with pixel noise.

>>> import numpy as np
>>> cam = Camera.look_at(position=[2.0, 0.0, 1.0], target=[0.0, 0.0, 0.5])
>>> X = np.random.default_rng(0).uniform(-0.3, 0.3, (8, 3)) + [0, 0, 0.5]
>>> fitted = dlt_calibrate(X, cam.project(X))
>>> bool(reprojection_error(fitted, X, cam.project(X)) < 1e-9)
True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Camera",
    "StereoInstrument",
    "StereoRig",
    "dlt_calibrate",
    "reprojection_error",
    "triangulate",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Camera:
    """A projective camera ``P`` (3x4); world points in m, image points in px."""

    P: FloatArray

    def __post_init__(self) -> None:
        P = np.array(self.P, dtype=float)
        if P.shape != (3, 4):
            raise ValueError("a camera matrix is 3x4")
        object.__setattr__(self, "P", P)

    @classmethod
    def look_at(
        cls,
        position: ArrayLike,
        target: ArrayLike,
        focal_px: float = 1000.0,
        principal_px: tuple[float, float] = (320.0, 240.0),
        up: ArrayLike = (0.0, 0.0, 1.0),
    ) -> Camera:
        """A camera at ``position`` (m) looking at ``target`` (m) with focal length ``focal_px`` (px)."""
        c = np.asarray(position, dtype=float)
        zc = np.asarray(target, dtype=float) - c
        zc /= np.linalg.norm(zc)
        xc = np.cross(zc, np.asarray(up, dtype=float))
        if np.linalg.norm(xc) < 1e-12:
            raise ValueError("viewing direction parallel to 'up'")
        xc /= np.linalg.norm(xc)
        yc = np.cross(zc, xc)
        R = np.vstack([xc, yc, zc])
        K = np.array([[focal_px, 0.0, principal_px[0]], [0.0, focal_px, principal_px[1]], [0.0, 0.0, 1.0]])
        return cls(K @ np.c_[R, -R @ c])

    @property
    def center(self) -> FloatArray:
        """Optical centre in the world (m): the right null vector of ``P``."""
        h = np.linalg.svd(self.P)[2][-1]
        return np.asarray(h[:3] / h[3], dtype=float)

    def project(self, points: ArrayLike) -> FloatArray:
        """Image points (k, 2) px of world points (k, 3) m."""
        X = np.atleast_2d(np.asarray(points, dtype=float))
        x = np.c_[X, np.ones(len(X))] @ self.P.T
        if np.any(x[:, 2] <= 0):
            raise ValueError("a point lies behind the camera")
        return np.asarray(x[:, :2] / x[:, 2:], dtype=float)


def _normaliser(points: FloatArray) -> FloatArray:
    """Hartley similarity: centroid to the origin, mean distance sqrt(dim)."""
    dim = points.shape[1]
    c = points.mean(axis=0)
    mean_d = float(np.linalg.norm(points - c, axis=1).mean())
    if mean_d == 0.0:
        raise ValueError("all calibration points coincide")
    s = np.sqrt(dim) / mean_d
    T = np.eye(dim + 1)
    T[:dim, :dim] *= s
    T[:dim, dim] = -s * c
    return T


def dlt_calibrate(world: ArrayLike, image: ArrayLike, planarity_tol: float = 1e-9) -> Camera:
    """Direct linear transform: the camera from >= 6 non-coplanar world points (k, 3) m and their pixels (k, 2).

    Raises ``ValueError`` for fewer than six points, coplanar points (the smallest principal extent of the
    world points below ``planarity_tol`` times the largest) or a rank-deficient system.
    """
    X = np.asarray(world, dtype=float)
    u = np.asarray(image, dtype=float)
    if X.ndim != 2 or X.shape[1] != 3 or u.shape != (len(X), 2):
        raise ValueError("world must be (k, 3) and image (k, 2)")
    if len(X) < 6:
        raise ValueError(f"DLT needs at least 6 points, got {len(X)}")
    sv = np.linalg.svd(X - X.mean(axis=0), compute_uv=False)
    if sv[2] < planarity_tol * sv[0]:
        raise ValueError("calibration points are coplanar: the DLT is degenerate (use non-coplanar points)")
    Tw, Ti = _normaliser(X), _normaliser(u)
    Xn = (np.c_[X, np.ones(len(X))] @ Tw.T)[:, :4]
    un = (np.c_[u, np.ones(len(u))] @ Ti.T)[:, :2]
    A = np.zeros((2 * len(X), 12))
    A[0::2, 0:4] = Xn
    A[0::2, 8:12] = -un[:, :1] * Xn
    A[1::2, 4:8] = Xn
    A[1::2, 8:12] = -un[:, 1:2] * Xn
    _, s, vt = np.linalg.svd(A)
    if s[-2] < 1e-10 * s[0]:
        raise ValueError("degenerate calibration points: the DLT system has more than one solution")
    Pn = vt[-1].reshape(3, 4)
    P = np.linalg.inv(Ti) @ Pn @ Tw
    if (np.c_[X[:1], np.ones(1)] @ P.T)[0, 2] < 0:
        P = -P
    return Camera(P / np.linalg.norm(P[2, :3]))


def reprojection_error(camera: Camera, world: ArrayLike, image: ArrayLike) -> float:
    """RMS reprojection error (px) of ``camera`` on matched world (k, 3) and image (k, 2) points."""
    d = camera.project(world) - np.asarray(image, dtype=float)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def triangulate(cameras: Sequence[Camera], image_points: Sequence[ArrayLike]) -> FloatArray:
    """Linear (DLT) triangulation of k points seen by two or more cameras -> (k, 3) m."""
    if len(cameras) < 2 or len(cameras) != len(image_points):
        raise ValueError("triangulation needs two or more cameras, one (k, 2) image array each")
    uvs = [np.atleast_2d(np.asarray(p, dtype=float)) for p in image_points]
    k = len(uvs[0])
    out = np.empty((k, 3))
    for i in range(k):
        rows = []
        for cam, uv in zip(cameras, uvs, strict=True):
            P = cam.P
            rows.append(uv[i, 0] * P[2] - P[0])
            rows.append(uv[i, 1] * P[2] - P[1])
        A = np.array(rows)
        scale = np.linalg.norm(A[:, :3], axis=1, keepdims=True)
        h = np.linalg.svd(A / scale)[2][-1]
        out[i] = h[:3] / h[3]
    return out


@dataclass(frozen=True)
class StereoRig:
    """Two calibrated cameras; ``baseline_m`` is the distance between their optical centres (m)."""

    left: Camera
    right: Camera

    @property
    def baseline_m(self) -> float:
        """Distance between the optical centres (m)."""
        return float(np.linalg.norm(self.left.center - self.right.center))

    def triangulate(self, uv_left: ArrayLike, uv_right: ArrayLike) -> FloatArray:
        """World points (k, 3) m from matched pixels of the two cameras."""
        return triangulate([self.left, self.right], [uv_left, uv_right])


@dataclass(frozen=True)
class StereoInstrument:
    """A 3-D measuring system from a stereo rig: project, add Gaussian pixel noise (px), triangulate."""

    rig: StereoRig
    pixel_sigma: float = 0.0

    def measure(self, points: FloatArray, rng: np.random.Generator | None) -> FloatArray:
        """Measured positions (k, 3) m of the true ``points`` (k, 3) m."""
        ul, ur = self.rig.left.project(points), self.rig.right.project(points)
        if self.pixel_sigma > 0.0:
            if rng is None:
                raise ValueError("a noisy instrument needs a numpy Generator (rng)")
            ul = ul + rng.normal(0.0, self.pixel_sigma, ul.shape)
            ur = ur + rng.normal(0.0, self.pixel_sigma, ur.shape)
        return self.rig.triangulate(ul, ur)

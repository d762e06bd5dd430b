"""Serial-chain kinematics: standard DH, Hayati 5-parameter links and 6-parameter "as built" errors.

Every link ``i`` (1-based in the text, 0-based in arrays) is the transform from frame ``i-1`` to frame ``i``::

    A_i(q) = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i) Ry(beta_i) E_i        (revolute)
    A_i(q) = Rz(theta_i) Tz(d_i + q_i) Tx(a_i) Rx(alpha_i) Ry(beta_i) E_i        (prismatic)

* ``beta_i = 0`` and ``E_i = I`` is standard Denavit-Hartenberg (Paul; the Robotics Toolbox ``DHRobot``).
* ``beta_i != 0`` is Hayati's 5-parameter link (an extra rotation about the local y axis) used for
  nominally parallel axes, where ``d_i`` is held at its nominal value.
* ``E_i = Trans(tx, ty, tz) Rx(rx) Ry(ry) Rz(rz)`` is a general 6-parameter "as built" error of the link, so
  that tilts about y, shifts along y and so on exist in the simulated hardware.

The chain is ``T(q) = base @ A_1(q_1) @ ... @ A_n(q_n) @ tool``. Lengths are in metres, angles in radians and
poses are 4x4 homogeneous ``numpy`` arrays. Joint ``i`` turns about the z axis of frame ``i-1``.

>>> import numpy as np
>>> robot = puma560()
>>> T = robot.fk(np.radians([0, 45, 180, 0, 45, 0]))
>>> np.round(T[:3, 3], 4).tolist()
[0.5963, -0.1501, 0.6575]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "IKError",
    "Link",
    "SerialRobot",
    "SingularConfigurationError",
    "pose_error",
    "puma560",
    "puma560_ik",
    "rot_x",
    "rot_y",
    "rot_z",
    "transl",
    "wrap_angle",
]

FloatArray = NDArray[np.float64]
AnalyticIK = Callable[["SerialRobot", FloatArray], FloatArray]


class IKError(ValueError):
    """An inverse-kinematics problem has no solution (unreachable pose, no convergence, wrong geometry)."""


class SingularConfigurationError(ArithmeticError):
    """A configuration is (near) singular: the Jacobian cannot be inverted reliably.

    ``q`` holds the offending joint vector (rad) and ``sigma_min`` the smallest singular value of the Jacobian.
    """

    def __init__(self, message: str, q: ArrayLike | None = None, sigma_min: float = float("nan")) -> None:
        super().__init__(message)
        self.q = None if q is None else np.asarray(q, dtype=float)
        self.sigma_min = sigma_min


def rot_x(angle: float) -> FloatArray:
    """4x4 rotation about x by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def rot_y(angle: float) -> FloatArray:
    """4x4 rotation about y by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0, s, 0], [0, 1.0, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])


def rot_z(angle: float) -> FloatArray:
    """4x4 rotation about z by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1]])


def transl(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> FloatArray:
    """4x4 pure translation (m)."""
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def wrap_angle(angle: ArrayLike) -> FloatArray:
    """Wrap angles (rad) into [-pi, pi)."""
    return np.asarray((np.asarray(angle, dtype=float) + np.pi) % (2 * np.pi) - np.pi, dtype=float)


def _rotvec(R: FloatArray) -> FloatArray:
    """Rotation vector (axis * angle, rad) of a 3x3 rotation matrix, robust near 0 and pi."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(R).as_rotvec(), dtype=float)


def pose_error(target: ArrayLike, actual: ArrayLike) -> FloatArray:
    """Six-vector ``[dp (m); dphi (rad)]`` that moves ``actual`` onto ``target``, both in the base frame.

    ``dp = p_target - p_actual``; ``dphi`` is the rotation vector of ``R_target R_actual^T``.

    >>> import numpy as np
    >>> pose_error(transl(0.1, 0, 0) @ rot_z(0.2), np.eye(4)).round(6).tolist()
    [0.1, 0.0, 0.0, 0.0, 0.0, 0.2]
    """
    Tt = np.asarray(target, dtype=float)
    Ta = np.asarray(actual, dtype=float)
    dp = Tt[:3, 3] - Ta[:3, 3]
    return np.concatenate([dp, _rotvec(Tt[:3, :3] @ Ta[:3, :3].T)])


@dataclass(frozen=True)
class Link:
    """One joint and the link after it (see the module docstring for the transform).

    ``a``, ``d`` in m; ``alpha``, ``theta`` (joint offset), ``beta`` (Hayati tilt about y) in rad; ``error`` is
    the 6-parameter as-built error ``(tx, ty, tz, rx, ry, rz)`` in m and rad; ``qlim`` the joint limits (rad or m).
    """

    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    beta: float = 0.0
    kind: Literal["R", "P"] = "R"
    error: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    qlim: tuple[float, float] = (-math.pi, math.pi)

    def __post_init__(self) -> None:
        if self.kind not in ("R", "P"):
            raise ValueError(f"Link.kind must be 'R' or 'P', got {self.kind!r}")
        if len(self.error) != 6:
            raise ValueError("Link.error needs six values (tx, ty, tz, rx, ry, rz)")

    @property
    def is_dh(self) -> bool:
        """True when the link is plain 4-parameter DH (no beta, no 6-parameter error)."""
        return self.beta == 0.0 and not any(self.error)

    def fixed(self) -> FloatArray:
        """The constant part ``Tx(a) Rx(alpha) Ry(beta) E`` (4x4)."""
        tx, ty, tz, rx, ry, rz = self.error
        T = transl(self.a) @ rot_x(self.alpha) @ rot_y(self.beta)
        if any(self.error):
            T = T @ transl(tx, ty, tz) @ rot_x(rx) @ rot_y(ry) @ rot_z(rz)
        return T

    def transform(self, q: float) -> FloatArray:
        """``A(q)`` for joint value ``q`` (rad or m)."""
        revolute = self.kind == "R"
        M = rot_z(self.theta + q) @ transl(z=self.d) if revolute else rot_z(self.theta) @ transl(z=self.d + q)
        return M @ self.fixed()


@dataclass(frozen=True)
class SerialRobot:
    """A serial chain ``base @ A_1 ... A_n @ tool`` (m, rad).

    ``encoder_resolution_rad`` is the joint encoder resolution used as the stopping rule of error compensation;
    ``analytic_ik`` is an optional closed-form solver hook ``f(robot, T_flange_in_base) -> (k, n)`` solutions.
    """

    links: tuple[Link, ...]
    base: FloatArray = field(default_factory=lambda: np.eye(4))
    tool: FloatArray = field(default_factory=lambda: np.eye(4))
    name: str = "robot"
    encoder_resolution_rad: float = 1e-5
    analytic_ik: AnalyticIK | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "links", tuple(self.links))
        object.__setattr__(self, "base", np.array(self.base, dtype=float))
        object.__setattr__(self, "tool", np.array(self.tool, dtype=float))
        if self.base.shape != (4, 4) or self.tool.shape != (4, 4):
            raise ValueError("base and tool must be 4x4 homogeneous transforms")
        object.__setattr__(self, "_fixed", np.stack([lk.fixed() for lk in self.links]))

    # -- structure ------------------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.links)

    @property
    def qlim(self) -> FloatArray:
        """Joint limits as an (n, 2) array."""
        return np.array([lk.qlim for lk in self.links], dtype=float)

    def replace(self, **changes: object) -> SerialRobot:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return replace(self, **changes)  # type: ignore[arg-type]

    def perturbed(
        self, rng: np.random.Generator, length_sigma_m: float = 5e-4, angle_sigma_rad: float = 1e-3
    ) -> SerialRobot:
        """An "as built" robot: Gaussian 6-parameter errors on every link plus joint offset errors.

        Lengths get ``N(0, length_sigma_m)`` (m), angles ``N(0, angle_sigma_rad)`` (rad). The result has no
        closed-form inverse kinematics (its geometry is no longer the ideal one).

        >>> import numpy as np
        >>> true = puma560().perturbed(np.random.default_rng(1))
        >>> true.analytic_ik is None and true.n == 6
        True
        """
        links = []
        for lk in self.links:
            err = np.concatenate([rng.normal(0.0, length_sigma_m, 3), rng.normal(0.0, angle_sigma_rad, 3)])
            dq = rng.normal(0.0, angle_sigma_rad if lk.kind == "R" else length_sigma_m)
            e = tuple(float(v) for v in np.asarray(lk.error) + err)
            if lk.kind == "R":
                links.append(replace(lk, theta=lk.theta + float(dq), error=e))  # type: ignore[arg-type]
            else:
                links.append(replace(lk, d=lk.d + float(dq), error=e))  # type: ignore[arg-type]
        return replace(self, links=tuple(links), analytic_ik=None, name=f"{self.name} (as built)")

    # -- forward kinematics ---------------------------------------------------------------------------------
    def _moving(self, q: FloatArray) -> FloatArray:
        """Joint-dependent parts ``Rz Tz`` for a batch ``q`` of shape (m, n) -> (m, n, 4, 4)."""
        m = q.shape[0]
        theta = np.array([lk.theta for lk in self.links])
        d = np.array([lk.d for lk in self.links])
        prism = np.array([lk.kind == "P" for lk in self.links])
        ang = theta + np.where(prism, 0.0, q)
        dz = d + np.where(prism, q, 0.0)
        c, s = np.cos(ang), np.sin(ang)
        M = np.zeros((m, self.n, 4, 4))
        M[..., 0, 0] = c
        M[..., 0, 1] = -s
        M[..., 1, 0] = s
        M[..., 1, 1] = c
        M[..., 2, 2] = 1.0
        M[..., 3, 3] = 1.0
        M[..., 2, 3] = dz
        return M

    def _as_batch(self, q: ArrayLike) -> tuple[FloatArray, bool]:
        qa = np.asarray(q, dtype=float)
        single = qa.ndim == 1
        qa = np.atleast_2d(qa)
        if qa.shape[-1] != self.n:
            raise ValueError(f"expected {self.n} joint values, got shape {np.shape(q)}")
        return qa, single

    def frames(self, q: ArrayLike) -> FloatArray:
        """All frames in the world: ``(n + 2, 4, 4)`` = base (frame 0), frames 1..n, tool (batch adds a dim)."""
        qa, single = self._as_batch(q)
        A = self._moving(qa) @ self._fixed  # type: ignore[attr-defined]
        m = qa.shape[0]
        out = np.empty((m, self.n + 2, 4, 4))
        T = np.broadcast_to(self.base, (m, 4, 4)).copy()
        out[:, 0] = T
        for i in range(self.n):
            T = T @ A[:, i]
            out[:, i + 1] = T
        out[:, -1] = T @ self.tool
        return out[0] if single else out

    def fk(self, q: ArrayLike) -> FloatArray:
        """Tool pose in the world (4x4, m) for joints ``q`` (n,), or (m, 4, 4) for a batch (m, n).

        >>> import numpy as np
        >>> puma560().fk(np.zeros(6))[:3, 3].round(5).tolist()
        [0.4521, -0.15005, 1.10363]
        """
        qa, single = self._as_batch(q)
        A = self._moving(qa) @ self._fixed  # type: ignore[attr-defined]
        T = np.broadcast_to(self.base, (qa.shape[0], 4, 4)).copy()
        for i in range(self.n):
            T = T @ A[:, i]
        T = T @ self.tool
        return T[0] if single else T

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """Geometric Jacobian (6, n) in the world frame at the tool point: rows ``[v (m/rad); omega (rad/rad)]``."""
        F = self.frames(q)
        if F.ndim != 3:
            raise ValueError("jacobian takes one configuration")
        n = self.n
        z = F[:n, :3, 2]  # joint axes (n, 3)
        r = F[-1, :3, 3] - F[:n, :3, 3]  # from each joint's frame origin to the tool point (n, 3)
        rev = np.array([lk.kind == "R" for lk in self.links])
        J = np.zeros((6, n))
        J[:3] = np.where(rev, np.cross(z, r).T, z.T)  # revolute: z x r; prismatic: z
        J[3:] = np.where(rev, z.T, 0.0)
        return J

    # -- inverse kinematics ---------------------------------------------------------------------------------
    def ik_all(self, T: ArrayLike) -> FloatArray:
        """All closed-form solutions (k, n) for the world tool pose ``T``; needs an ``analytic_ik`` hook."""
        if self.analytic_ik is None:
            raise IKError(f"{self.name} has no closed-form inverse kinematics; use ik_numeric")
        Tw = np.asarray(T, dtype=float)
        flange = np.linalg.inv(self.base) @ Tw @ np.linalg.inv(self.tool)
        return self.analytic_ik(self, flange)

    def ik(self, T: ArrayLike, q_ref: ArrayLike | None = None) -> FloatArray:
        """Closed-form solution closest to ``q_ref`` (default zeros) when available, else numerical IK."""
        ref = np.zeros(self.n) if q_ref is None else np.asarray(q_ref, dtype=float)
        if self.analytic_ik is None:
            return self.ik_numeric(T, q0=ref)
        sols = self.ik_all(T)
        dist = np.abs(wrap_angle(sols - ref)).sum(axis=1)
        return np.asarray(ref + wrap_angle(sols[int(np.argmin(dist))] - ref), dtype=float)

    def ik_numeric(
        self,
        T: ArrayLike,
        q0: ArrayLike | None = None,
        tol: float = 1e-12,
        max_iter: int = 200,
        damping: float = 1e-6,
    ) -> FloatArray:
        """Damped least-squares (Levenberg-Marquardt) IK from ``q0``; raises ``IKError`` without convergence.

        ``tol`` bounds the norm of the pose error (m and rad together).
        """
        Tt = np.asarray(T, dtype=float)
        q = np.zeros(self.n) if q0 is None else np.array(q0, dtype=float)
        lam = damping
        err = pose_error(Tt, self.fk(q))
        e2 = float(err @ err)
        for _ in range(max_iter):
            if math.sqrt(e2) < tol:
                return q
            J = self.jacobian(q)
            H = J.T @ J
            g = J.T @ err
            dq = np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-12), g)
            qn = q + dq
            errn = pose_error(Tt, self.fk(qn))
            e2n = float(errn @ errn)
            if e2n < e2:
                q, err, e2 = qn, errn, e2n
                lam = max(lam / 10.0, 1e-15)
            else:
                lam *= 10.0
                if lam > 1e8:
                    break
        if math.sqrt(e2) < max(tol, 1e-10):
            return q
        raise IKError(f"numerical IK did not converge (pose error {math.sqrt(e2):.3g})")


# -- PUMA 560 -------------------------------------------------------------------------------------------------
_PUMA_ALPHAS = (math.pi / 2, 0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, 0.0)


def _check_puma_geometry(robot: SerialRobot) -> None:
    if robot.n != 6 or any(lk.kind != "R" for lk in robot.links):
        raise IKError("puma560_ik needs six revolute joints")
    for lk, alpha in zip(robot.links, _PUMA_ALPHAS, strict=True):
        if not lk.is_dh or abs(wrap_angle(lk.alpha - alpha)) > 1e-12:
            raise IKError("puma560_ik needs the ideal PUMA 560 geometry (twists pi/2, 0, -pi/2, pi/2, -pi/2, 0)")
    L = robot.links
    if any(abs(v) > 1e-12 for v in (L[0].a, L[3].a, L[4].a, L[5].a, L[4].d)):
        raise IKError("puma560_ik needs a1 = a4 = a5 = a6 = 0 and d5 = 0")


def puma560_ik(robot: SerialRobot, flange: FloatArray) -> FloatArray:
    """All eight closed-form PUMA 560 solutions (8, 6) in rad for the flange pose in the base frame.

    ``flange`` is ``base^-1 T tool^-1`` (frame 6 in frame 0). Rows are ordered (shoulder, elbow, wrist) with
    shoulder = right/left (+r, -r), elbow = up/down, wrist = no-flip/flip. Near the wrist singularity
    (``sin theta5 ~ 0``) theta4 is set to 0 and theta6 takes the whole roll. Raises ``IKError`` when the
    wrist centre is out of reach.
    """
    _check_puma_geometry(robot)
    L = robot.links
    d1, a2, a3 = L[0].d, L[1].a, L[2].a
    d23, d4, d6 = L[1].d + L[2].d, L[3].d, L[5].d
    off = np.array([lk.theta for lk in L])
    R06 = flange[:3, :3]
    pw = flange[:3, 3] - d6 * R06[:, 2]
    px, py, pz = float(pw[0]), float(pw[1]), float(pw[2] - d1)
    rho2 = px * px + py * py - d23 * d23
    if rho2 < 0.0:
        raise IKError("pose unreachable: wrist centre inside the shoulder offset cylinder")
    L3 = math.hypot(a3, d4)
    phi = math.atan2(d4, a3)
    sols = []
    for shoulder in (1.0, -1.0):
        r_guess = shoulder * math.sqrt(rho2)
        t1 = math.atan2(py, px) - math.atan2(-d23, r_guess)
        r = math.cos(t1) * px + math.sin(t1) * py
        cpsi = (r * r + pz * pz - a2 * a2 - L3 * L3) / (2.0 * a2 * L3)
        if abs(cpsi) > 1.0 + 1e-12:
            raise IKError("pose unreachable: wrist centre beyond the arm's reach")
        cpsi = min(1.0, max(-1.0, cpsi))
        for elbow in (1.0, -1.0):
            psi = elbow * math.acos(cpsi)
            t3 = psi - phi
            t2 = math.atan2(pz, r) - math.atan2(L3 * math.sin(psi), a2 + L3 * math.cos(psi))
            T03 = np.eye(4)
            for lk, t in zip(L[:3], (t1, t2, t3), strict=True):
                T03 = T03 @ replace(lk, theta=0.0).transform(t)
            R36 = T03[:3, :3].T @ R06
            # R36 = Rz(t4) Ry(-t5) Rz(t6): ZYZ Euler angles with the middle angle negated
            sth = math.hypot(R36[0, 2], R36[1, 2])
            th = math.atan2(sth, R36[2, 2])
            for wrist in (1.0, -1.0):
                if sth < 1e-12:
                    t4 = 0.0
                    t5 = 0.0 if R36[2, 2] > 0 else math.pi
                    t6 = math.atan2(R36[1, 0], R36[0, 0]) if R36[2, 2] > 0 else math.atan2(-R36[1, 0], -R36[0, 0])
                    if wrist < 0:
                        t4 += math.pi
                        t6 -= math.pi
                elif wrist > 0:
                    t4 = math.atan2(R36[1, 2], R36[0, 2])
                    t5 = -th
                    t6 = math.atan2(R36[2, 1], -R36[2, 0])
                else:
                    t4 = math.atan2(-R36[1, 2], -R36[0, 2])
                    t5 = th
                    t6 = math.atan2(-R36[2, 1], R36[2, 0])
                sols.append([t1, t2, t3, t4, t5, t6])
    return wrap_angle(np.array(sols) - off)


def puma560() -> SerialRobot:
    """The nominal PUMA 560 (standard DH, metres; see ``factory.robots.models.puma560``)."""
    from factory.robots.models import puma560 as _build

    return _build()

"""Circle Point Analysis calibration and revised Newton-Raphson error compensation (m, rad).

Measurement (simulated or loaded from CSV)
    A 3-D instrument (theodolite pair, laser tracker, stereo rig) sees the as-built robot only through
    targets on its last link. Starting from a reference configuration ``q_ref``, each joint ``j`` in turn
    sweeps an arc (a full circle where the limits allow, else the largest arc inside them) while all other
    joints stay at ``q_ref``; one target is measured at each of about 20 positions and the joint readings are
    recorded at every point. Finally three targets at known positions in the tool frame are measured at
    ``q_ref`` (the flange pose). Axis ``j`` depends only on joints ``1..j-1``, so every located axis belongs to
    the single configuration ``q_ref``.

Identification (:func:`identify`)
    Per joint a plane then a circle is fitted; the plane normal (oriented by the recorded readings so that
    a positive reading turns right-handed about it) and the circle centre give the axis as a line in Plücker
    coordinates ``(S; S0)``. Adjacent lines are classified by the mutual moment ``MM = S_j.S0_k + S_k.S0_j``
    (skew, parallel, intersecting) and link parameters follow from the common normal. Nominally parallel
    pairs use Hayati's 5-parameter link (``d`` held nominal, tilt ``beta`` about local y) by default;
    ``parallel="dh"`` is the exact 4-parameter model (huge offsets ~ a / tan(beta)) and
    ``parallel="approximate"`` the seed's averaged-direction remedy. The base frame (unobservable d1 and
    theta1 of joint 1) and the last joint's offset are folded into the base and tool transforms; joint offsets
    come from the readings at ``q_ref``.

Compensation (:func:`compensate`)
    Revised Newton-Raphson (nominal closed-form IK, error from the calibrated model, nominal Jacobian) until
    every joint change is below the encoder resolution.

CSV format (:func:`save_measurements_csv`, :func:`load_measurements_csv`): one header row
``kind,joint,target,x_m,y_m,z_m,q1_rad,...,qN_rad`` then rows of three kinds: ``target`` (``x_m..z_m`` is the
target's position in the tool frame, no joint values), ``circle`` (``joint`` is the swept joint, 1-based;
the measured target position in the instrument frame and all joint readings) and ``pose`` (a target measured
at the flange-pose configuration, with the readings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from factory.robots.geometry import CircleFit, Line, classify_pair, fit_circle, fit_plane, fit_rigid
from factory.robots.kinematics import (
    Link,
    SerialRobot,
    SingularConfigurationError,
    pose_error,
    rot_z,
    transl,
    wrap_angle,
)
from factory.robots.measurement import (
    DEFAULT_TARGETS,
    CircleSweep,
    Instrument,
    MeasurementPlan,
    MeasurementSet,
    PointTracker,
    load_measurements_csv,
    save_measurements_csv,
    simulate_measurements,
)

__all__ = [
    "DEFAULT_TARGETS",
    "AccuracyReport",
    "CircleFit",
    "CircleSweep",
    "Compensation",
    "CompensationError",
    "Identification",
    "Instrument",
    "Line",
    "MeasurementPlan",
    "MeasurementSet",
    "ParallelModel",
    "PointTracker",
    "accuracy",
    "calibrate",
    "classify_pair",
    "compensate",
    "fit_circle",
    "fit_plane",
    "fit_rigid",
    "identify",
    "load_measurements_csv",
    "save_measurements_csv",
    "simulate_measurements",
]

FloatArray = NDArray[np.float64]
ParallelModel = Literal["hayati", "dh", "approximate"]


# -- identification ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`: the calibrated ``robot`` and what was found on the way."""

    robot: SerialRobot
    lines: tuple[Line, ...]
    circles: tuple[CircleFit, ...]
    pair_kinds: tuple[str, ...]
    q_ref: FloatArray
    flange_pose: FloatArray
    parallel: ParallelModel

    def fk(self, q: ArrayLike) -> FloatArray:
        """Forward kinematics of the calibrated model (4x4, m)."""
        return self.robot.fk(q)


def _angle_about(a: FloatArray, b: FloatArray, axis: FloatArray) -> float:
    return math.atan2(float(np.cross(a, b) @ axis), float(a @ b))


def _is_nominal_parallel(link: Link) -> bool:
    return abs(math.sin(link.alpha)) < 1e-9 and link.beta == 0.0


def _chain(
    lines: list[Line], nominal: SerialRobot, q_ref: FloatArray, flange: FloatArray, parallel: ParallelModel
) -> tuple[tuple[Link, ...], FloatArray, FloatArray, list[tuple[FloatArray, FloatArray]]]:
    """Links, base and tool from axis lines at ``q_ref`` and the flange pose; also the parallel-pair points."""
    n = nominal.n
    nom = nominal.links
    s = [ln.direction for ln in lines]
    pair_points: list[tuple[FloatArray, FloatArray]] = []
    use_hayati = [parallel != "dh" and _is_nominal_parallel(nom[i]) for i in range(n - 1)]
    # provisional frame 0: z0 on axis 1, origin so that d1 comes out nominal
    if n > 1 and not use_hayati[0] and np.linalg.norm(np.cross(s[0], s[1])) > 1e-300:
        foot = lines[0].feet(lines[1])[0]
    else:
        foot = lines[0].point
    helper = np.eye(3)[int(np.argmin(np.abs(s[0])))]
    x0 = np.cross(helper, s[0])
    x0 /= np.linalg.norm(x0)
    F0 = np.eye(4)
    F0[:3, :3] = np.c_[x0, np.cross(s[0], x0), s[0]]
    F0[:3, 3] = foot - nom[0].d * s[0]
    frames = [F0]
    links: list[Link] = []
    for i in range(n - 1):
        Fp = frames[-1]
        z, o, xp = Fp[:3, 2], Fp[:3, 3], Fp[:3, 0]
        nxt = lines[i + 1]
        cross = np.cross(z, nxt.direction)
        if use_hayati[i] or np.linalg.norm(cross) < 1e-12:
            Pi = o + nom[i].d * z
            c = nxt.point
            t = float((Pi - c) @ z) / float(nxt.direction @ z)
            Pk = c + t * nxt.direction
            v = Pk - Pi
            norm_v = float(np.linalg.norm(v))
            if norm_v < 1e-12:
                raise ValueError(f"axes {i + 1} and {i + 2} coincide: no link length")
            x = v / norm_v * (1.0 if nom[i].a >= 0 else -1.0)
            a = float(v @ x)
            th = _angle_about(xp, x, z)
            I_ = Fp @ rot_z(th) @ transl(z=nom[i].d) @ transl(a)
            u = I_[:3, :3].T @ nxt.direction
            beta = math.atan2(u[0], math.hypot(u[1], u[2]))
            alpha = math.atan2(-u[1], u[2])
            link = Link(a=a, alpha=alpha, d=nom[i].d, theta=th, beta=beta, qlim=nom[i].qlim)
            pair_points.append((Pi, Pk))
        else:
            Pi, Pk = lines[i].feet(nxt)
            nrm = cross / np.linalg.norm(cross)
            alpha_plus = _angle_about(z, nxt.direction, nrm)
            if abs(math.sin(nom[i].alpha)) > 1e-9:
                sign = 1.0 if math.sin(nom[i].alpha) * alpha_plus > 0 else -1.0
            else:
                sign = 1.0 if float((Pk - Pi) @ nrm) * (1.0 if nom[i].a >= 0 else -1.0) >= 0 else -1.0
            x = sign * nrm
            a = float((Pk - Pi) @ x)
            d = float((Pi - o) @ z)
            th = _angle_about(xp, x, z)
            alpha = _angle_about(z, nxt.direction, x)
            link = Link(a=a, alpha=alpha, d=d, theta=th, qlim=nom[i].qlim)
        links.append(link)
        frames.append(Fp @ link.transform(0.0))
    # last joint: nominal link, the rest goes into the tool
    last = Link(a=nom[-1].a, alpha=nom[-1].alpha, d=nom[-1].d, theta=nom[-1].theta + q_ref[-1], qlim=nom[-1].qlim)
    links.append(last)
    Fn = frames[-1] @ last.transform(0.0)
    tool = np.linalg.inv(Fn) @ flange
    # fold joint 1's theta and d into the base: joint 1 keeps its nominal offset and d
    th_tot = links[0].theta
    base = F0 @ rot_z(th_tot - (nom[0].theta + q_ref[0]))
    # joint offsets from the readings at q_ref
    out = tuple(
        Link(
            a=lk.a,
            alpha=lk.alpha,
            d=lk.d,
            theta=float(wrap_angle(lk.theta - q_ref[i])) if i > 0 else nom[0].theta,
            beta=lk.beta,
            qlim=lk.qlim,
        )
        for i, lk in enumerate(links)
    )
    return out, base, tool, pair_points


def identify(
    measurements: MeasurementSet,
    nominal: SerialRobot,
    parallel: ParallelModel = "hayati",
    length_tol_m: float = 1e-4,
    angle_tol_rad: float = 1e-4,
) -> Identification:
    """Circle Point Analysis: axis lines, link parameters, base and tool from a :class:`MeasurementSet`.

    ``parallel`` chooses the model of nominally parallel pairs (see the module docstring); the tolerances
    only label the pairs (``pair_kinds``). Raises ``ValueError`` when a joint is missing, a held joint moved
    during a later sweep, or the data are degenerate.
    """
    n = nominal.n
    if any(lk.kind != "R" for lk in nominal.links):
        raise ValueError("identify handles revolute joints only")
    by_joint = {sw.joint: sw for sw in measurements.sweeps}
    if sorted(by_joint) != list(range(n)):
        raise ValueError(f"need one circle sweep per joint 1..{n}, got joints {[j + 1 for j in sorted(by_joint)]}")
    q_ref = np.asarray(measurements.pose_q, dtype=float)
    circles = []
    for j in range(n):
        sw = by_joint[j]
        held = sw.q[:, :j]
        if held.size and float(np.abs(held - q_ref[:j]).max()) > 1e-9:
            raise ValueError(f"joints before {j + 1} moved during the sweep of joint {j + 1}")
        circles.append(fit_circle(sw.points, readings=sw.q[:, j]))
    lines = [c.axis for c in circles]
    flange = fit_rigid(measurements.targets_local, measurements.pose_points)
    links, base, tool, pairs = _chain(
        lines, nominal, q_ref, flange, "hayati" if parallel == "approximate" else parallel
    )
    if parallel == "approximate":
        # the seed's remedy: average the two directions, pivoting each axis about its nominal intersection point
        k = 0
        lines = list(lines)
        for i in range(n - 1):
            if _is_nominal_parallel(nominal.links[i]):
                Pi, Pk = pairs[k]
                k += 1
                s_avg = lines[i].direction + lines[i + 1].direction
                lines[i] = Line.through(Pi, s_avg)
                lines[i + 1] = Line.through(Pk, s_avg)
        links, base, tool, _ = _chain(lines, nominal, q_ref, flange, "hayati")
    kinds = tuple(classify_pair(lines[i], lines[i + 1], length_tol_m, angle_tol_rad) for i in range(n - 1))
    robot = SerialRobot(
        links=links,
        base=base,
        tool=tool,
        name=f"{nominal.name} (calibrated)",
        encoder_resolution_rad=nominal.encoder_resolution_rad,
    )
    return Identification(
        robot=robot,
        lines=tuple(lines),
        circles=tuple(circles),
        pair_kinds=kinds,
        q_ref=q_ref,
        flange_pose=flange,
        parallel=parallel,
    )


def calibrate(
    true: SerialRobot,
    nominal: SerialRobot,
    noise_sigma_m: float = 0.0,
    rng: np.random.Generator | None = None,
    plan: MeasurementPlan | None = None,
    parallel: ParallelModel = "hayati",
    instrument: Instrument | None = None,
) -> Identification:
    """Simulated Circle Point experiment on ``true`` (noise ``noise_sigma_m``, m) followed by :func:`identify`.

    The default plan starts from ``q_ref = (0, 45, -180, 0, 45, 0)`` deg clipped into the nominal limits (PUMA
    "ready" pose) for six joints, zeros otherwise, with 24 points per joint.

    >>> import numpy as np
    >>> from factory.robots.models import puma560
    >>> rng = np.random.default_rng(3)
    >>> nominal = puma560()
    >>> true = nominal.perturbed(rng)
    >>> ident = calibrate(true, nominal=nominal)
    >>> q = np.array([0.3, 0.2, -2.5, 0.4, 0.9, -0.3])
    >>> bool(np.abs(ident.fk(q) - true.fk(q)).max() < 1e-9)
    True
    """
    if plan is None:
        q_ref = np.zeros(nominal.n)
        if nominal.n == 6:
            q_ref = np.radians([0.0, 45.0, -180.0, 0.0, 45.0, 0.0])
        q_ref = np.clip(q_ref, nominal.qlim[:, 0], nominal.qlim[:, 1])
        plan = MeasurementPlan(q_ref=q_ref, points_per_joint=24)
    inst = instrument if instrument is not None else PointTracker(noise_sigma_m)
    ms = simulate_measurements(true, nominal, plan, inst, rng)
    return identify(ms, nominal, parallel=parallel)


# -- accuracy metrics -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AccuracyReport:
    """Static position accuracy SPA (mean |dp|, m), orientation accuracy SOA (mean |dtheta_x,y,z|, rad, local
    tool axes) for the nominal and the calibrated model against the true robot, and the enhancement factors
    ``PEF = (SPA_nom - SPA_cal) / SPA_nom`` and ``OEF`` (per component)."""

    spa_nominal_m: float
    spa_calibrated_m: float
    soa_nominal_rad: FloatArray
    soa_calibrated_rad: FloatArray

    @property
    def pef(self) -> float:
        """Position enhancement factor (1 = perfect, 0 = no gain, < 0 = worse)."""
        return (self.spa_nominal_m - self.spa_calibrated_m) / self.spa_nominal_m

    @property
    def oef(self) -> FloatArray:
        """Orientation enhancement factors about the local x, y, z axes."""
        return np.asarray((self.soa_nominal_rad - self.soa_calibrated_rad) / self.soa_nominal_rad, dtype=float)


def _spa_soa(model: SerialRobot, true: SerialRobot, qs: FloatArray) -> tuple[float, FloatArray]:
    from scipy.spatial.transform import Rotation

    Tm, Tt = model.fk(qs), true.fk(qs)
    spa = float(np.linalg.norm(Tm[:, :3, 3] - Tt[:, :3, 3], axis=1).mean())
    Rrel = np.einsum("kji,kjl->kil", Tm[:, :3, :3], Tt[:, :3, :3])
    soa = np.abs(Rotation.from_matrix(Rrel).as_rotvec()).mean(axis=0)
    return spa, np.asarray(soa, dtype=float)


def accuracy(true: SerialRobot, nominal: SerialRobot, calibrated: SerialRobot, qs: ArrayLike) -> AccuracyReport:
    """SPA / SOA / PEF / OEF of ``nominal`` and ``calibrated`` against ``true`` over the poses ``qs`` (m, n)."""
    qa = np.atleast_2d(np.asarray(qs, dtype=float))
    sn, on = _spa_soa(nominal, true, qa)
    sc, oc = _spa_soa(calibrated, true, qa)
    return AccuracyReport(spa_nominal_m=sn, spa_calibrated_m=sc, soa_nominal_rad=on, soa_calibrated_rad=oc)


# -- compensation -----------------------------------------------------------------------------------------------
class CompensationError(RuntimeError):
    """The revised Newton-Raphson iteration did not reach the encoder resolution."""


class Compensation(NamedTuple):
    """Compensated joint command ``q`` (rad), Newton-Raphson ``iterations``, calibrated-model position
    residual ``residual_m`` (m)."""

    q: FloatArray
    iterations: int
    residual_m: float


def compensate(
    nominal: SerialRobot,
    calibrated: Identification | SerialRobot,
    target: ArrayLike,
    q_ref: ArrayLike | None = None,
    max_iter: int = 20,
    singular_tol: float = 1e-4,
) -> Compensation:
    """Revised Newton-Raphson error compensation (seed, PUMA 560).

    1. ``q = F_n^-1(T)`` by the nominal closed-form IK (the solution closest to ``q_ref``);
    2. ``X_c = F_c(q)`` from the calibrated model; 3. ``dx = [dp; dphi]`` from ``X_c`` to ``T``;
    4. ``dq = J_n(q)^-1 dx`` with the nominal Jacobian; 5. ``q += dq``; repeat from 2 until every
    ``|dq| < nominal.encoder_resolution_rad``.

    Raises :class:`~factory.robots.kinematics.SingularConfigurationError` when the nominal Jacobian's smallest
    singular value is below ``singular_tol`` (singular configurations are reported, not hidden) and
    :class:`CompensationError` without convergence within ``max_iter``.
    """
    cal = calibrated.robot if isinstance(calibrated, Identification) else calibrated
    T = np.asarray(target, dtype=float)
    q = nominal.ik(T, q_ref=q_ref)
    res = nominal.encoder_resolution_rad
    for it in range(1, max_iter + 1):
        J = nominal.jacobian(q)
        sv = np.linalg.svd(J, compute_uv=False)
        if sv[-1] < singular_tol:
            raise SingularConfigurationError(
                f"singular configuration (sigma_min = {sv[-1]:.3g}) at q = {np.round(q, 6).tolist()}", q, float(sv[-1])
            )
        dx = pose_error(T, cal.fk(q))
        dq = np.linalg.solve(J, dx)
        q = q + dq
        if float(np.abs(dq).max()) < res:
            resid = float(np.linalg.norm(cal.fk(q)[:3, 3] - T[:3, 3]))
            return Compensation(q=q, iterations=it, residual_m=resid)
    raise CompensationError(f"no convergence to {res:g} rad in {max_iter} iterations")

"""Measurements for calibration: instruments, the measurement plan, simulated readings, CSV files (m, rad).

See :mod:`factory.robots.calibration` for what is measured and the CSV format.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from factory.robots.kinematics import SerialRobot

__all__ = [
    "DEFAULT_TARGETS",
    "CircleSweep",
    "Instrument",
    "MeasurementPlan",
    "MeasurementSet",
    "PointTracker",
    "load_measurements_csv",
    "save_measurements_csv",
    "simulate_measurements",
]

FloatArray = NDArray[np.float64]

#: Three targets in the tool frame (m): a triangle of radius 0.1 m, 0.05 m in front of the flange.
DEFAULT_TARGETS: FloatArray = np.array(
    [[0.1, 0.0, 0.05], [-0.05, 0.0866025403784, 0.05], [-0.05, -0.0866025403784, 0.05]]
)


# -- measurement ------------------------------------------------------------------------------------------------
class Instrument(Protocol):
    """A 3-D measuring system: returns measured target positions (k, 3) in its own frame (m)."""

    def measure(self, points: FloatArray, rng: np.random.Generator | None) -> FloatArray:
        """Measure true positions ``points`` (k, 3)."""
        ...


@dataclass(frozen=True)
class PointTracker:
    """Theodolite / laser tracker: isotropic Gaussian noise ``sigma_m`` (m) on every coordinate."""

    sigma_m: float = 0.0

    def measure(self, points: FloatArray, rng: np.random.Generator | None) -> FloatArray:
        """Noisy copies of ``points``; needs ``rng`` when ``sigma_m > 0``."""
        P = np.asarray(points, dtype=float)
        if self.sigma_m == 0.0:
            return P.copy()
        if rng is None:
            raise ValueError("a noisy instrument needs a numpy Generator (rng)")
        return P + rng.normal(0.0, self.sigma_m, P.shape)


@dataclass(frozen=True)
class CircleSweep:
    """One joint's circle: ``joint`` (0-based), ``target`` index, measured ``points`` (k, 3) m, readings (k, n)."""

    joint: int
    target: int
    points: FloatArray
    q: FloatArray


@dataclass(frozen=True)
class MeasurementSet:
    """All readings of a Circle Point experiment (see the module docstring)."""

    sweeps: tuple[CircleSweep, ...]
    targets_local: FloatArray
    pose_points: FloatArray
    pose_q: FloatArray


@dataclass(frozen=True)
class MeasurementPlan:
    """How to move the robot: reference ``q_ref`` (rad), points per joint, swept span (rad, None = full circle
    where the limits allow) and whether joint limits are respected (then partial arcs)."""

    q_ref: FloatArray
    points_per_joint: int = 20
    span_rad: float | None = None
    respect_limits: bool = True
    targets_local: FloatArray = field(default_factory=lambda: DEFAULT_TARGETS.copy())

    def arcs(self, robot: SerialRobot) -> list[FloatArray]:
        """Joint values of every sweep (one array of ``points_per_joint`` values per joint)."""
        out = []
        full = 2 * math.pi
        for j in range(robot.n):
            lo_lim, hi_lim = robot.links[j].qlim if self.respect_limits else (-math.inf, math.inf)
            span = full if self.span_rad is None else min(self.span_rad, full)
            span = min(span, hi_lim - lo_lim)
            q0 = float(self.q_ref[j])
            lo = min(max(q0 - span / 2, lo_lim), hi_lim - span)
            k = self.points_per_joint
            full_circle = span >= full - 1e-12
            vals = q0 + np.arange(k) * (full / k) - math.pi if full_circle else np.linspace(lo, lo + span, k)
            out.append(np.asarray(vals, dtype=float))
        return out


def _choose_target(nominal: SerialRobot, q_ref: FloatArray, targets: FloatArray, j: int) -> int:
    F = nominal.frames(q_ref)
    z, o = F[j, :3, 2], F[j, :3, 3]
    pts = (F[-1] @ np.c_[targets, np.ones(len(targets))].T).T[:, :3] - o
    dist = np.linalg.norm(pts - np.outer(pts @ z, z), axis=1)
    return int(np.argmax(dist))


def simulate_measurements(
    true: SerialRobot,
    nominal: SerialRobot,
    plan: MeasurementPlan,
    instrument: Instrument,
    rng: np.random.Generator | None = None,
) -> MeasurementSet:
    """Measure the as-built ``true`` robot through its motion only (the nominal model picks the targets)."""
    q_ref = np.asarray(plan.q_ref, dtype=float)
    targets = np.asarray(plan.targets_local, dtype=float)
    th = np.c_[targets, np.ones(len(targets))]
    sweeps = []
    for j, vals in enumerate(plan.arcs(nominal)):
        qs = np.tile(q_ref, (len(vals), 1))
        qs[:, j] = vals
        t = _choose_target(nominal, q_ref, targets, j)
        pts = (true.fk(qs) @ th[t])[:, :3]
        sweeps.append(CircleSweep(joint=j, target=t, points=instrument.measure(pts, rng), q=qs))
    pose = (true.fk(q_ref) @ th.T).T[:, :3]
    return MeasurementSet(
        sweeps=tuple(sweeps), targets_local=targets, pose_points=instrument.measure(pose, rng), pose_q=q_ref.copy()
    )


def save_measurements_csv(ms: MeasurementSet, path: str | Path) -> None:
    """Write a :class:`MeasurementSet` in the CSV format of the module docstring."""
    n = len(ms.pose_q)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["kind", "joint", "target", "x_m", "y_m", "z_m", *[f"q{i + 1}_rad" for i in range(n)]])
        for i, p in enumerate(ms.targets_local):
            w.writerow(["target", 0, i, *map(repr, map(float, p)), *([""] * n)])
        for sw in ms.sweeps:
            for p, q in zip(sw.points, sw.q, strict=True):
                w.writerow(["circle", sw.joint + 1, sw.target, *map(repr, map(float, p)), *map(repr, map(float, q))])
        for i, p in enumerate(ms.pose_points):
            w.writerow(["pose", 0, i, *map(repr, map(float, p)), *map(repr, map(float, ms.pose_q))])


def load_measurements_csv(path: str | Path) -> MeasurementSet:
    """Read a measurement CSV (see the module docstring); raises ``ValueError`` naming the bad line."""
    targets: dict[int, FloatArray] = {}
    pose: dict[int, FloatArray] = {}
    pose_q: FloatArray | None = None
    circles: dict[int, list[tuple[int, FloatArray, FloatArray]]] = {}
    with open(path, newline="") as fh:
        rows = csv.reader(fh)
        header = next(rows)
        qcols = [i for i, h in enumerate(header) if h.startswith("q") and h.endswith("_rad")]
        if header[:6] != ["kind", "joint", "target", "x_m", "y_m", "z_m"] or not qcols:
            raise ValueError(f"{path}:1: header must be kind,joint,target,x_m,y_m,z_m,q1_rad,...")
        for lineno, row in enumerate(rows, start=2):
            try:
                kind, joint, target = row[0], int(row[1]), int(row[2])
                p = np.array([float(v) for v in row[3:6]])
                if kind == "target":
                    targets[target] = p
                    continue
                q = np.array([float(row[i]) for i in qcols])
            except (ValueError, IndexError) as exc:
                raise ValueError(f"{path}:{lineno}: {exc}") from None
            if kind == "circle":
                circles.setdefault(joint - 1, []).append((target, p, q))
            elif kind == "pose":
                pose[target] = p
                pose_q = q
            else:
                raise ValueError(f"{path}:{lineno}: unknown kind {kind!r} (target, circle or pose)")
    if pose_q is None or not targets or set(pose) != set(targets):
        raise ValueError(f"{path}: needs target rows and one pose row per target")
    sweeps = tuple(
        CircleSweep(
            joint=j, target=rows_[0][0], points=np.array([r[1] for r in rows_]), q=np.array([r[2] for r in rows_])
        )
        for j, rows_ in sorted(circles.items())
    )
    keys = sorted(targets)
    return MeasurementSet(
        sweeps=sweeps,
        targets_local=np.array([targets[k] for k in keys]),
        pose_points=np.array([pose[k] for k in keys]),
        pose_q=pose_q,
    )

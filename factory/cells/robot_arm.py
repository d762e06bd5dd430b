"""The arm of a robot station: nominal and as-built kinematics, programming, placement errors (m, rad).

Used by :class:`factory.cells.robotics.RobotSubsim`. An :class:`Arm` has the nominal PUMA 560, its
as-built model drawn from ``<robot>/asbuilt/<generation>`` and ``targets`` placement poses (drawn once
from ``<robot>/targets`` around the PUMA "ready" pose). It is programmed by teaching (on the actual
robot), offline with the nominal inverse kinematics, or offline with a Circle Point calibration
(``<robot>/calibration/<generation>``) and revised Newton-Raphson compensation. Its systematic errors
(``sys_dp`` m, ``sys_dphi`` rad, per target, in the target frame) are the actual robot's pose at the
programmed joints minus the target; drifts (``miscalibration``) change the actual robot, not the program.

>>> import factory
>>> arm = Arm(factory.Simulation(1), "cells/R07", "offline-nominal", targets=2)
>>> bool(0.2e-3 < np.linalg.norm(arm.sys_dp, axis=1).max() < 5e-3)
True
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from pydantic import Field

from ..config import Config, NonNegativeReal
from ..faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ..robots.calibration import calibrate, compensate
from ..robots.kinematics import Link, SerialRobot, pose_error
from ..robots.measurement import MeasurementPlan
from ..robots.models import puma560

__all__ = ["REF_Q", "Arm", "Miscalibration", "MiscalibrationParams"]

NonNegReal = NonNegativeReal
#: The reference ("ready") pose of the PUMA 560, rad.
REF_Q = np.radians([0.0, 45.0, -180.0, 0.0, 45.0, 0.0])


def _shift(lk: Link, d: np.ndarray) -> Link:
    """``lk`` with 6 error parameters and a joint offset added (``d``: 7 values, m and rad)."""
    err = tuple(float(e) for e in np.asarray(lk.error) + d[:6])
    return replace(lk, theta=lk.theta + float(d[6]), error=err)  # type: ignore[arg-type]


class Arm:
    """One robot arm (see the module docstring); ``prefix`` names its streams."""

    def __init__(
        self,
        sim: Any,
        prefix: str,
        programming: str,
        *,
        targets: int = 8,
        length_sigma_m: float = 5e-4,
        angle_sigma_rad: float = 1e-3,
        calibration_points: int = 20,
        calibration_noise_m: float = 2e-5,
    ) -> None:
        self.sim, self.prefix, self.programming = sim, prefix, programming
        self.length_sigma_m, self.angle_sigma_rad = length_sigma_m, angle_sigma_rad
        self.calibration_points, self.calibration_noise_m = calibration_points, calibration_noise_m
        self.nominal: SerialRobot = puma560()
        rng = sim.stream(f"{prefix}/targets")
        self.q_targets = REF_Q + rng.uniform(-0.3, 0.3, (targets, 6))
        self.T_targets = self.nominal.fk(self.q_targets)
        self.generation = 0
        self.asbuilt = self._draw_asbuilt()
        self.drifts: dict[int, np.ndarray] = {}
        self.n_drifts = 0
        self.program()

    def _draw_asbuilt(self) -> SerialRobot:
        rng = self.sim.stream(f"{self.prefix}/asbuilt/{self.generation}")
        return self.nominal.perturbed(rng, self.length_sigma_m, self.angle_sigma_rad)

    def actual(self) -> SerialRobot:
        """The as-built robot with its active drifts."""
        if not self.drifts:
            return self.asbuilt
        delta = np.sum(list(self.drifts.values()), axis=0)
        links = tuple(_shift(lk, d) for lk, d in zip(self.asbuilt.links, delta, strict=True))
        return self.asbuilt.replace(links=links)

    def program(self) -> None:
        """Program the joints of every target for the robot as it is now."""
        nominal, pairs = self.nominal, list(zip(self.T_targets, self.q_targets, strict=True))
        robot = self.actual()
        if self.programming == "taught":
            q = [compensate(nominal, robot, t, q_ref=q).q for t, q in pairs]
        elif self.programming == "offline-nominal":
            q = [nominal.ik(t, q_ref=q) for t, q in pairs]
        else:
            plan = MeasurementPlan(
                q_ref=np.clip(REF_Q, nominal.qlim[:, 0], nominal.qlim[:, 1]), points_per_joint=self.calibration_points
            )
            rng = self.sim.stream(f"{self.prefix}/calibration/{self.generation}")
            ident = calibrate(robot, nominal, self.calibration_noise_m, rng, plan)
            q = [compensate(nominal, ident, t, q_ref=q).q for t, q in pairs]
        self.q_prog = np.array(q)
        self.errors()

    def errors(self) -> None:
        """Systematic position (m) and orientation (rad) errors at each target, in the target frame."""
        Ta = self.actual().fk(self.q_prog)
        R = self.T_targets[:, :3, :3]
        dp = Ta[:, :3, 3] - self.T_targets[:, :3, 3]
        dphi = -np.array([pose_error(t, a)[3:] for t, a in zip(self.T_targets, Ta, strict=True)])
        self.sys_dp = np.einsum("kji,kj->ki", R, dp)
        self.sys_dphi = np.einsum("kji,kj->ki", R, dphi)

    def replace_robot(self) -> None:
        """Install a new robot (as-built ``generation + 1``, no drift; still running the old program)."""
        self.generation += 1
        self.asbuilt = self._draw_asbuilt()
        self.drifts.clear()
        self.errors()

    def add_drift(self, rng: np.random.Generator, length_m: float, angle_rad: float) -> int:
        """Drift the as-built model: per link, length errors N(0, length_m), angle errors N(0, angle_rad).
        Returns the drift's key."""
        n = self.asbuilt.n
        self.n_drifts += 1
        d = np.concatenate([rng.normal(0, length_m, (n, 3)), rng.normal(0, angle_rad, (n, 4))], axis=1)
        self.drifts[self.n_drifts] = d
        self.errors()
        return self.n_drifts

    def remove_drift(self, key: int) -> None:
        """End a drift (the robot is re-mastered)."""
        if self.drifts.pop(key, None) is not None:
            self.errors()


# -- fault kind ----------------------------------------------------------------------------------------------
class MiscalibrationParams(Config):
    """Parameters of a `miscalibration` fault (`params = { length_sigma_mm = 0.3 }`)."""

    doc_title = "miscalibration parameters"

    length_sigma_mm: NonNegReal = Field(0.3, description="Drift of the link lengths, standard deviation, mm.")
    angle_sigma_mrad: NonNegReal = Field(0.5, description="Drift of the link angles, standard deviation, mrad.")


@register_fault_kind
class Miscalibration(FaultKind):
    """The as-built model drifts (a collision, thermal growth, a slipped encoder): every robot of the station
    keeps its program but places with the drifted kinematics for ``duration`` (until it is re-mastered).
    Drifts are drawn from ``<robot>/miscalibration/<n>``."""

    name = "miscalibration"
    description = "The robots' as-built kinematics drift for `duration` (robot stations with a robot model)."
    target = "station"
    params_model = MiscalibrationParams

    def accepts(self, entity: Any) -> bool:
        return bool(getattr(entity, "robot_subsims", None))

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        assert isinstance(params, MiscalibrationParams)
        keys = []
        for sub in entity.robot_subsims:
            rng = ctx.sim.stream(f"{sub.prefix}/miscalibration/{sub.arm.n_drifts + 1}")
            keys.append((sub, sub.add_drift(rng, params.length_sigma_mm / 1e3, params.angle_sigma_mrad / 1e3)))
        done = ctx.sim.timeout(duration_s)

        def end(_: Any) -> None:
            for sub, k in keys:
                sub.remove_drift(k)

        done.callbacks.append(end)
        return Injected(done, (entity.path,))

"""The configuration of a robot station's sub-simulations: the ``robot_model`` table of a scenario.

Used by :mod:`factory.cells.robotics` (which models what it configures) and by the robot and placer
stations that carry it. Units are in the field names: mm, kg, N, m/s^2, s, mrad.

>>> cfg = RobotModelConfig(programming="offline-calibrated")
>>> cfg.calibration_s(6), cfg.fidelity
(600.0, 'surrogate')
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from ...config import (
    Config,
    Name,
    NonNegativeReal,
    PositiveReal,
    PositiveSeconds,
    SmallCount,
    Units,
    config_error,
)
from ...config import Dist as DistType
from ...robots.insertion import SEED_CASE
from ...sim.distributions import Uniform
from .surrogate import GripSpec, InsertSpec

__all__ = ["RobotModelConfig", "check_robot_model"]


class RobotModelConfig(Config):
    """The kinematic and gripping model of a robot station (``robot_model = { programming = "taught" }``)."""

    doc_title = "robot model"

    model: Literal["puma560"] = Field("puma560", description="Kinematic model of the arm.")
    programming: Literal["taught", "offline-nominal", "offline-calibrated"] = Field(
        "taught",
        description="`taught` (limited by repeatability), `offline-nominal` (limited by accuracy) or "
        "`offline-calibrated` (calibrated model and compensation).",
    )
    fidelity: Literal["physics", "surrogate"] = Field(
        "surrogate",
        description="`physics`: run the sub-simulations every operation (validation runs); `surrogate`: "
        "outcome tables built from physics runs, cached on disk.",
    )
    mass_kg: PositiveReal = Field(0.1, description="Nominal part mass, kg.")
    mass_tolerance: NonNegativeReal = Field(0.1, description="Part mass tolerance, share of the mass (uniform +-).")
    mu: PositiveReal = Field(0.5, description="Mean finger-part friction coefficient.")
    mu_sigma: NonNegativeReal = Field(0.05, description="Standard deviation of the friction of a grasp.")
    force_n: PositiveReal = Field(1.5, description="Squeeze force per finger (the initial one in active modes), N.")
    grip_mode: Literal["passive", "slip", "shear"] = Field(
        "passive", description="Grip control: `passive`, `slip` (direct slip) or `shear` (inferred slip)."
    )
    crush_limit_n: PositiveReal = Field(20.0, description="Finger force that crushes the part, N.")
    accel_m_s2: PositiveReal = Field(1.0, description="Peak acceleration of the arm's moves, m/s^2.")
    lift_mm: NonNegativeReal = Field(100.0, description="Lift height of a grip episode, mm.")
    transfer_mm: NonNegativeReal = Field(200.0, description="Horizontal transfer of a grip episode, mm.")
    wear_per_op: NonNegativeReal = Field(0.0, description="Mean grip force share lost to wear per operation.")
    retries: SmallCount = Field(2, description="Re-picks of a dropped part before it is lost.")
    place_tolerance_mm: PositiveReal = Field(
        0.5, description="Placement error beyond which a placement is a defect, mm."
    )
    repeatability_mm: NonNegativeReal = Field(0.02, description="Repeatability, standard deviation per axis, mm.")
    asbuilt_length_sigma_mm: NonNegativeReal = Field(0.5, description="As-built length errors, standard deviation, mm.")
    asbuilt_angle_sigma_mrad: NonNegativeReal = Field(
        1.0, description="As-built angle errors, standard deviation, mrad."
    )
    targets: Units = Field(8, description="Placement poses the robot is programmed with.")
    calibration_points: Units = Field(20, description="Points measured per joint in a calibration run.")
    calibration_point_time: PositiveSeconds = Field(5.0, description="Time per calibration point, seconds.")
    calibration_noise_mm: NonNegativeReal = Field(0.02, description="Calibration instrument noise per axis, mm.")
    reteach: DistType = Field(
        default_factory=lambda: Uniform(1200.0, 1800.0),
        description="Time to re-teach a replaced robot, seconds (default 20-30 min, uniform).",
    )
    replace_on: list[Name] = Field(
        default_factory=list, description="Failure modes (or `injected`) whose repair replaces the robot."
    )
    insertion: bool = Field(False, description="Whether each placement is a peg-in-hole insertion (seed case).")
    insert_mu: NonNegativeReal = Field(0.1, description="Peg-hole friction coefficient.")
    insert_depth_mm: PositiveReal = Field(30.0, description="Insertion depth, mm.")
    max_push_n: PositiveReal = Field(100.0, description="Thrust limit of the robot for the jamming check, N.")
    cache_dir: str | None = Field(
        None,
        description="Folder of the surrogate tables (default `$XDG_CACHE_HOME/factory/surrogates` "
        "or `~/.cache/factory/surrogates`).",
    )

    @model_validator(mode="after")
    def _check(self) -> RobotModelConfig:
        if not self.mass_tolerance < 1:
            raise config_error(f"got {self.mass_tolerance!r} (expected a share < 1)", sub="mass_tolerance")
        if self.grip_mode != "passive" and not self.force_n < 0.9 * self.crush_limit_n:
            raise config_error(
                f"got {self.force_n!r} (expected less than 0.9 x crush_limit_n in the active grip modes)",
                sub="force_n",
            )
        return self

    def calibration_s(self, joints: int) -> float:
        """Duration of a calibration run, s: joints x points x time per point."""
        return joints * self.calibration_points * self.calibration_point_time

    def grip_spec(self) -> GripSpec:
        """The grip physics and the input ranges of its surrogate table."""
        m, tol = self.mass_kg, self.mass_tolerance
        return GripSpec(
            mode=self.grip_mode,
            crush_limit_n=self.crush_limit_n,
            accel_m_s2=self.accel_m_s2,
            lift_m=self.lift_mm / 1e3,
            transfer_m=self.transfer_mm / 1e3,
            mass_kg=(m * (1 - tol), m * (1 + tol)),
            mu=(max(0.02, self.mu - 4 * self.mu_sigma), self.mu + 4 * self.mu_sigma),
            force_n=(0.3 * self.force_n, self.force_n),
        )

    def insert_spec(self) -> InsertSpec:
        """The insertion physics (the seed's parts and RCC) and the input ranges of its table."""
        hole, peg = SEED_CASE.hole, SEED_CASE.peg
        lateral = hole.chamfer_width_mm + (hole.diameter_mm - peg.diameter_mm) / 2 + 1.0
        return InsertSpec(
            SEED_CASE.peg, hole, SEED_CASE.rcc, self.insert_mu, self.insert_depth_mm, self.max_push_n, lateral, 0.04
        )


def check_robot_model(cfg: Any) -> None:
    """Scenario checks of a station's ``robot_model`` against its other fields (raises a config error)."""
    rm: RobotModelConfig | None = cfg.robot_model
    if rm is None:
        return
    modes = {f.name for f in cfg.failures} | {"injected"}
    for i, name in enumerate(rm.replace_on):
        if name not in modes:
            raise config_error(
                f"no failure mode {name!r} (expected one of: {', '.join(sorted(modes))})",
                sub=f"robot_model.replace_on.{i}",
            )

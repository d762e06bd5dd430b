"""Fault kinds of the robot sub-simulations: ``miscalibration`` (the as-built kinematics drift) and
``gripper-wear`` (the grip force drops); both are registered when :mod:`factory.cells` is imported. A
target must be a station with a ``robot_model`` (its ``robot_subsims``)."""

from __future__ import annotations

from typing import Any

from pydantic import Field

from ...config import Config, Fraction, NonNegativeReal
from ...faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from .placer import Placer
from .robot import Robot

__all__ = ["GripperWear", "GripperWearParams", "Miscalibration", "MiscalibrationParams"]


class MiscalibrationParams(Config):
    """Parameters of a `miscalibration` fault (`params = { length_sigma_mm = 0.3 }`)."""

    doc_title = "miscalibration parameters"

    length_sigma_mm: NonNegativeReal = Field(0.3, description="Drift of the link lengths, standard deviation, mm.")
    angle_sigma_mrad: NonNegativeReal = Field(0.5, description="Drift of the link angles, standard deviation, mrad.")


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
        return _accepts(entity)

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


class GripperWearParams(Config):
    """Parameters of a `gripper-wear` fault (`params = { loss = 0.4 }`)."""

    doc_title = "gripper-wear parameters"

    loss: Fraction = Field(0.3, description="Share of the grip force lost while the fault lasts.")


def _accepts(entity: Any) -> bool:
    return isinstance(entity, Robot | Placer) and bool(entity.robot_subsims)


@register_fault_kind
class GripperWear(FaultKind):
    """Worn gripper pads: the grip force of every robot of the station drops by ``loss`` for ``duration``
    (then the pads are changed); more drops, more re-picks."""

    name = "gripper-wear"
    description = "The station's grip force drops by `loss` for `duration` (robot stations with a robot model)."
    target = "station"
    params_model = GripperWearParams

    def accepts(self, entity: Any) -> bool:
        return _accepts(entity)

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        assert isinstance(params, GripperWearParams)
        key = object()
        for sub in entity.robot_subsims:
            sub.set_loss(key, params.loss)
        done = ctx.sim.timeout(duration_s)

        def end(_: Any) -> None:
            for sub in entity.robot_subsims:
                sub.set_loss(key, None)

        done.callbacks.append(end)
        return Injected(done, (entity.path,))

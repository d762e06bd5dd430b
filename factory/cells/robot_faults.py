"""Fault kinds of the robot sub-simulations: ``gripper-wear`` (here) and ``miscalibration``
(:class:`factory.cells.robot_arm.Miscalibration`); both are registered when :mod:`factory.cells` is
imported. A target must be a station with a ``robot_model`` (its ``robot_subsims``)."""

from __future__ import annotations

from typing import Any

from pydantic import Field

from ..config import Config, Fraction
from ..faults.registry import FaultContext, FaultKind, Injected, register_fault_kind

__all__ = ["GripperWear", "GripperWearParams"]


class GripperWearParams(Config):
    """Parameters of a `gripper-wear` fault (`params = { loss = 0.4 }`)."""

    doc_title = "gripper-wear parameters"

    loss: Fraction = Field(0.3, description="Share of the grip force lost while the fault lasts.")


def _accepts(entity: Any) -> bool:
    return bool(getattr(entity, "robot_subsims", None))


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

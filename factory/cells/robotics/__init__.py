"""Robot stations and their robot sub-simulations.

The stations: pick-and-place robots working through an assembly sequence
(:mod:`.robot`) and placement robots fed by component feeders (:mod:`.placer`). Their
robot sub-simulations (the ``robot_model`` table, :mod:`.robot_model`): grip physics,
as-built kinematics and programming (:mod:`.arm`), insertion; run every operation or
looked up in surrogate tables built from physics runs (:mod:`.surrogate`), one
:class:`RobotSubsim` per robot (:mod:`.subsim`, its outcomes in :mod:`.outcomes`),
embedded in a station by :mod:`.embed`; their fault kinds ``miscalibration`` and
``gripper-wear`` (:mod:`.faults`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..._lazy import lazy_namespace

if TYPE_CHECKING:
    from .arm import REF_Q, Arm
    from .embed import make_robot_subsims, robot_stats
    from .faults import GripperWear, GripperWearParams, Miscalibration, MiscalibrationParams
    from .outcomes import RobotOutcome
    from .placer import PlaceConfig, Placer, PlacerConfig
    from .robot import GripperConfig, PickConfig, Robot, RobotConfig
    from .robot_model import RobotModelConfig, check_robot_model
    from .subsim import RobotSubsim

__all__ = [
    "REF_Q",
    "Arm",
    "GripperConfig",
    "GripperWear",
    "GripperWearParams",
    "Miscalibration",
    "MiscalibrationParams",
    "PickConfig",
    "PlaceConfig",
    "Placer",
    "PlacerConfig",
    "Robot",
    "RobotConfig",
    "RobotModelConfig",
    "RobotOutcome",
    "RobotSubsim",
    "check_robot_model",
    "make_robot_subsims",
    "robot_stats",
]

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "REF_Q": (".arm", "REF_Q"),
    "Arm": (".arm", "Arm"),
    "make_robot_subsims": (".embed", "make_robot_subsims"),
    "robot_stats": (".embed", "robot_stats"),
    "GripperWear": (".faults", "GripperWear"),
    "GripperWearParams": (".faults", "GripperWearParams"),
    "Miscalibration": (".faults", "Miscalibration"),
    "MiscalibrationParams": (".faults", "MiscalibrationParams"),
    "RobotOutcome": (".outcomes", "RobotOutcome"),
    "PlaceConfig": (".placer", "PlaceConfig"),
    "Placer": (".placer", "Placer"),
    "PlacerConfig": (".placer", "PlacerConfig"),
    "GripperConfig": (".robot", "GripperConfig"),
    "PickConfig": (".robot", "PickConfig"),
    "Robot": (".robot", "Robot"),
    "RobotConfig": (".robot", "RobotConfig"),
    "RobotModelConfig": (".robot_model", "RobotModelConfig"),
    "check_robot_model": (".robot_model", "check_robot_model"),
    "RobotSubsim": (".subsim", "RobotSubsim"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())

"""Robot sub-simulations (pure numpy/scipy/pymunk, no SimPy): kinematics, models, calibration,
cameras, gripping, peg-in-hole insertion.

Modules: :mod:`~factory.robots.kinematics` (DH / Hayati / 6-parameter chains, FK, Jacobian, IK),
:mod:`~factory.robots.models` (PUMA 560, T3-776), :mod:`~factory.robots.calibration` (Circle Point Analysis,
PEF/OEF, revised Newton-Raphson compensation), :mod:`~factory.robots.camera` (DLT, stereo),
:mod:`~factory.robots.gripping` (a two-finger gripper in pymunk: passive, slip and shear control),
:mod:`~factory.robots.insertion` (quasi-static peg-in-hole with a remote center compliance, Whitney).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

if TYPE_CHECKING:
    from factory.robots import calibration, camera, gripping, insertion, kinematics, model_file, models
    from factory.robots.calibration import Identification, calibrate, compensate, identify
    from factory.robots.camera import Camera, StereoRig, dlt_calibrate, triangulate
    from factory.robots.gripping import GripResult, grip_trial
    from factory.robots.insertion import SEED_CASE, InsertionResult, insert
    from factory.robots.kinematics import IKError, Link, SerialRobot, SingularConfigurationError
    from factory.robots.model_file import read_model, write_model
    from factory.robots.models import puma560, t3_776

__all__ = [
    "SEED_CASE",
    "Camera",
    "GripResult",
    "IKError",
    "Identification",
    "InsertionResult",
    "Link",
    "SerialRobot",
    "SingularConfigurationError",
    "StereoRig",
    "calibrate",
    "calibration",
    "camera",
    "compensate",
    "dlt_calibrate",
    "grip_trial",
    "gripping",
    "identify",
    "insert",
    "insertion",
    "kinematics",
    "model_file",
    "models",
    "puma560",
    "read_model",
    "t3_776",
    "triangulate",
    "write_model",
]

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "Identification": (".calibration", "Identification"),
    "calibrate": (".calibration", "calibrate"),
    "compensate": (".calibration", "compensate"),
    "identify": (".calibration", "identify"),
    "Camera": (".camera", "Camera"),
    "StereoRig": (".camera", "StereoRig"),
    "dlt_calibrate": (".camera", "dlt_calibrate"),
    "triangulate": (".camera", "triangulate"),
    "GripResult": (".gripping", "GripResult"),
    "grip_trial": (".gripping", "grip_trial"),
    "SEED_CASE": (".insertion", "SEED_CASE"),
    "InsertionResult": (".insertion", "InsertionResult"),
    "insert": (".insertion", "insert"),
    "IKError": (".kinematics", "IKError"),
    "Link": (".kinematics", "Link"),
    "SerialRobot": (".kinematics", "SerialRobot"),
    "SingularConfigurationError": (".kinematics", "SingularConfigurationError"),
    "read_model": (".model_file", "read_model"),
    "write_model": (".model_file", "write_model"),
    "puma560": (".models", "puma560"),
    "t3_776": (".models", "t3_776"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())

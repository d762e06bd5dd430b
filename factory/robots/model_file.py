"""A robot's kinematic model as a machine file: write the identified model, read it back (m, rad).

After a calibration (:func:`factory.robots.calibration.calibrate`) the identified
model belongs with the robot: :func:`write_model` stores it as one JSON file —
every link's parameters (``a``, ``alpha``, ``d``, ``theta``, ``beta``, joint kind,
the six as-built error parameters, joint limits), the base and tool transforms,
the encoder resolution, the robot's name and free ``info`` (when and how it was
calibrated) — written atomically; :func:`read_model` gives the same
:class:`~factory.robots.kinematics.SerialRobot` back (floats are stored exactly:
the forward kinematics of the read model equals the written one's).

A closed-form inverse kinematics solver is not data: ``read_model`` takes it as an
argument (``analytic_ik``), e.g. the nominal PUMA 560's.

>>> import tempfile, os, numpy as np
>>> from factory.robots.models import puma560
>>> robot = puma560()
>>> path = os.path.join(tempfile.mkdtemp(), "R07.json")
>>> _ = write_model(robot, path, info={"calibrated": "2026-12-12"})
>>> back = read_model(path)
>>> q = np.radians([0, 45, 180, 0, 45, 0])
>>> bool(np.array_equal(back.fk(q), robot.fk(q))), read_info(path)["calibrated"]
(True, '2026-12-12')
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .kinematics import AnalyticIK, Link, SerialRobot

__all__ = ["MODEL_FORMAT", "read_info", "read_model", "write_model"]

#: Version of the model file layout.
MODEL_FORMAT = 1


def write_model(robot: SerialRobot, path: str | os.PathLike[str], info: dict[str, Any] | None = None) -> Path:
    """Write ``robot``'s model to ``path`` (JSON, atomically); return the path."""
    doc = {
        "format": MODEL_FORMAT,
        "name": robot.name,
        "encoder_resolution_rad": robot.encoder_resolution_rad,
        "base": robot.base.tolist(),
        "tool": robot.tool.tolist(),
        "links": [
            {
                "a_m": lk.a,
                "alpha_rad": lk.alpha,
                "d_m": lk.d,
                "theta_rad": lk.theta,
                "beta_rad": lk.beta,
                "kind": lk.kind,
                "error": list(lk.error),
                "qlim_rad": list(lk.qlim),
            }
            for lk in robot.links
        ],
        "info": info or {},
    }
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=1)  # json writes floats with repr: exact round trip
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _load(path: str | os.PathLike[str]) -> dict[str, Any]:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a robot model file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != MODEL_FORMAT or not isinstance(doc.get("links"), list):
        raise ValueError(f"{path}: not a robot model file (expected format {MODEL_FORMAT} with links)")
    return doc


def read_model(path: str | os.PathLike[str], analytic_ik: AnalyticIK | None = None) -> SerialRobot:
    """The :class:`SerialRobot` stored in ``path``.

    Raises:
        ValueError: the file is not a robot model file (the message names it).
    """
    doc = _load(path)
    try:
        links = tuple(
            Link(
                a=float(lk["a_m"]),
                alpha=float(lk["alpha_rad"]),
                d=float(lk["d_m"]),
                theta=float(lk["theta_rad"]),
                beta=float(lk["beta_rad"]),
                kind=lk["kind"],
                error=tuple(float(x) for x in lk["error"]),  # type: ignore[arg-type]
                qlim=tuple(float(x) for x in lk["qlim_rad"]),  # type: ignore[arg-type]
            )
            for lk in doc["links"]
        )
        return SerialRobot(
            links=links,
            base=np.array(doc["base"], dtype=float),
            tool=np.array(doc["tool"], dtype=float),
            name=str(doc["name"]),
            encoder_resolution_rad=float(doc["encoder_resolution_rad"]),
            analytic_ik=analytic_ik,
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: a link or transform is malformed ({exc})") from None


def read_info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``info`` stored with the model."""
    info = _load(path).get("info", {})
    return info if isinstance(info, dict) else {}

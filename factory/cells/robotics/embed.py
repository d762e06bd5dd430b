"""How a robot or placer station embeds its robot sub-simulations: one :class:`RobotSubsim` per
server, wired to the station's repairs (a robot replaced) and maintenance (gripper pads changed), and the
robot KPIs of the station (placement errors in mm, times in s)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.node import DowntimeConfig, EquipmentNode
from .robot_model import RobotModelConfig
from .subsim import RobotSubsim
from .surrogate import load_or_build

__all__ = ["make_robot_subsims", "robot_stats"]


def robot_stats(subs: Sequence[RobotSubsim]) -> dict[str, Any]:
    """Robot KPIs of a station (extra columns of its ``raw_stats``)."""
    errors = np.concatenate([s.errors for s in subs])
    ins = np.sum([s.insert_outcomes for s in subs], axis=0)
    p50, p95 = (float(v) for v in np.percentile(errors, [50, 95])) if len(errors) else (math.nan, math.nan)
    return {
        "robot_ops": sum(s.ops for s in subs),
        "robot_grip_attempts": sum(s.attempts for s in subs),
        "robot_drops": sum(s.drops for s in subs),
        "robot_repicks": sum(s.repicks for s in subs),
        "robot_crushes": sum(s.crushes for s in subs),
        "robot_lost": sum(s.lost for s in subs),
        "robot_place_error_p50_mm": p50,
        "robot_place_error_p95_mm": p95,
        "robot_place_defects": sum(s.place_defects for s in subs),
        "robot_defects": sum(s.defects for s in subs),
        "robot_insert_jams": int(ins[1]),
        "robot_insert_wedges": int(ins[2]),
        "robot_insert_misses": int(ins[3]),
        "robot_calibration_s": sum(s.calibration_s for s in subs),
        "robot_reteach_s": sum(s.reteach_s for s in subs),
        "robot_replacements": sum(s.replacements for s in subs),
    }


def make_robot_subsims(node: EquipmentNode, cfg: RobotModelConfig | None) -> list[RobotSubsim]:
    """One :class:`RobotSubsim` per server of ``node`` (none without a model), wired to its repairs and
    maintenance. Streams are named after the station (one server) or after each server."""
    if cfg is None:
        return []
    gt = it = None
    if cfg.fidelity == "surrogate":
        cache = Path(cfg.cache_dir) if cfg.cache_dir is not None else None
        gt = load_or_build(cfg.grip_spec(), cache)
        it = load_or_build(cfg.insert_spec(), cache) if cfg.insertion else None
    one = len(node.servers) == 1
    subs = [RobotSubsim(node.sim, node.path if one else s.path, cfg, gt, it) for s in node.servers]
    by_path = {s.path: sub for s, sub in zip(node.servers, subs, strict=True)}
    replace_on = set(cfg.replace_on)

    def on_repair(kind: str, entity: str, part: int, info: str) -> None:
        sub = by_path.get(entity)
        if sub is not None and info in replace_on:
            sub.replace_robot()

    def on_maintenance(kind: str, entity: str, part: int, info: str) -> None:
        sub = by_path.get(entity)
        if sub is not None and info == "end":
            sub.reset_wear()

    rec = node.sim.recorder
    if replace_on:
        rec.watch("repair", on_repair)
    if isinstance(node.config, DowntimeConfig) and node.config.maintenance is not None:  # only it logs maintenance
        rec.watch("maintenance", on_maintenance)
    return subs

"""Robot sub-simulations embedded in robot and placer stations: grip physics, as-built kinematics, insertion.

A station with a ``robot_model`` table asks its :class:`RobotSubsim` (one per server: one robot each)
about every pick-and-place and gets a :class:`RobotOutcome` with a duration:

* **Grip.** The part's mass (``mass_kg`` within ``+- mass_tolerance``, uniform, stream ``<robot>/mass``)
  and the friction of each grasp (``mu +- mu_sigma``, normal, ``<robot>/friction``) are drawn; the squeeze
  force is ``force_n`` less the gripper's wear (each operation adds an exponential wear share of mean
  ``wear_per_op``, ``<robot>/wear``; scheduled maintenance and a new robot reset it) and less active
  ``gripper-wear`` faults. The grip episode (pymunk, :func:`factory.robots.grip_trial`) ends held,
  dropped or crushed. A dropped part is picked up again up to ``retries`` times (each try costs its
  episode duration on top of the cycle), then it is lost; a crushed part is lost at once.
* **Placement.** Every robot has the nominal PUMA 560 model and its own as-built model drawn from
  ``<robot>/asbuilt/<k>`` (k = 0 for the robot installed, 1 for its first replacement, ...). It places
  at ``targets`` poses (one drawn per operation). The joints it is programmed with depend on
  ``programming``: ``taught`` (taught on the robot itself: only repeatability remains),
  ``offline-nominal`` (nominal inverse kinematics: limited by accuracy) or ``offline-calibrated``
  (Circle Point calibration with instrument noise ``calibration_noise_mm`` and revised Newton-Raphson
  compensation). The placement error is the as-built pose at those joints minus the target plus
  repeatability noise (``repeatability_mm`` per axis, ``<robot>/repeatability``); beyond
  ``place_tolerance_mm`` the placement is a defect.
* **Insertion** (``insertion = true``): the lateral error and tilt (in the target frame) go into the
  peg-in-hole model (:func:`factory.robots.insert`, the seed's parts and RCC); anything but success is
  a defect.

A robot is replaced when a failure mode named in ``replace_on`` is repaired: the new one must be
re-taught (``reteach``, the seed's 20-30 min, ``taught``), calibrated (joints x ``calibration_points``
x ``calibration_point_time``, ``offline-calibrated``) or nothing (``offline-nominal``) before its next
operation (booked as setup). ``fidelity = "physics"`` runs the sub-simulations every operation;
``"surrogate"`` looks them up in tables built from physics runs (:mod:`factory.cells.robot_surrogate`).
Both consume the same random numbers, so they can be compared run for run.

Fault kinds registered here: ``gripper-wear`` (the grip force drops by ``loss`` for ``duration``) and
``miscalibration`` (the as-built model drifts for ``duration``, until the robot is re-mastered).

>>> cfg = RobotModelConfig(programming="offline-calibrated")
>>> cfg.calibration_s(6), cfg.fidelity
(600.0, 'surrogate')
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import simpy
from numpy.typing import NDArray
from pydantic import Field, PlainValidator, WithJsonSchema, model_validator

from ..config import (
    Config,
    Count,
    DocType,
    Fraction,
    Name,
    PositiveCount,
    PositiveReal,
    PositiveSeconds,
    _real,
    config_error,
)
from ..config import Dist as DistType
from ..faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ..robots.insertion import SEED_CASE
from ..sim.distributions import Uniform
from ..sim.states import State
from .robot_arm import Arm, Miscalibration, MiscalibrationParams
from .robot_surrogate import (
    GRIP_OUTCOMES,
    INSERT_OUTCOMES,
    GripSpec,
    GripTable,
    InsertSpec,
    InsertTable,
    grip_physics,
    insert_physics,
    load_or_build,
)

if TYPE_CHECKING:
    from .node import EquipmentNode
    from .server import Server

__all__ = [
    "GripperWear",
    "GripperWearParams",
    "Miscalibration",
    "MiscalibrationParams",
    "RobotModelConfig",
    "RobotOutcome",
    "RobotSubsim",
    "check_robot_model",
    "make_robot_subsims",
    "robot_stats",
]

NonNegReal = Annotated[
    float, PlainValidator(lambda v: _real(v, False)), WithJsonSchema({"type": "number"}), DocType("number >= 0")
]
_BLOCK = 1024
FloatArray = NDArray[np.float64]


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
    mass_tolerance: NonNegReal = Field(0.1, description="Part mass tolerance, share of the mass (uniform +-).")
    mu: PositiveReal = Field(0.5, description="Mean finger-part friction coefficient.")
    mu_sigma: NonNegReal = Field(0.05, description="Standard deviation of the friction of a grasp.")
    force_n: PositiveReal = Field(1.5, description="Squeeze force per finger (the initial one in active modes), N.")
    grip_mode: Literal["passive", "slip", "shear"] = Field(
        "passive", description="Grip control: `passive`, `slip` (direct slip) or `shear` (inferred slip)."
    )
    crush_limit_n: PositiveReal = Field(20.0, description="Finger force that crushes the part, N.")
    accel_m_s2: PositiveReal = Field(1.0, description="Peak acceleration of the arm's moves, m/s^2.")
    lift_mm: NonNegReal = Field(100.0, description="Lift height of a grip episode, mm.")
    transfer_mm: NonNegReal = Field(200.0, description="Horizontal transfer of a grip episode, mm.")
    wear_per_op: NonNegReal = Field(0.0, description="Mean grip force share lost to wear per operation.")
    retries: Count = Field(2, description="Re-picks of a dropped part before it is lost.")
    place_tolerance_mm: PositiveReal = Field(
        0.5, description="Placement error beyond which a placement is a defect, mm."
    )
    repeatability_mm: NonNegReal = Field(0.02, description="Repeatability, standard deviation per axis, mm.")
    asbuilt_length_sigma_mm: NonNegReal = Field(0.5, description="As-built length errors, standard deviation, mm.")
    asbuilt_angle_sigma_mrad: NonNegReal = Field(1.0, description="As-built angle errors, standard deviation, mrad.")
    targets: PositiveCount = Field(8, description="Placement poses the robot is programmed with.")
    calibration_points: PositiveCount = Field(20, description="Points measured per joint in a calibration run.")
    calibration_point_time: PositiveSeconds = Field(5.0, description="Time per calibration point, seconds.")
    calibration_noise_mm: NonNegReal = Field(0.02, description="Calibration instrument noise per axis, mm.")
    reteach: DistType = Field(
        default_factory=lambda: Uniform(1200.0, 1800.0),
        description="Time to re-teach a replaced robot, seconds (default 20-30 min, uniform).",
    )
    replace_on: list[Name] = Field(
        default_factory=list, description="Failure modes (or `injected`) whose repair replaces the robot."
    )
    insertion: bool = Field(False, description="Whether each placement is a peg-in-hole insertion (seed case).")
    insert_mu: NonNegReal = Field(0.1, description="Peg-hole friction coefficient.")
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


@dataclass(frozen=True, slots=True)
class RobotOutcome:
    """One pick-and-place: final ``grip`` outcome (held / dropped / crushed), grip ``attempts``, total grip
    episode time ``duration_s`` (s), ``extra_s`` (s) the time of the re-picks (attempts after the first), placement
    ``error_m`` (m, nan unless held), ``insertion`` outcome (or None) and whether the placement is a
    ``defect`` (error beyond the tolerance or a failed insertion)."""

    grip: str
    attempts: int
    duration_s: float
    extra_s: float
    error_m: float
    insertion: str | None
    defect: bool


class RobotSubsim:
    """The sub-simulations of one robot (see the module docstring); ``prefix`` names its streams."""

    def __init__(
        self,
        sim: Any,
        prefix: str,
        cfg: RobotModelConfig,
        grip_table: GripTable | None = None,
        insert_table: InsertTable | None = None,
    ) -> None:
        self.sim, self.prefix, self.cfg = sim, prefix, cfg
        self.grip_table, self.insert_table = grip_table, insert_table
        self._gspec, self._ispec = cfg.grip_spec(), cfg.insert_spec()
        self._streams = {n: sim.stream(f"{prefix}/{n}") for n in ("mass", "friction", "wear", "repeatability")}
        self._streams["outcome"] = sim.stream(f"{prefix}/outcome")
        self._streams["target"] = sim.stream(f"{prefix}/target")
        self._reteach = cfg.reteach.sampler(sim.stream(f"{prefix}/reteach"))
        self.wear = 0.0
        self._loss: dict[object, float] = {}
        self.pending = False
        self._i = _BLOCK
        self._done = 0
        self._raw: dict[str, Any] = {}
        self._arr: dict[str, Any] = {}
        self._inc: list[float] = []
        self._lists: tuple[list[Any], ...] = ()
        self._j0 = self._folded = 0
        self.arm = Arm(
            sim,
            prefix,
            cfg.programming,
            targets=cfg.targets,
            length_sigma_m=cfg.asbuilt_length_sigma_mm / 1e3,
            angle_sigma_rad=cfg.asbuilt_angle_sigma_mrad / 1e3,
            calibration_points=cfg.calibration_points,
            calibration_noise_m=cfg.calibration_noise_mm / 1e3,
        )
        self.reset(0.0)

    # -- robot state -------------------------------------------------------------------------------------
    def replace_robot(self) -> None:
        """A new robot is installed (its program is made at :meth:`prepare`)."""
        self.arm.replace_robot()
        self.wear = 0.0
        self.pending = True
        self.replacements += 1
        self._invalidate()

    def prepare(self, server: Server) -> Generator[simpy.Event, Any, None]:
        """Before an operation: program a replaced robot (re-teach or calibrate), booked as setup."""
        if not self.pending:
            return
        self.pending = False
        mode = self.cfg.programming
        if mode == "taught":
            t = float(self._reteach())
            self.reteach_s += t
        elif mode == "offline-calibrated":
            t = self.cfg.calibration_s(self.arm.nominal.n)
            self.calibration_s += t
        else:
            t = 0.0
        self.arm.program()
        self._invalidate()
        server.log_event("robot-program", f"{mode} {t:g}s")
        if t > 0:
            yield from server.work(None, t, State.SETUP)

    def add_drift(self, rng: np.random.Generator, length_m: float, angle_rad: float) -> int:
        """Start a ``miscalibration`` drift (see :meth:`Arm.add_drift`); returns its key."""
        key = self.arm.add_drift(rng, length_m, angle_rad)
        self._invalidate()
        return key

    def remove_drift(self, key: int) -> None:
        self.arm.remove_drift(key)
        self._invalidate()

    def set_loss(self, key: object, loss: float | None) -> None:
        """Start (``loss`` share of the grip force) or end (``None``) a ``gripper-wear`` fault."""
        if loss is None:
            self._loss.pop(key, None)
        else:
            self._loss[key] = loss
        self._invalidate()

    def reset_wear(self) -> None:
        self.wear = 0.0
        self._invalidate()

    # -- operations ---------------------------------------------------------------------------------------
    def _draw(self) -> None:
        self._fold()
        c, s, a = self.cfg, self._streams, self.cfg.retries + 1
        self._raw = {
            "mass": c.mass_kg * (1 + c.mass_tolerance * s["mass"].uniform(-1, 1, _BLOCK)),
            "mu": np.maximum(0.02, c.mu + c.mu_sigma * s["friction"].standard_normal((_BLOCK, a))),
            "wear": s["wear"].exponential(c.wear_per_op, _BLOCK) if c.wear_per_op > 0 else np.zeros(_BLOCK),
            "rep": c.repeatability_mm / 1e3 * s["repeatability"].standard_normal((_BLOCK, 3)),
            "target": s["target"].integers(0, c.targets, _BLOCK),
            "u": s["outcome"].random((_BLOCK, a + 1)),
        }
        self._inc = self._raw["wear"].tolist()
        self._i = self._done = self._j0 = self._folded = 0

    def _invalidate(self) -> None:
        self._done = self._i

    def _force(self, wear: Any) -> Any:
        loss = math.prod(1 - v for v in self._loss.values())
        return self.cfg.force_n * np.maximum(0.05, 1 - wear) * loss

    def _compute(self) -> None:
        """Surrogate outcomes of the rest of the block for the current state (vectorized)."""
        self._fold()
        i, raw, cfg = self._i, self._raw, self.cfg
        inc = raw["wear"][i:]
        wear = self.wear + np.concatenate([[0.0], np.cumsum(inc[:-1])])
        mu = raw["mu"][i:]
        force = np.broadcast_to(self._force(wear)[:, None], mu.shape)
        assert self.grip_table is not None
        p, dur = self.grip_table.lookup(np.broadcast_to(raw["mass"][i:, None], mu.shape), mu, force)
        u = raw["u"][i:, :-1]
        code = np.where(u < p[..., 0], 0, np.where(u < p[..., 0] + p[..., 1], 1, 2))
        stop = code != 1
        k = np.where(stop.any(axis=1), stop.argmax(axis=1), code.shape[1] - 1)
        rows = np.arange(len(k))
        final = code[rows, k]
        used = np.arange(code.shape[1])[None, :] <= k[:, None]
        total = (dur * used).sum(axis=1)
        lat, tilt, err = self._geometry(raw["target"][i:], raw["rep"][i:])
        held = final == 0
        err_mm = np.where(held, err * 1e3, np.nan)
        bad_place = held & (err_mm > cfg.place_tolerance_mm)
        ins = np.full(len(k), -1)
        if cfg.insertion:
            assert self.insert_table is not None
            pi = np.cumsum(self.insert_table.lookup(lat, tilt), axis=-1)
            ins = np.where(held, (raw["u"][i:, -1:] >= pi[:, :-1]).sum(axis=1), -1)
        defect = ~held | bad_place | (ins > 0)
        extra = total - dur[:, 0]
        self._arr = {
            "attempts": k + 1,
            "drops": ((code == 1) & used).sum(axis=1),
            "lost": ~held,
            "crushes": final == 2,
            "place_defects": bad_place,
            "defects": defect,
            "err_mm": err_mm,
            "ins": ins,
        }
        self._defect, self._extra = defect.tolist(), extra.tolist()
        self._lists = (final.tolist(), (k + 1).tolist(), total.tolist(), err_mm.tolist(), ins.tolist())
        self._j0 = self._folded = i
        self._done = _BLOCK

    def _fold(self) -> None:
        """Add the surrogate outcomes consumed since the last fold to the counters."""
        if self._folded >= self._i or not self._arr:
            return
        a, b = self._folded - self._j0, self._i - self._j0
        arr = self._arr
        n = b - a
        att = int(arr["attempts"][a:b].sum())
        self.ops += n
        self.attempts += att
        self.repicks += att - n
        for name in ("drops", "lost", "crushes", "place_defects", "defects"):
            setattr(self, name, getattr(self, name) + int(arr[name][a:b].sum()))
        err = arr["err_mm"][a:b]
        self._err_blocks.append(err[~np.isnan(err)])
        ins = arr["ins"][a:b]
        for j in range(len(INSERT_OUTCOMES)):
            self.insert_outcomes[j] += int((ins == j).sum())
        self._folded = self._i

    def _geometry(self, target: Any, rep: Any) -> tuple[Any, Any, Any]:
        """Lateral error (mm), tilt in the error's plane (rad), placement error norm (m)."""
        e = self.arm.sys_dp[target] + rep
        lat = np.hypot(e[..., 0], e[..., 1])
        safe = np.where(lat > 0, lat, 1.0)
        ux, uy = e[..., 0] / safe, e[..., 1] / safe
        dphi = self.arm.sys_dphi[target]
        tilt = -uy * dphi[..., 0] + ux * dphi[..., 1]
        return lat * 1e3, tilt, np.linalg.norm(e, axis=-1)

    def operate(self) -> RobotOutcome:
        """One pick-and-place (see the module docstring)."""
        if self._i >= _BLOCK:
            self._draw()
        i = self._i
        if self.cfg.fidelity == "physics":
            return self._physics()
        if self._done <= i:
            self._compute()
        self._i = i + 1
        self.wear += self._inc[i]
        j = i - self._j0
        final, attempts, total, err_mm, ins = self._lists
        name = INSERT_OUTCOMES[ins[j]] if ins[j] >= 0 else None
        grip = GRIP_OUTCOMES[final[j]]
        return RobotOutcome(grip, attempts[j], total[j], self._extra[j], err_mm[j] / 1e3, name, self._defect[j])

    def _physics(self) -> RobotOutcome:
        i, raw, cfg = self._i, self._raw, self.cfg
        codes: list[int] = []
        durs: list[float] = []
        force = float(self._force(self.wear))
        for mu in raw["mu"][i].tolist():
            c, d = grip_physics(self._gspec, float(raw["mass"][i]), mu, force)
            codes.append(c)
            durs.append(d)
            if c != 1:
                break
        self.wear += self._inc[i]
        self._i = i + 1
        n, final = len(codes), codes[-1]
        self.ops += 1
        self.attempts += n
        self.drops += codes.count(1)
        self.repicks += n - 1
        if final != 0:
            self.lost += 1
            self.crushes += final == 2
            self.defects += 1
            return RobotOutcome(GRIP_OUTCOMES[final], n, sum(durs), sum(durs[1:]), math.nan, None, True)
        lat, tilt, err = self._geometry(raw["target"][i], raw["rep"][i])
        ins = insert_physics(self._ispec, float(lat), float(tilt)) if cfg.insertion else None
        err_mm = float(err) * 1e3
        self._err_blocks.append(np.array([err_mm]))
        bad_place = err_mm > cfg.place_tolerance_mm
        self.place_defects += bad_place
        name = None
        if ins is not None:
            name = INSERT_OUTCOMES[ins]
            self.insert_outcomes[ins] += 1
        defect = bad_place or (ins is not None and ins != 0)
        self.defects += defect
        return RobotOutcome("held", n, sum(durs), sum(durs[1:]), err_mm / 1e3, name, defect)

    def place(self, n: int) -> tuple[int, float]:
        """``n`` placements of a placer: (defective placements, extra time s); a lost part is a defect."""
        if self.cfg.fidelity == "physics":
            outs = [self.operate() for _ in range(n)]
            return sum(o.defect for o in outs), sum(o.extra_s for o in outs)
        bad, extra = 0, 0.0
        while n:
            if self._i >= _BLOCK:
                self._draw()
            if self._done <= self._i:
                self._compute()
            i = self._i
            m = min(n, _BLOCK - i)
            a = i - self._j0
            bad += sum(self._defect[a : a + m])
            extra += sum(self._extra[a : a + m])
            self.wear += sum(self._inc[i : i + m])
            self._i = i + m
            n -= m
        return bad, extra

    @property
    def errors(self) -> FloatArray:
        """Placement errors of the held parts since the warm-up, mm."""
        self._fold()
        return np.concatenate(self._err_blocks) if self._err_blocks else np.zeros(0)

    # -- statistics ---------------------------------------------------------------------------------------
    def reset(self, now: float) -> None:
        """Warm-up: counters start over."""
        self._folded = self._i
        self.ops = self.attempts = self.drops = self.repicks = self.lost = self.crushes = 0
        self.place_defects = self.defects = self.replacements = 0
        self.insert_outcomes = [0] * len(INSERT_OUTCOMES)
        self._err_blocks: list[FloatArray] = []
        self.calibration_s = self.reteach_s = 0.0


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
    rec.watch("maintenance", on_maintenance)
    return subs


# -- fault kinds --------------------------------------------------------------------------------------------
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

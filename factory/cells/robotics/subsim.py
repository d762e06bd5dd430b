"""Robot sub-simulations embedded in robot and placer stations: grip physics, as-built kinematics, insertion.

A station with a ``robot_model`` table asks its :class:`RobotSubsim` (one per server: one robot each)
about every pick-and-place and gets a :class:`RobotOutcome` with a duration:

* **Grip.** The part's mass (``mass_kg`` within ``+- mass_tolerance``, uniform, stream ``<robot>/mass``)
  and the friction of each grasp (``mu +- mu_sigma``, normal: the first from ``<robot>/friction``, those of
  the re-picks from ``<robot>/repick-friction``, drawn only for a dropped part) are drawn; the squeeze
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
  repeatability noise (``repeatability_mm`` per axis, ``<robot>/repeatability``; without insertion only
  the error's norm is needed, and the noise is drawn as its normal component along the systematic error
  and the chi-square square of the rest: the same distribution of the norm); beyond
  ``place_tolerance_mm`` the placement is a defect.
* **Insertion** (``insertion = true``): the lateral error and tilt (in the target frame) go into the
  peg-in-hole model (:func:`factory.robots.insert`, the seed's parts and RCC); anything but success is
  a defect.

A robot is replaced when a failure mode named in ``replace_on`` is repaired: the new one must be
re-taught (``reteach``, the seed's 20-30 min, ``taught``), calibrated (joints x ``calibration_points``
x ``calibration_point_time``, ``offline-calibrated``) or nothing (``offline-nominal``) before its next
operation (booked as setup). ``fidelity = "physics"`` runs the sub-simulations every operation;
``"surrogate"`` looks them up in tables built from physics runs (:mod:`factory.cells.robotics.surrogate`;
its uniforms come from ``<robot>/outcome`` and, for re-picks, ``<robot>/repick-outcome``). Both consume
the same random inputs (a part dropped at its first grasp takes the next ``retries`` re-pick frictions,
used or not), so they can be compared run for run.

The configuration is :class:`~factory.cells.robotics.robot_model.RobotModelConfig`; the fault kinds
``gripper-wear`` (the grip force drops by ``loss`` for ``duration``) and ``miscalibration`` (the
as-built model drifts for ``duration``, until the robot is re-mastered), both in
:mod:`factory.cells.robotics.faults`, act on the :class:`RobotSubsim` of a station; a station makes its
sub-simulations with :func:`factory.cells.robotics.embed.make_robot_subsims`.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Generator
from typing import TYPE_CHECKING, Any

import numpy as np
import simpy

from ...sim.states import State
from .arm import Arm
from .outcomes import (
    BLOCK,
    CLEAN_PLACEMENT,
    GRIP_NAMES,
    INSERT_NAMES,
    FloatArray,
    RobotOutcome,
    SlotPool,
    new_outcome,
)
from .robot_model import RobotModelConfig
from .surrogate import GRIP_OUTCOMES, INSERT_OUTCOMES, GripTable, InsertTable, grip_physics, insert_physics

if TYPE_CHECKING:
    from ..core.server import Server

__all__ = ["RobotSubsim"]


class RobotSubsim:
    """The sub-simulations of one robot (see the module docstring); ``prefix`` names its streams.

    Random inputs are drawn per stream in blocks of ``BLOCK`` operations (:meth:`_draw`); those of the
    re-picks only for the operations that drop the part at the first grasp: operation by operation, each
    such one takes the next ``retries`` slots of the re-pick pools (:class:`SlotPool`), whatever its outcome
    is then and however often it is worked out again. At
    ``fidelity = "surrogate"`` the outcomes of the rest of a block are worked out at once for the
    robot's current state (:meth:`_compute`, vectorised) and again whenever that state changes (wear
    reset, a new robot or program, a fault). :meth:`operate` and :meth:`place` then only hand them out:
    ready-made :class:`RobotOutcome` tuples and running sums of defects and extra time. Counters are
    folded in from the block's arrays when read (:meth:`_fold`).
    """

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
        self._gspec = cfg.grip_spec()
        self._ispec = cfg.insert_spec() if cfg.insertion else None
        self._streams = {n: sim.stream(f"{prefix}/{n}") for n in ("mass", "friction", "wear", "repeatability")}
        self._streams["outcome"] = sim.stream(f"{prefix}/outcome")
        self._streams["target"] = sim.stream(f"{prefix}/target")
        self._reteach = cfg.reteach.sampler(sim.stream(f"{prefix}/reteach"))
        self._surrogate = cfg.fidelity == "surrogate"
        # per-station constants of the draws and outcomes
        self._a = cfg.retries + 1
        self._mass = (cfg.mass_kg * (1 - cfg.mass_tolerance), cfg.mass_kg * (1 + cfg.mass_tolerance))
        self._rep_m = cfg.repeatability_mm / 1e3
        self._tol_m = cfg.place_tolerance_mm / 1e3
        repick = sim.stream(f"{prefix}/repick-friction")
        #: Frictions and outcome uniforms of the re-picks, by slot; slot ``_slot0`` is operation ``_j0``'s.
        self._mu_pool = SlotPool(lambda n: self._friction(repick, n))
        self._u_pool = SlotPool(sim.stream(f"{prefix}/repick-outcome").random)
        self._slot0 = 0
        #: Grip force wear (share) before operation ``_wi`` of the block; see :attr:`wear`.
        self._wear = 0.0
        self._wi = 0
        self._loss: dict[object, float] = {}
        self.pending = False
        #: Next operation of the block; outcomes are computed for [_j0, _done), folded for [_j0, _folded).
        self._i = BLOCK
        self._done = 0
        self._j0 = self._folded = 0
        #: Operations below ``_ready`` (``_pready``) have their outcomes (their events) ready (0: none).
        self._ready = self._pready = 0
        #: :meth:`place`: the ready operations with a defect or re-pick time (``_ev_pos``, ascending, with
        #: those; ``_ev_k``: the next one), and ``_nxt``: the next one's position, at most ``_pready`` (-1:
        #: none ready), so that ``i + n <= _nxt`` tells that the next ``n`` placements are ready and clean.
        self._ev_pos: list[int] = []
        self._ev_bad: list[int] = []
        self._ev_extra: list[float] = []
        self._ev_k = 0
        self._nxt = -1
        self._raw: dict[str, Any] = {}
        self._arr: dict[str, Any] = {}
        self._inc: list[float] = []
        self._rows: list[Any] = []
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
    @property
    def wear(self) -> float:
        """Share of the grip force lost to wear before the next operation."""
        self._sync_wear()
        return self._wear

    @wear.setter
    def wear(self, value: float) -> None:
        self._sync_wear()
        self._wear = value

    def _sync_wear(self) -> None:
        """Add the wear of the operations done since the last sync (in order, one by one)."""
        i, wi = self._i, self._wi
        if wi < i and self._inc:
            w = self._wear
            for v in self._inc[wi:i]:
                w += v
            self._wear = w
        self._wi = i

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
        """Draw the random inputs of the next ``BLOCK`` operations, one vectorised call per stream."""
        self._fold()
        self._sync_wear()
        self._slot0 = self._slot_at(self._i)
        c, s, n = self.cfg, self._streams, BLOCK
        raw = {
            "mass": s["mass"].uniform(*self._mass, n),
            "mu": self._friction(s["friction"], n),
            "wear": s["wear"].exponential(c.wear_per_op, n) if c.wear_per_op > 0 else np.zeros(n),
            "target": s["target"].integers(0, c.targets, n),
            "u": s["outcome"].random(n),
        }
        rng = s["repeatability"]
        if c.insertion:
            raw["rep"] = rng.normal(0.0, self._rep_m, (n, 3))
            raw["u_insert"] = s["outcome"].random(n)
        else:  # only the error's norm matters: the noise along the systematic error, and across it squared
            raw["rep"] = rng.normal(0.0, self._rep_m, n)
            across2 = rng.standard_exponential(n)
            across2 *= 2.0 * self._rep_m**2  # s^2 chi-square(2)
            raw["rep2"] = across2
        self._raw = raw
        self._inc = raw["wear"].tolist() if c.wear_per_op > 0 else []
        self._i = self._done = self._j0 = self._folded = self._wi = 0
        self._ready = self._pready = 0
        self._nxt = -1
        self._arr = {}

    def _friction(self, rng: np.random.Generator, n: int) -> FloatArray:
        """``n`` grasp frictions: normal ``mu +- mu_sigma``, at least 0.02."""
        mu = rng.normal(self.cfg.mu, self.cfg.mu_sigma, n)
        return np.maximum(mu, 0.02, out=mu)

    def _slot_at(self, i: int) -> int:
        """The first re-pick slot of operation ``i`` of the block (``i`` at least ``_j0``): ``_slot0`` plus
        ``retries`` per operation of the computed range before ``i`` that dropped its part at the first grasp."""
        rows = self._arr.get("rows")
        if rows is None or i <= self._j0:
            return self._slot0
        return self._slot0 + (self._a - 1) * int(np.searchsorted(rows, i - self._j0))

    def _invalidate(self) -> None:
        """The robot's state changed: outcomes not yet handed out are worked out again."""
        self._done = self._i
        self._ready = self._pready = 0
        self._nxt = -1

    def _force(self, wear: Any) -> Any:
        """Squeeze force per finger, N, at the given wear share(s)."""
        loss = math.prod(1 - v for v in self._loss.values())
        return self.cfg.force_n * np.maximum(0.05, 1 - wear) * loss

    def _compute(self) -> None:
        """Surrogate outcomes of the rest of the block for the current state (vectorized).

        Every operation grips once (friction and outcome uniform from the block); those that dropped the
        part grip again with the frictions and uniforms of their re-pick slots, attempt by attempt, up to
        ``retries`` times (a uniform ``u`` per attempt decides held / dropped / crushed from the
        interpolated probabilities)."""
        self._fold()
        self._sync_wear()
        i, raw, cfg, a = self._i, self._raw, self.cfg, self._a
        self._slot0 = self._slot_at(i)
        n = BLOCK - i
        force: Any
        if cfg.wear_per_op > 0:
            cum = np.cumsum(raw["wear"][i:])
            wear = np.empty(n)
            wear[0] = self._wear
            wear[1:] = self._wear + cum[:-1]
            force = self._force(wear)
        else:
            force = float(self._force(self._wear))  # one force for the whole block
        mass, mu = raw["mass"][i:], raw["mu"][i:]
        table = self.grip_table
        assert table is not None
        final = table.outcomes(mass, mu, force, raw["u"][i:])  # the first grasp's duration: when asked
        # the operations that dropped the part at the first grasp and grip again (few, as a rule): their
        # attempts and re-pick time, by row
        rows = np.flatnonzero(final == 1) if a > 1 else np.zeros(0, dtype=np.intp)
        k = len(rows)
        r_attempts = np.ones(k, dtype=np.int64)
        r_extra = np.zeros(k)
        if k:
            mu_r = self._mu_pool.take(self._slot0, k * (a - 1)).reshape(k, a - 1)
            u_r = self._u_pool.take(self._slot0, k * (a - 1)).reshape(k, a - 1)
            sel = np.arange(k)  # the rows still gripping
            m, f = mass[rows], force[rows] if np.ndim(force) else force
            for t in range(1, a):
                ut = u_r[sel, t - 1]
                p_held, p_kept, dur = table.lookup_cols(m, mu_r[sel, t - 1], f)
                code = (ut >= p_held).view(np.int8) + (ut >= p_kept).view(np.int8)
                r_extra[sel] += dur
                r_attempts[sel] = t + 1
                final[rows[sel]] = code
                go = code == 1
                if t == a - 1 or not go.any():
                    break
                sel, m = sel[go], m[go]
                if np.ndim(f):
                    f = f[go]
        lost = np.flatnonzero(final)
        target, rep = raw["target"][i:], raw["rep"][i:]
        if cfg.insertion:
            lat, tilt, err = self._geometry(target, rep)
        else:
            err = self._error(target, rep, raw["rep2"][i:])
        err[lost] = np.nan  # no placement error without a part
        bad_place = err > self._tol_m  # False where nan
        defect = bad_place.copy()
        defect[lost] = True
        arr = {
            "final": final,
            "rows": rows,
            "r_attempts": r_attempts,
            "r_extra": r_extra,
            "grip_in": (mass, mu, force),
            "err_m": err,
            "bad_place": bad_place,
            "defects": defect,
        }
        if cfg.insertion:
            assert self.insert_table is not None
            pi = np.cumsum(self.insert_table.lookup(lat, tilt), axis=-1)
            ins = np.where(final == 0, (raw["u_insert"][i:, None] >= pi[:, :-1]).sum(axis=1), -1)
            defect |= ins > 0
            arr["ins"] = ins
        self._arr = arr
        self._j0 = self._folded = i
        self._done = BLOCK
        self._ready = self._pready = 0
        self._nxt = -1

    def _make_outcomes(self) -> None:
        """The fields of the :class:`RobotOutcome` of every computed operation, as plain tuples indexed by
        operation (``_rows``); :meth:`operate` makes the outcome from its row. (Plain tuples of numbers and
        strings leave the garbage collector's lists at its next pass; named tuples would stay on them.)"""
        arr = self._arr
        ins = arr.get("ins")
        assert self.grip_table is not None
        mass, mu, force = arr["grip_in"]
        total = self.grip_table.lookup_cols(mass, mu, force, (2,))[0]  # the first grasp's
        attempts = np.ones(len(total), dtype=np.int64)
        attempts[arr["rows"]] = arr["r_attempts"]
        extra = np.zeros(len(total))
        extra[arr["rows"]] = arr["r_extra"]
        total += extra
        rows = zip(
            GRIP_NAMES[arr["final"]].tolist(),
            attempts.tolist(),
            total.tolist(),
            extra.tolist(),
            arr["err_m"].tolist(),
            INSERT_NAMES[ins + 1].tolist() if ins is not None else [None] * len(arr["final"]),
            arr["defects"].tolist(),
            strict=True,
        )
        self._rows = [None] * self._j0
        self._rows.extend(rows)
        self._ready = self._done

    def _make_events(self) -> None:
        """The computed operations with a defect or re-pick time (few, as a rule), for :meth:`place`."""
        arr, j0 = self._arr, self._j0
        at = np.union1d(np.flatnonzero(arr["defects"]), arr["rows"])
        extra = np.zeros(len(at))
        extra[np.searchsorted(at, arr["rows"])] = arr["r_extra"]
        self._ev_pos = (at + j0).tolist()
        self._ev_bad = arr["defects"][at].view(np.int8).tolist()
        self._ev_extra = extra.tolist()
        self._ev_k = bisect.bisect_left(self._ev_pos, self._i)
        self._pready = self._done

    def _fold(self) -> None:
        """Add the surrogate outcomes consumed since the last fold to the counters."""
        if self._folded >= self._i or not self._arr:
            return
        a, b = self._folded - self._j0, self._i - self._j0
        arr = self._arr
        n = b - a
        final = arr["final"][a:b]  # 0 held, 1 dropped, 2 crushed
        lost = int(np.count_nonzero(final))
        crushed = int(final.sum()) - lost
        lo, hi = np.searchsorted(arr["rows"], (a, b)).tolist()  # the rows re-picked among them
        att = n + int(arr["r_attempts"][lo:hi].sum()) - (hi - lo)
        self.ops += n
        self.attempts += att
        self.repicks += att - n
        self.drops += att - n + lost - crushed
        self.lost += lost
        self.crushes += crushed
        self.place_defects += int(np.count_nonzero(arr["bad_place"][a:b]))
        self.defects += int(np.count_nonzero(arr["defects"][a:b]))
        self._err_blocks.append(arr["err_m"][a:b].copy())  # nan where not held (a copy: no block kept)
        if "ins" in arr:
            counts = np.bincount(arr["ins"][a:b] + 1, minlength=len(INSERT_OUTCOMES) + 1).tolist()
            for j in range(len(INSERT_OUTCOMES)):
                self.insert_outcomes[j] += counts[j + 1]
        self._folded = self._i

    def _error(self, target: Any, along: Any, across2: Any) -> Any:
        """Placement error norm (m) at the given targets: the norm of the systematic error plus the
        repeatability noise, given as its component ``along`` the systematic error (m) and the square of
        the rest (``across2``, m^2). (For isotropic normal noise of deviation ``s`` per axis these are
        normal of deviation ``s`` and ``s^2`` times a chi-square with 2 degrees of freedom: the same
        distribution of the norm as from three normals.)"""
        sys_dp = self.arm.sys_dp
        norm = np.take(np.sqrt(np.einsum("ki,ki->k", sys_dp, sys_dp)), target)
        if np.ndim(norm) == 0:
            return math.sqrt((float(norm) + float(along)) ** 2 + float(across2))
        norm += along
        norm *= norm
        norm += across2
        return np.sqrt(norm, out=norm)

    def _geometry(self, target: Any, rep: Any) -> tuple[Any, Any, Any]:
        """Lateral error (mm), tilt in the error's plane (rad), placement error norm (m)."""
        e = np.take(self.arm.sys_dp, target, axis=0)
        e += rep
        lat = np.hypot(e[..., 0], e[..., 1])
        safe = np.where(lat > 0, lat, 1.0)
        ux, uy = e[..., 0] / safe, e[..., 1] / safe
        dphi = np.take(self.arm.sys_dphi, target, axis=0)
        tilt = -uy * dphi[..., 0] + ux * dphi[..., 1]
        return lat * 1e3, tilt, np.sqrt(np.einsum("...i,...i->...", e, e))

    def operate(self) -> RobotOutcome:
        """One pick-and-place (see the module docstring)."""
        i = self._i
        if i < self._ready:  # the surrogate's outcome is ready
            self._i = i + 1
            return new_outcome(RobotOutcome, self._rows[i])
        return self._operate()

    def _operate(self) -> RobotOutcome:
        """:meth:`operate` when the outcome is not ready: a new block, new outcomes or the physics."""
        if self._i >= BLOCK:
            self._draw()
        if not self._surrogate:
            return self._physics()
        if self._done <= self._i:
            self._compute()
        if self._ready <= self._i:
            self._make_outcomes()
        return self.operate()

    def _physics(self) -> RobotOutcome:
        self._sync_wear()
        i, raw, cfg, a = self._i, self._raw, self.cfg, self._a
        force = float(self._force(self._wear))
        mass = float(raw["mass"][i])
        c, d = grip_physics(self._gspec, mass, float(raw["mu"][i]), force)
        codes, durs = [c], [d]
        if c == 1 and a > 1:  # dropped: re-pick with the frictions of the next slots
            for mu in self._mu_pool.take(self._slot0, a - 1).tolist():
                c, d = grip_physics(self._gspec, mass, mu, force)
                codes.append(c)
                durs.append(d)
                if c != 1:
                    break
            self._slot0 += a - 1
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
        ins = None
        if cfg.insertion:
            assert self._ispec is not None
            lat, tilt, err = self._geometry(raw["target"][i], raw["rep"][i])
            ins = insert_physics(self._ispec, float(lat), float(tilt))
        else:
            err = self._error(raw["target"][i], raw["rep"][i], raw["rep2"][i])
        err_m = float(err)
        self._err_blocks.append(np.array([err_m]))
        bad_place = err_m > self._tol_m
        self.place_defects += bad_place
        name = None
        if ins is not None:
            name = INSERT_OUTCOMES[ins]
            self.insert_outcomes[ins] += 1
        defect = bad_place or (ins is not None and ins != 0)
        self.defects += defect
        return RobotOutcome("held", n, sum(durs), sum(durs[1:]), err_m, name, defect)

    def place(self, n: int) -> tuple[int, float]:
        """``n`` placements of a placer: (defective placements, extra time s); a lost part is a defect."""
        e = self._i + n
        if e <= self._nxt:  # all n outcomes are ready, without a defect or a re-pick
            self._i = e
            return CLEAN_PLACEMENT
        return self._place(n)

    def _place(self, n: int) -> tuple[int, float]:
        """:meth:`place` with defects or re-picks, across blocks, with new outcomes or with the physics."""
        if not self._surrogate:
            outs = [self.operate() for _ in range(n)]
            return sum(o.defect for o in outs), sum(o.extra_s for o in outs)
        bad, extra = 0, 0.0
        while n:
            if self._i >= BLOCK:
                self._draw()
            if self._done <= self._i:
                self._compute()
            if self._pready <= self._i:
                self._make_events()
            i = self._i
            e = min(i + n, self._pready)
            pos = self._ev_pos
            k = bisect.bisect_left(pos, i, self._ev_k)  # (operate may have gone past some)
            while k < len(pos) and pos[k] < e:
                bad += self._ev_bad[k]
                extra += self._ev_extra[k]
                k += 1
            self._ev_k = k
            self._nxt = min(pos[k], self._pready) if k < len(pos) else self._pready
            self._i = e
            n -= e - i
        return bad, extra

    @property
    def errors(self) -> FloatArray:
        """Placement errors of the held parts since the warm-up, mm."""
        self._fold()
        err = np.concatenate(self._err_blocks) if self._err_blocks else np.zeros(0)
        return err[~np.isnan(err)] * 1e3

    # -- statistics ---------------------------------------------------------------------------------------
    def reset(self, now: float) -> None:
        """Warm-up: counters start over."""
        self._folded = self._i
        self.ops = self.attempts = self.drops = self.repicks = self.lost = self.crushes = 0
        self.place_defects = self.defects = self.replacements = 0
        self.insert_outcomes = [0] * len(INSERT_OUTCOMES)
        #: Placement errors (m, nan: not held) of the operations since the warm-up, by stretch.
        self._err_blocks: list[FloatArray] = []
        self.calibration_s = self.reteach_s = 0.0

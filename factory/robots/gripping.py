"""Two-finger parallel gripping in pymunk: lift, transfer and placement of a part with mass, friction and a crush limit.

A station asks "grip this part and carry it" and gets a :class:`GripResult`: the outcome (``"held"``, ``"dropped"``
or ``"crushed"``), the slip of the part in the fingers (mm), the final grip force (N) and the episode duration (s).
Everything is SI inside (m, kg, N, s); slip is reported in millimetres.

The set-up (planar, gravity along -y, fixed 1 ms steps, no randomness unless ``rng`` is passed):

* the **part** is a dynamic box (mass ``mass_kg``, side ``part_size_m``, shape friction 1) resting on a static table;
* the **palm** is a kinematic body that follows the motion profile (acceleration-limited, triangular or trapezoidal
  velocity: lift by ``lift_height_m``, horizontal transfer by ``transfer_m``, lowering back to the table);
* each **finger** is a dynamic box (mass ``finger_mass_kg``, infinite moment, shape friction ``mu``) held on the palm
  by a ``GrooveJoint`` along the closing axis; a constant squeeze force ``F`` is applied to each finger every step
  (ramped in over ``RAMP_S``), so the normal force on each contact is ``F`` and never an unlimited motor force.
  pymunk multiplies the two shape frictions, so the finger-part pair has friction ``mu``;
* two soft centring springs (``DampedSpring``, rest length set once the grasp has settled) tie the fingers to the palm,
  so a horizontal transfer moves the part; they carry no force while the palm moves vertically;
* ``collision_slop`` is 0.02 mm (<= 0.05 mm) and the solver runs 50 iterations.

Contact forces are read from pymunk arbiters after every step: ``normal force = |impulse . n| / dt`` and
``shear force = |impulse x n| / dt``. Outcomes come from the simulation state: **crushed** when the peak measured
normal force of a finger exceeds ``crush_limit_n``, **dropped** when the part has slid ``drop_slip_m`` relative to the
fingers (or lost contact with them), else **held**. A two-finger hold needs ``F >= m (g + a) / (2 mu)``
(:func:`coulomb_threshold_n`).

Grip modes (the seed's tribological sensing schemes):

* ``"passive"``: the fixed force ``force_n`` throughout;
* ``"slip"`` (direct slip): start at ``force_n``; whenever the slip sensor sees more than ``SLIP_SENSOR_M`` (10 um)
  of relative motion, raise the force by ``SLIP_STEP`` (5 %), in every phase; never lowered;
* ``"shear"`` (inferred slip): while the palm creeps up, raise the force in steps as long as the measured shear force
  still rises with the grip force (elasticity dS/S / dF/F above ``SHEAR_ELASTICITY``); the force where the slope
  vanishes is the optimum ``F_w`` for the weight ``S_w``; then a **holding loop** keeps ``F >= F_w S / S_w``
  (accelerations raise the apparent weight ``S``), never lowering it.

>>> out = grip_trial(mass_kg=0.1, mu=0.5, force_n=1.2, mode="passive")
>>> out.outcome, out.slip_mm < 0.05, round(out.final_force_n, 2)
('held', True, 1.2)
>>> grip_trial(mass_kg=0.1, mu=0.5, force_n=0.9, mode="passive").outcome
'dropped'
>>> out = grip_trial(mass_kg=0.1, mu=0.5, force_n=0.3, mode="slip")
>>> out.outcome, out.final_force_n >= coulomb_threshold_n(0.1, 0.5)
('held', True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

__all__ = [
    "DT_S",
    "GRAVITY_M_S2",
    "GripMode",
    "GripOutcome",
    "GripResult",
    "GripTrace",
    "MotionProfile",
    "coulomb_threshold_n",
    "grip_trial",
]

GripMode = Literal["passive", "slip", "shear"]
GripOutcome = Literal["held", "dropped", "crushed"]

DT_S = 1e-3
"""Fixed physics step, s."""
GRAVITY_M_S2 = 9.81
"""Standard gravity, m/s^2."""
RAMP_S = 0.05
"""Time over which the squeeze force is ramped in, s."""
SETTLE_S = 0.05
"""Settling time after the ramp and after release, s."""
SLIP_SENSOR_M = 1e-5
"""Slip sensor resolution: relative motion that counts as slip, m (the seed: < 10 micron)."""
SLIP_STEP = 0.05
"""Relative force increment of the slip controller per detected slip."""
SHEAR_STEP = 0.05
"""Relative force increment of the shear (inferred-slip) weighing."""
SHEAR_DWELL_S = 0.02
"""Dwell per weighing step of the shear mode, s."""
SHEAR_ELASTICITY = 0.3
"""Weighing stops when (dS / S) / (dF / F) falls below this (1 while slipping, 0 when held)."""
WEIGH_SPEED_M_S = 0.005
"""Palm creep speed while the shear mode weighs the part, m/s."""
COLLISION_SLOP_M = 2e-5
"""pymunk collision slop, m (<= 0.05 mm)."""
PLACE_GAP_M = 5e-4
"""Height above the table at which the part is released, m."""
MAX_MASS_RATIO = 20.0
"""Largest allowed part / finger mass ratio (solver stability)."""


def coulomb_threshold_n(mass_kg: float, mu: float, accel_m_s2: float = 1.0, g_m_s2: float = GRAVITY_M_S2) -> float:
    """Least squeeze force per finger, N, for a two-finger hold under vertical acceleration: ``m (g + a) / (2 mu)``.

    >>> round(coulomb_threshold_n(0.1, 0.5, 1.0), 4)
    1.081
    """
    return mass_kg * (g_m_s2 + accel_m_s2) / (2.0 * mu)


@dataclass(frozen=True)
class MotionProfile:
    """Acceleration-limited point-to-point move: distance ``distance_m`` (m), peak acceleration ``accel_m_s2``
    (m/s^2), speed limit ``max_speed_m_s`` (m/s); triangular velocity if the limit is not reached, else trapezoidal.

    >>> p = MotionProfile(0.1, 1.0)
    >>> round(p.duration_s, 4), round(p.position_m(p.duration_s), 6)
    (0.6325, 0.1)
    """

    distance_m: float
    accel_m_s2: float
    max_speed_m_s: float = 1.0

    @property
    def _v_peak(self) -> float:
        return min(self.max_speed_m_s, math.sqrt(abs(self.distance_m) * self.accel_m_s2))

    @property
    def duration_s(self) -> float:
        """Move time, s."""
        if self.distance_m == 0.0:
            return 0.0
        v = self._v_peak
        return abs(self.distance_m) / v + v / self.accel_m_s2

    def velocity_m_s(self, t_s: float) -> float:
        """Signed velocity at time ``t_s`` after the start, m/s."""
        total = self.duration_s
        if t_s <= 0.0 or t_s >= total:
            return 0.0
        speed = min(self._v_peak, self.accel_m_s2 * t_s, self.accel_m_s2 * (total - t_s))
        return math.copysign(speed, self.distance_m)

    def position_m(self, t_s: float) -> float:
        """Signed distance covered at time ``t_s``, m (exact integral of :meth:`velocity_m_s`)."""
        total = self.duration_s
        t = min(max(t_s, 0.0), total)
        v = self._v_peak
        a = self.accel_m_s2
        ta = v / a
        if t <= ta:
            s = 0.5 * a * t * t
        elif t <= total - ta:
            s = 0.5 * a * ta * ta + v * (t - ta)
        else:
            s = abs(self.distance_m) - 0.5 * a * (total - t) ** 2
        return math.copysign(s, self.distance_m)


@dataclass
class GripTrace:
    """Per-step record (``record=True``): time (s), phase name, commanded squeeze force (N), measured normal force of
    each finger (N), total measured shear force on the part (N) and slip of the part relative to the fingers (m)."""

    time_s: list[float] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)
    command_n: list[float] = field(default_factory=list)
    normal_left_n: list[float] = field(default_factory=list)
    normal_right_n: list[float] = field(default_factory=list)
    shear_n: list[float] = field(default_factory=list)
    slip_m: list[float] = field(default_factory=list)


@dataclass(frozen=True)
class GripResult:
    """Outcome of one grasp episode.

    ``outcome``: ``"held"``, ``"dropped"`` or ``"crushed"``; ``slip_mm``: largest slip of the part relative to the
    fingers during lift, transfer and lowering, mm; ``final_force_n``: squeeze force per finger at the end, N;
    ``duration_s``: simulated episode time, s; ``peak_force_n``: peak measured normal force of a finger, N;
    ``threshold_n``: ``m (g + a) / (2 mu)``, N; ``phase``: phase in which the episode ended; ``trace``: per-step
    record if asked for.
    """

    outcome: GripOutcome
    slip_mm: float
    final_force_n: float
    duration_s: float
    peak_force_n: float
    threshold_n: float
    mode: GripMode
    phase: str
    trace: GripTrace | None = None


def _check(name: str, value: float, *, positive: bool = True) -> None:
    if not math.isfinite(value) or (value <= 0.0 if positive else value < 0.0):
        raise ValueError(f"{name} must be a finite {'positive' if positive else 'non-negative'} number, got {value!r}")


def grip_trial(
    mass_kg: float = 0.1,
    mu: float = 0.5,
    force_n: float = 1.2,
    mode: GripMode = "passive",
    *,
    crush_limit_n: float = 20.0,
    max_force_n: float | None = None,
    lift_accel_m_s2: float = 1.0,
    lift_height_m: float = 0.1,
    transfer_m: float = 0.2,
    max_speed_m_s: float = 1.0,
    part_size_m: float = 0.03,
    finger_mass_kg: float | None = None,
    drop_slip_m: float = 0.005,
    rng: np.random.Generator | None = None,
    noise_rel: float = 0.01,
    record: bool = False,
) -> GripResult:
    """Simulate one grasp episode: close, (weigh), lift, transfer, lower, release.

    Parameters (SI): ``mass_kg`` part mass, kg; ``mu`` finger-part friction coefficient; ``force_n`` squeeze force per
    finger, N (the initial force in the active modes); ``mode`` ``"passive"``, ``"slip"`` or ``"shear"``;
    ``crush_limit_n`` normal force that crushes the part, N; ``max_force_n`` actuator limit of the active modes, N
    (default ``0.9 * crush_limit_n``); ``lift_accel_m_s2`` peak acceleration of every move, m/s^2;
    ``lift_height_m`` lift, m; ``transfer_m`` horizontal transfer, m (0: none); ``max_speed_m_s`` speed limit, m/s;
    ``part_size_m`` side of the square part, m; ``finger_mass_kg`` mass of each finger, kg (default half the part,
    part / finger ratio at most 20); ``drop_slip_m`` slip that counts as a drop, m; ``rng`` numpy Generator: if
    given, the actuator force and the sensor readings get Gaussian noise of relative size ``noise_rel``;
    ``record`` keep a :class:`GripTrace`.
    """
    import pymunk  # here, not with the module: a station that reads its surrogate table runs no physics

    for name, value in (
        ("mass_kg", mass_kg),
        ("mu", mu),
        ("crush_limit_n", crush_limit_n),
        ("lift_accel_m_s2", lift_accel_m_s2),
        ("max_speed_m_s", max_speed_m_s),
        ("part_size_m", part_size_m),
        ("drop_slip_m", drop_slip_m),
    ):
        _check(name, value)
    for name, value in (("force_n", force_n), ("lift_height_m", lift_height_m), ("noise_rel", noise_rel)):
        _check(name, value, positive=False)
    if not math.isfinite(transfer_m):
        raise ValueError(f"transfer_m must be finite, got {transfer_m!r}")
    if mode not in ("passive", "slip", "shear"):
        raise ValueError(f"mode must be 'passive', 'slip' or 'shear', got {mode!r}")
    m_finger = 0.5 * mass_kg if finger_mass_kg is None else finger_mass_kg
    _check("finger_mass_kg", m_finger)
    if mass_kg / m_finger > MAX_MASS_RATIO:
        raise ValueError(f"part / finger mass ratio {mass_kg / m_finger:.1f} exceeds {MAX_MASS_RATIO:g}")
    f_max = 0.9 * crush_limit_n if max_force_n is None else max_force_n
    _check("max_force_n", f_max)

    dt = DT_S
    size = part_size_m
    finger_w = 0.3 * size
    finger_h = 0.8 * size
    space = pymunk.Space()
    space.gravity = (0.0, -GRAVITY_M_S2)
    space.iterations = 50
    space.collision_slop = COLLISION_SLOP_M

    table = pymunk.Segment(space.static_body, (-10.0, 0.0), (10.0, 0.0), 0.0)
    table.friction = 0.5
    part = pymunk.Body(mass_kg, pymunk.moment_for_box(mass_kg, (size, size)))
    part.position = (0.0, size / 2)
    part_shape = pymunk.Poly.create_box(part, (size, size), 0.0)
    part_shape.friction = 1.0
    palm = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    palm.position = (0.0, size / 2)
    space.add(table, part, part_shape, palm)
    fingers: list[tuple[float, pymunk.Body]] = []
    for side in (-1.0, 1.0):
        body = pymunk.Body(m_finger, math.inf)
        body.position = (side * (size + finger_w) / 2, size / 2)
        shape = pymunk.Poly.create_box(body, (finger_w, finger_h), 0.0)
        shape.friction = mu
        groove = pymunk.GrooveJoint(palm, body, (-4.0 * size, 0.0), (4.0 * size, 0.0), (0.0, 0.0))
        space.add(body, shape, groove)
        fingers.append((side, body))

    def contact_forces(body: pymunk.Body) -> tuple[float, float]:
        normal = 0.0
        shear = 0.0

        def visit(arb: pymunk.Arbiter) -> None:
            nonlocal normal, shear
            if part in arb.bodies:
                impulse = arb.total_impulse
                normal += abs(impulse.dot(arb.normal))
                shear += abs(impulse.cross(arb.normal))

        body.each_arbiter(visit)
        return normal / dt, shear / dt

    def noisy(x: float) -> float:
        return x if rng is None else x * (1.0 + noise_rel * float(rng.standard_normal()))

    # the phases: (name, duration, palm velocity function of local time)
    lift = MotionProfile(lift_height_m, lift_accel_m_s2, max_speed_m_s)
    move = MotionProfile(transfer_m, lift_accel_m_s2, max_speed_m_s)
    threshold = coulomb_threshold_n(mass_kg, mu, lift_accel_m_s2)

    command = min(force_n, f_max) if mode != "passive" else force_n
    peak = 0.0
    slip_max = 0.0
    slip_ref = 0.0  # slip controller reference
    rel0: float | None = None
    trace = GripTrace() if record else None
    t = 0.0
    outcome: GripOutcome = "held"
    phase = "grasp"
    # shear-mode state
    weigh_done = mode != "shear"
    w_last: tuple[float, float] | None = None
    w_next = 0.0
    f_w = 0.0
    s_w = 0.0
    springs_added = False

    def step(vx: float, vy: float, ramp: float) -> tuple[float, float, float]:
        nonlocal t, peak
        applied = noisy(command) * ramp
        for side, body in fingers:
            body.apply_force_at_world_point((-side * applied, 0.0), body.position)
        palm.velocity = (vx, vy)
        space.step(dt)
        t += dt
        (n_l, s_l), (n_r, s_r) = (contact_forces(b) for _, b in fingers)
        peak = max(peak, n_l, n_r)
        return n_l, n_r, s_l + s_r

    def rel_y() -> float:
        return part.position.y - 0.5 * (fingers[0][1].position.y + fingers[1][1].position.y)

    def rel_slip() -> float:
        return rel_y() - (rel0 if rel0 is not None else 0.0)

    schedule: list[tuple[str, float]] = [("grasp", RAMP_S + SETTLE_S)]
    if mode == "shear":
        schedule.append(("weigh", math.inf))
    schedule += [("lift", lift.duration_s), ("transfer", move.duration_s), ("lower", math.nan), ("release", SETTLE_S)]

    finished = False
    end_phase = "grasp"
    for phase, length in schedule:
        if finished:
            break
        end_phase = phase
        t0 = t
        if phase == "lower":
            lower = MotionProfile(-max(0.0, part.position.y - size / 2 - PLACE_GAP_M), lift_accel_m_s2, max_speed_m_s)
            length = lower.duration_s
        if phase == "lift":
            rel0 = rel_y() if rel0 is None else rel0
            slip_ref = 0.0
        n_steps = round(length / dt) if math.isfinite(length) else 10**7
        for k in range(n_steps):
            tau = (k + 0.5) * dt
            vx = vy = 0.0
            ramp = 1.0
            if phase == "grasp":
                ramp = min(1.0, (k + 1) * dt / RAMP_S)
            elif phase == "weigh":
                vy = WEIGH_SPEED_M_S
            elif phase == "lift":
                vy = lift.velocity_m_s(tau)
            elif phase == "transfer":
                vx = move.velocity_m_s(tau)
            elif phase == "lower":
                vy = lower.velocity_m_s(tau)
            elif phase == "release":
                ramp = 0.0
            n_l, n_r, shear = step(vx, vy, ramp)
            if trace is not None:
                trace.time_s.append(t)
                trace.phase.append(phase)
                trace.command_n.append(command * ramp)
                trace.normal_left_n.append(n_l)
                trace.normal_right_n.append(n_r)
                trace.shear_n.append(shear)
                trace.slip_m.append(rel_slip() if rel0 is not None else 0.0)
            if phase == "release":
                continue
            if peak > crush_limit_n:
                outcome, finished = "crushed", True
                break
            if phase == "grasp" and not springs_added and k == n_steps - 1:
                stiffness = 2000.0 * (mass_kg + 2 * m_finger)
                damping = math.sqrt(2.0 * stiffness * (mass_kg + 2 * m_finger))
                for side, body in fingers:
                    anchor = (side * 4.0 * size, 0.0)
                    rest = abs(palm.local_to_world(anchor).x - body.position.x)
                    space.add(pymunk.DampedSpring(palm, body, anchor, (0.0, 0.0), rest, stiffness, damping))
                springs_added = True
            if rel0 is not None:
                slip = rel_slip()
                slip_max = max(slip_max, abs(slip))
                in_contact = n_l > 0.0 or n_r > 0.0
                if abs(slip) > drop_slip_m or (not in_contact and phase in ("lift", "transfer")):
                    outcome, finished = "dropped", True
                    break
            if mode == "slip" and phase != "grasp":
                sensed = noisy(rel_slip()) if rng is not None else rel_slip()
                if abs(sensed - slip_ref) > SLIP_SENSOR_M:
                    command = min(f_max, command * (1.0 + SLIP_STEP))
                    slip_ref = sensed
            if mode == "shear" and phase == "weigh":
                if t - t0 >= w_next:
                    s_now = noisy(shear)
                    if w_last is not None:
                        f_prev, s_prev = w_last
                        d_f = (command - f_prev) / max(f_prev, 1e-12)
                        d_s = (s_now - s_prev) / max(s_prev, 1e-12)
                        if d_f > 0.0 and d_s < SHEAR_ELASTICITY * d_f:
                            f_w, s_w = command, s_now
                            weigh_done = True
                    if not weigh_done:
                        if command >= f_max:
                            f_w, s_w = command, s_now
                            weigh_done = True
                        else:
                            w_last = (command, s_now)
                            command = min(f_max, command * (1.0 + SHEAR_STEP))
                            w_next += SHEAR_DWELL_S
                if weigh_done:
                    break
            if mode == "shear" and phase in ("lift", "transfer", "lower") and s_w > 0.0:
                command = min(f_max, max(command, f_w * noisy(shear) / s_w))
    return GripResult(
        outcome=outcome,
        slip_mm=slip_max * 1e3,
        final_force_n=command,
        duration_s=t,
        peak_force_n=peak,
        threshold_n=threshold,
        mode=mode,
        phase=end_phase,
        trace=trace,
    )

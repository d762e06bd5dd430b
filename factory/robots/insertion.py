"""Quasi-static peg-in-hole insertion with a remote center compliance (Whitney; Huang & Dilpare).

Planar, rigid parts, small angles, as in the seed's program. Lengths are in mm, forces in N, moments in N mm,
angles in rad, lateral stiffness ``Kx`` in N/mm and rotational stiffness ``K_theta`` in N mm/rad.

The model. The hole axis is the z axis; ``depth`` z is the depth of the peg tip below the bore entry (the bottom
edge of the chamfer), positive into the hole; x is lateral. The peg (radius r) hangs from an RCC whose compliance
center C lies on the peg axis a distance ``Lg`` above the tip (negative: beyond the tip). The wrist moves straight
down (infinitely stiff in z); laterally and in rotation C is held by springs ``Kx`` and ``K_theta`` whose rest state
puts the tip at ``lateral_error_mm`` (eps0) from the hole axis with tilt ``tilt_rad`` (theta0, positive when the peg
top leans towards +x). At every depth step the peg sits where the springs balance the contact forces. The possible
contacts are a tip corner on a chamfer face, a tip corner on a bore wall and a bore entry edge on a peg side; each
slides (Coulomb friction ``mu`` opposing the insertion). The active set is the one whose contact forces are all
>= 0 and whose other gaps are all >= 0 (a small linear complementarity problem solved by enumeration). Because the
equilibrium depends only on the depth, the stages come out as in the seed: approach, chamfer crossing (and its snap
point), one-point contact, two-point contact, and one-point contact again.

Stage boundaries. With one-point contact at the entry edge (theta > 0) the tilt is Whitney's::

    theta1(L) = [Kx (Lg - mu r - L)(Lg theta0 + eps0') + K_theta theta0] / [Kx (Lg - mu r - L)(Lg - L) + K_theta]

(``eps0' = eps0 - (R - r)``) and two-point contact needs ``theta2 = c D / L`` (``c D = D - d``). ``theta1 = theta2``
is the seed's quadratic ``a L^2 - b L + t = 0`` (:func:`two_point_region`) whose roots ``Li``, ``Lf`` bound the
two-point region; the simulated transitions fall on them to within one depth step.

Failure. **wedge**: two-point contact begins at a depth ``l < mu D`` (the line between the two contact points lies
inside both friction cones; for small angles this is the classic ``theta > c / mu``); **jam**: in two-point contact
the forces the support applies to the peg, with the robot's thrust limit ``max_push_n`` as insertion force, fall
outside Whitney's jamming diagram (:func:`slides`), i.e. the insertion would need more than ``max_push_n``;
**miss**: the tip lands outside the chamfer (``eps0 > w + (R - r)``). Otherwise **success**.

The seed's case 1 (eps0 = 1.4 mm, theta0 = 0.00519 rad, two-point contact from 7.11 to 24.8 mm): the paper does not
print ``Lg`` or ``mu`` for it. With ``mu = 0.1`` and ``Lg = 5 mm`` (at the peg tip, as the paper recommends) the
quadratic and the simulation give two-point contact from 7.04 to 24.69 mm (-1.0 %, -0.5 %). No physical (``mu >= 0``)
pair reproduces both numbers exactly: the exact fit needs ``mu < 0``; the best fit over ``Lg`` at ``mu = 0.1`` is
7.06 / 24.61 mm. The remaining ~1 % is within what the paper's rounding (c = 0.0026, D - d = 0.033 mm) and its
small-error formulas allow. :data:`SEED_CASE` holds these parameters.

>>> res = insert(**SEED_CASE.kwargs())
>>> res.outcome, [name for name, _, _ in res.stages]
('success', ['approach', 'chamfer', 'one_point', 'two_point', 'one_point'])
>>> li, lf = two_point_region(SEED_CASE.peg, SEED_CASE.hole, SEED_CASE.rcc, 1.4, 0.00519, 0.1)
>>> round(li, 2), round(lf, 2)
(7.04, 24.69)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "RCC",
    "SEED_CASE",
    "SEED_CASES",
    "Hole",
    "InsertionOutcome",
    "InsertionResult",
    "Peg",
    "SeedCase",
    "compliance_ratio",
    "insert",
    "jamming_diagram",
    "max_entry_angle_rad",
    "optimum_lg_mm",
    "slides",
    "two_point_region",
    "wedging_possible",
]

InsertionOutcome = Literal["success", "jam", "wedge", "miss"]


@dataclass(frozen=True)
class Peg:
    """Cylindrical peg: diameter ``diameter_mm``, mm."""

    diameter_mm: float = 12.672


@dataclass(frozen=True)
class Hole:
    """Chamfered hole: bore diameter ``diameter_mm`` (mm), chamfer width ``chamfer_width_mm`` (mm, lateral) and
    chamfer angle ``chamfer_angle_rad`` (rad, between the chamfer face and the hole's top face; 45 degrees: the
    chamfer is as deep as it is wide)."""

    diameter_mm: float = 12.705
    chamfer_width_mm: float = 2.0
    chamfer_angle_rad: float = math.pi / 4


@dataclass(frozen=True)
class RCC:
    """Remote center compliance: lateral stiffness ``kx_n_per_mm`` (N/mm), rotational stiffness
    ``ktheta_nmm_per_rad`` (N mm/rad), distance ``lg_mm`` from the peg tip up to the compliance center (mm; negative
    when the center lies beyond the tip). Defaults: Draper Lab 4B."""

    kx_n_per_mm: float = 7.0
    ktheta_nmm_per_rad: float = 53_000.0
    lg_mm: float = 5.0


@dataclass(frozen=True)
class SeedCase:
    """A built-in insertion case: parts, RCC, initial errors (mm, rad), friction and insertion depth (mm)."""

    peg: Peg
    hole: Hole
    rcc: RCC
    lateral_error_mm: float
    tilt_rad: float
    mu: float
    depth_mm: float

    def kwargs(self) -> dict[str, Any]:
        """Keyword arguments for :func:`insert`."""
        return {
            "peg": self.peg,
            "hole": self.hole,
            "rcc": self.rcc,
            "lateral_error_mm": self.lateral_error_mm,
            "tilt_rad": self.tilt_rad,
            "mu": self.mu,
            "depth_mm": self.depth_mm,
        }


SEED_CASES: dict[int, SeedCase] = {
    1: SeedCase(Peg(), Hole(), RCC(), 1.4, 0.00519, 0.1, 30.0),
    2: SeedCase(Peg(), Hole(), RCC(), 0.7, 0.0, 0.1, 30.0),
    3: SeedCase(Peg(), Hole(), RCC(), 0.0, 0.01745, 0.1, 30.0),
    4: SeedCase(Peg(), Hole(), RCC(), 0.0, 0.00519, 0.1, 30.0),
}
"""The seed's four cases (Huang & Dilpare, chapter 4) with ``mu = 0.1`` and ``Lg = 5 mm`` (not given in the paper)."""

SEED_CASE = SEED_CASES[1]
"""The seed's case 1: D = 12.705 mm, d = 12.672 mm, chamfer 2 mm at 45 degrees, Draper 4B RCC (Kx = 7 N/mm,
K_theta = 53,000 N mm/rad), eps0 = 1.4 mm, theta0 = 0.00519 rad; ``mu = 0.1``, ``Lg = 5 mm`` chosen (see module)."""


@dataclass(frozen=True)
class InsertionResult:
    """Result of :func:`insert`.

    ``outcome``: ``"success"``, ``"jam"``, ``"wedge"`` or ``"miss"``; ``stages``: list of
    ``(name, start_depth_mm, end_depth_mm)`` with names ``approach``, ``chamfer``, ``one_point``, ``two_point``,
    ``free``; ``peak_force_n``: peak insertion force (N); ``peak_lateral_force_n``: peak lateral contact force (N);
    ``peak_moment_nmm``: peak contact moment about the peg tip (N mm); ``final_depth_mm``: depth reached (mm);
    ``two_point_mm``: simulated ``(start, end)`` of the first two-point contact (end ``nan`` if it did not end), or
    ``None``; ``snap_depth_mm``: depth of the snap point (end of chamfer crossing) or ``None``; ``depth_mm``,
    ``fx_n``, ``fz_n``, ``moment_nmm``, ``theta_rad``, ``tip_x_mm``: per-step traces (in the caller's sign
    convention for x and theta).
    """

    outcome: InsertionOutcome
    stages: list[tuple[str, float, float]]
    peak_force_n: float
    peak_lateral_force_n: float
    peak_moment_nmm: float
    final_depth_mm: float
    two_point_mm: tuple[float, float] | None
    snap_depth_mm: float | None
    depth_mm: NDArray[np.float64] = field(repr=False)
    fx_n: NDArray[np.float64] = field(repr=False)
    fz_n: NDArray[np.float64] = field(repr=False)
    moment_nmm: NDArray[np.float64] = field(repr=False)
    theta_rad: NDArray[np.float64] = field(repr=False)
    tip_x_mm: NDArray[np.float64] = field(repr=False)


def two_point_region(
    peg: Peg, hole: Hole, rcc: RCC, lateral_error_mm: float, tilt_rad: float, mu: float
) -> tuple[float, float] | None:
    """Whitney's quadratic ``a L^2 - b L + t = 0`` for the two-point contact region (depths in mm).

    ``a = Kx (Lg theta0 + eps0 + R - r)``, ``b = a (Lg - mu r) + Kx Lg c D + K_theta theta0``,
    ``t = c D (Kx Lg^2 + K_theta - Kx Lg mu r)``; returns ``(Li, Lf)`` or ``None`` when the roots are complex (no
    two-point contact). Valid for theta1 > 0 (the seed's condition); ``eps0`` and ``theta0`` of the same sign.
    """
    r = peg.diameter_mm / 2
    big_r = hole.diameter_mm / 2
    cd = hole.diameter_mm - peg.diameter_mm
    kx, kt, lg = rcc.kx_n_per_mm, rcc.ktheta_nmm_per_rad, rcc.lg_mm
    if lateral_error_mm < 0 or (lateral_error_mm == 0 and tilt_rad < 0):
        lateral_error_mm, tilt_rad = -lateral_error_mm, -tilt_rad
    a = kx * (lg * tilt_rad + lateral_error_mm + big_r - r)
    b = a * (lg - mu * r) + kx * lg * cd + kt * tilt_rad
    t = cd * (kx * lg * lg + kt - kx * lg * mu * r)
    disc = b * b - 4 * a * t
    if a <= 0 or disc < 0:
        return None
    return (b - math.sqrt(disc)) / (2 * a), (b + math.sqrt(disc)) / (2 * a)


def max_entry_angle_rad(peg: Peg, hole: Hole) -> float:
    """Largest tilt at which the peg fits the bore at all, rad: ``asin(sqrt(D^2 - d^2) / D)`` ~ ``sqrt(2 c)``."""
    d, big_d = peg.diameter_mm, hole.diameter_mm
    return math.asin(math.sqrt(big_d * big_d - d * d) / big_d)


def optimum_lg_mm(lateral_error_mm: float, tilt_rad: float) -> float:
    """Seed's optimum compliance-center distance (eq. 6.3.12), mm: ``|Lg| ~ eps0 / theta0``, placed forward of
    (beyond) the tip, so negative in this module's convention when ``eps0`` and ``theta0`` have the same sign."""
    if tilt_rad == 0:
        raise ValueError("optimum Lg needs a non-zero tilt")
    return -lateral_error_mm / tilt_rad


def compliance_ratio(rcc: RCC, hole: Hole) -> float:
    """``beta = K_theta / (Kx D^2)`` (dimensionless); the seed asks for ``beta > 10`` so that forces and moments are
    insensitive to ``Lg``.

    >>> round(compliance_ratio(RCC(), Hole()), 2)
    46.91
    """
    return rcc.ktheta_nmm_per_rad / (rcc.kx_n_per_mm * hole.diameter_mm**2)


def wedging_possible(peg: Peg, hole: Hole, tilt_rad: float, mu: float) -> bool:
    """Classic small-angle condition: two-point contact at tilt theta happens at depth ``c D / theta``; it wedges if
    that is below ``mu D``, i.e. ``|theta| > c / mu`` (``c = (D - d) / D``)."""
    c = (hole.diameter_mm - peg.diameter_mm) / hole.diameter_mm
    return mu > 0 and abs(tilt_rad) > c / mu


def jamming_diagram(lam: float, mu: float) -> NDArray[np.float64]:
    """Vertices of Whitney's jamming parallelogram in the plane ``(Fx / Fz, M / (r Fz))`` for the forces applied to
    the peg at its tip, at dimensionless depth ``lam = l / (2 r mu)``: ``(1/mu, 1)``, ``(1/mu, 1 + 2 lam)``,
    ``(-1/mu, -1)``, ``(-1/mu, -1 - 2 lam)``. The two-point sliding lines are ``M / (r Fz) = +-lam + (Fx / Fz)
    mu (lam + 1)``; the one-point lines ``Fx / Fz = +-1 / mu``."""
    return np.array([[1 / mu, 1.0], [1 / mu, 1 + 2 * lam], [-1 / mu, -1.0], [-1 / mu, -1 - 2 * lam]])


def slides(fx_over_fz: float, m_over_rfz: float, lam: float, mu: float) -> bool:
    """True if the applied force ratios lie inside the jamming parallelogram (the peg slides in), False if it jams.

    >>> slides(0.0, 0.0, 2.0, 0.2), slides(0.0, 5.0, 2.0, 0.2)
    (True, False)
    """
    k = mu * (lam + 1)
    return abs(fx_over_fz) <= 1 / mu and -lam + k * fx_over_fz <= m_over_rfz <= lam + k * fx_over_fz


# contact kinds: (name, side, kind) with side +1 (the +x wall) or -1
_CONTACTS: tuple[tuple[str, float], ...] = (
    ("chamfer", 1.0),
    ("chamfer", -1.0),
    ("wall", 1.0),
    ("wall", -1.0),
    ("edge", 1.0),
    ("edge", -1.0),
)
_SETS: list[tuple[int, ...]] = (
    [()]
    + [(i,) for i in range(6)]
    + [(i, j) for i in range(6) for j in range(i + 1, 6) if _CONTACTS[i][1] != _CONTACTS[j][1]]
)


def insert(
    peg: Peg | None = None,
    hole: Hole | None = None,
    rcc: RCC | None = None,
    lateral_error_mm: float = 0.0,
    tilt_rad: float = 0.0,
    mu: float = 0.1,
    depth_mm: float = 30.0,
    *,
    step_mm: float = 0.01,
    max_push_n: float = 100.0,
) -> InsertionResult:
    """Insert the peg quasi-statically from 1 mm above the chamfer to ``depth_mm`` (mm) below the bore entry.

    ``lateral_error_mm`` eps0 (mm) and ``tilt_rad`` theta0 (rad) are the rest errors of the peg tip; ``mu`` the
    friction coefficient; ``step_mm`` the depth step (mm); ``max_push_n`` the robot's thrust limit (N) for the jamming
    check. Returns an :class:`InsertionResult` (see the module docstring for the model and the outcomes).
    """
    peg = peg or Peg()
    hole = hole or Hole()
    rcc = rcc or RCC()
    for name, value in (("depth_mm", depth_mm), ("step_mm", step_mm), ("max_push_n", max_push_n)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    if not (math.isfinite(mu) and mu >= 0):
        raise ValueError(f"mu must be finite and >= 0, got {mu!r}")
    if peg.diameter_mm >= hole.diameter_mm:
        raise ValueError("the peg must be narrower than the hole")
    # mirror so that eps0 >= 0
    sign = -1.0 if (lateral_error_mm < 0 or (lateral_error_mm == 0 and tilt_rad < 0)) else 1.0
    eps0, th0 = sign * lateral_error_mm, sign * tilt_rad
    r = peg.diameter_mm / 2
    big_r = hole.diameter_mm / 2
    w = hole.chamfer_width_mm
    alpha = hole.chamfer_angle_rad
    h = w * math.tan(alpha)
    kx, kt, lg = rcc.kx_n_per_mm, rcc.ktheta_nmm_per_rad, rcc.lg_mm
    u0 = eps0 + lg * th0
    cap_a = math.cos(alpha) + mu * math.sin(alpha)
    cap_b = math.sin(alpha) - mu * math.cos(alpha)

    def contact(i: int, z: float) -> tuple[float, float, float, float, float, float, float] | None:
        """(g0, gx, gt, fx, fz, tau_c, tau_tip): gap = g0 + gx x + gt theta; unit force; moments about C and tip."""
        kind, s = _CONTACTS[i]
        if kind == "chamfer":
            if not -h <= z <= 0:
                return None
            g0, gx, gt = big_r + (-z) / math.tan(alpha) - r, -s, 0.0
            fx, fz = -s * cap_b, -cap_a
            px, pz = s * r, 0.0
        elif kind == "wall":
            if z <= 0:
                return None
            g0, gx, gt = big_r - r, -s, 0.0
            fx, fz = -s, -mu
            px, pz = s * r, 0.0
        else:
            if z <= 0:
                return None
            g0, gx, gt = big_r - r, -s, -s * z
            fx, fz = -s, -mu
            px, pz = s * r, -z
        # moment (theta-positive) of the unit force about the tip and about C (C is lg above the tip: pz_c = pz + lg)
        tau_tip = px * fz - pz * fx
        tau_c = px * fz - (pz + lg) * fx
        return g0, gx, gt, fx, fz, tau_c, tau_tip

    def solve(active: tuple[int, ...], z: float) -> tuple[float, float, list[float]] | None:
        rows = [contact(i, z) for i in active]
        if any(c is None for c in rows):
            return None
        n = 2 + len(active)
        mat = np.zeros((n, n))
        rhs = np.zeros(n)
        # lateral: Kx (u0 - x - lg theta) + sum f fx = 0 ; moment: kt (th0 - theta) + sum f tau_c = 0
        mat[0, 0], mat[0, 1], rhs[0] = kx, kx * lg, kx * u0
        mat[1, 1], rhs[1] = kt, kt * th0
        for k, c in enumerate(rows):
            assert c is not None
            g0, gx, gt, fx, _fz, tau_c, _ = c
            mat[0, 2 + k] = -fx
            mat[1, 2 + k] = -tau_c
            mat[2 + k, 0], mat[2 + k, 1], rhs[2 + k] = gx, gt, -g0
        try:
            sol = np.linalg.solve(mat, rhs)
        except np.linalg.LinAlgError:
            return None
        return float(sol[0]), float(sol[1]), [float(v) for v in sol[2:]]

    def valid(active: tuple[int, ...], z: float, x: float, th: float, forces: list[float]) -> bool:
        if any(f < -1e-9 for f in forces):
            return False
        for i in range(6):
            if i in active:
                continue
            c = contact(i, z)
            if c is not None and c[0] + c[1] * x + c[2] * th < -1e-9:
                return False
        return True

    z_start = -h - 1.0
    n_steps = math.ceil((depth_mm - z_start) / step_mm)
    depths = z_start + step_mm * np.arange(n_steps + 1)
    depths[-1] = depth_mm
    out_fx, out_fz, out_m, out_th, out_x = [], [], [], [], []
    stages: list[tuple[str, float, float]] = []
    outcome: InsertionOutcome = "success"
    prev: tuple[int, ...] = ()
    two_point: list[float] | None = None
    snap: float | None = None
    entered = False
    z = z_start
    done_depths: list[float] = []
    for z in depths:
        z = float(z)
        if not entered and z >= -h:
            entered = True
            if eps0 > w + (big_r - r) + 1e-12:
                outcome = "miss"
                done_depths.append(z)
                out_fx.append(0.0)
                out_fz.append(0.0)
                out_m.append(0.0)
                out_th.append(tilt_rad)
                out_x.append(lateral_error_mm)
                stages.append(("approach", z_start, z))
                break
        chosen: tuple[tuple[int, ...], float, float, list[float]] | None = None
        for active in [prev, *(s for s in _SETS if s != prev)]:
            res = solve(active, z)
            if res is not None and valid(active, z, *res):
                chosen = (active, *res)
                break
        if chosen is None:  # no consistent set: keep the last one (should not happen in the small-angle model)
            res = solve(prev, z)
            chosen = (prev, *res) if res is not None else ((), eps0, th0, [])
        active, x, th, forces = chosen
        rows = [contact(i, z) for i in active]
        fx = sum(f * c[3] for f, c in zip(forces, rows, strict=True) if c is not None)
        fz = -sum(f * c[4] for f, c in zip(forces, rows, strict=True) if c is not None)
        m_tip = sum(f * c[6] for f, c in zip(forces, rows, strict=True) if c is not None)
        kinds = {_CONTACTS[i][0] for i in active}
        if not active:
            name = "approach" if (z <= 0 and not stages) or (stages and stages[-1][0] == "approach") else "free"
        elif "chamfer" in kinds:
            name = "chamfer"
        elif len(active) == 2:
            name = "two_point"
        else:
            name = "one_point"
        if stages and stages[-1][0] == "chamfer" and name != "chamfer" and snap is None:
            snap = z
        if name == "two_point" and (not stages or stages[-1][0] != "two_point"):
            if two_point is None:
                two_point = [z, math.nan]
            ell = z  # vertical distance between the entry edge and the tip corner
            if ell < mu * hole.diameter_mm:
                outcome = "wedge"
        if name != "two_point" and two_point is not None and math.isnan(two_point[1]) and stages[-1][0] == "two_point":
            two_point[1] = z
        if stages and stages[-1][0] == name:
            stages[-1] = (name, stages[-1][1], z)
        else:
            if stages:
                stages[-1] = (stages[-1][0], stages[-1][1], z)
            stages.append((name, z if stages else z_start, z))
        done_depths.append(z)
        out_fx.append(sign * fx)
        out_fz.append(fz)
        out_m.append(sign * m_tip)
        out_th.append(sign * th)
        out_x.append(sign * x)
        prev = active
        if outcome == "wedge":
            break
        if name == "two_point" and mu > 0:
            # forces applied by the support at the tip, with the thrust limit as insertion force
            lam = z / (2 * r * mu)
            if not slides(-fx / max_push_n, -m_tip / (r * max_push_n), lam, mu):
                outcome = "jam"
                break
    fz_arr = np.asarray(out_fz)
    return InsertionResult(
        outcome=outcome,
        stages=stages,
        peak_force_n=float(fz_arr.max(initial=0.0)),
        peak_lateral_force_n=float(np.abs(out_fx).max(initial=0.0)),
        peak_moment_nmm=float(np.abs(out_m).max(initial=0.0)),
        final_depth_mm=float(done_depths[-1]) if done_depths else z_start,
        two_point_mm=(two_point[0], two_point[1]) if two_point is not None else None,
        snap_depth_mm=snap,
        depth_mm=np.asarray(done_depths),
        fx_n=np.asarray(out_fx),
        fz_n=fz_arr,
        moment_nmm=np.asarray(out_m),
        theta_rad=np.asarray(out_th),
        tip_x_mm=np.asarray(out_x),
    )

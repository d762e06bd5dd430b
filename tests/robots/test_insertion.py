"""Peg-in-hole with an RCC: stage transitions against Whitney's quadratic, the seed's case 1, wedging and jamming."""

from __future__ import annotations

import math

import pytest

from factory.robots import insertion as ins

STEP = 0.01  # mm, the default depth step: transitions are resolved to one step


def test_seed_parameters() -> None:
    c = ins.SEED_CASE
    assert (c.hole.diameter_mm, c.peg.diameter_mm) == (12.705, 12.672)
    clearance_ratio = (c.hole.diameter_mm - c.peg.diameter_mm) / c.peg.diameter_mm
    assert clearance_ratio == pytest.approx(0.0026, abs=5e-5)
    assert (c.hole.chamfer_width_mm, math.degrees(c.hole.chamfer_angle_rad)) == (2.0, pytest.approx(45.0))
    assert (c.rcc.kx_n_per_mm, c.rcc.ktheta_nmm_per_rad) == (7.0, 53_000.0)
    # K_theta / Kx should exceed 10 D^2
    assert ins.compliance_ratio(c.rcc, c.hole) > 10


def test_seed_case_1_two_point_region() -> None:
    """Seed: two-point contact from 7.11 to 24.8 mm. We get 7.04 / 24.69 (mu = 0.1, Lg = 5 mm, not given in the
    paper); asserted within 1.5 % (see the module docstring for the gap)."""
    res = ins.insert(**ins.SEED_CASE.kwargs())
    assert res.outcome == "success"
    assert [s[0] for s in res.stages] == ["approach", "chamfer", "one_point", "two_point", "one_point"]
    assert res.two_point_mm is not None
    start, end = res.two_point_mm
    assert start == pytest.approx(7.11, rel=0.015)
    assert end == pytest.approx(24.8, rel=0.015)
    assert res.snap_depth_mm == pytest.approx(0.0, abs=2 * STEP)


@pytest.mark.parametrize(
    ("eps0", "theta0", "lg", "mu"),
    [(1.4, 0.00519, 5.0, 0.1), (1.0, 0.004, 10.0, 0.2), (0.5, 0.006, 3.0, 0.05), (-1.4, -0.00519, 5.0, 0.1)],
)
def test_two_point_boundaries_match_quadratic(eps0: float, theta0: float, lg: float, mu: float) -> None:
    c = ins.SEED_CASE
    rcc = ins.RCC(lg_mm=lg)
    roots = ins.two_point_region(c.peg, c.hole, rcc, eps0, theta0, mu)
    assert roots is not None
    li, lf = roots
    res = ins.insert(c.peg, c.hole, rcc, eps0, theta0, mu, depth_mm=min(lf + 5.0, 60.0))
    assert res.two_point_mm is not None
    start, end = res.two_point_mm
    assert abs(start - li) <= 1.5 * STEP
    if lf + 5.0 <= 60.0:
        assert abs(end - lf) <= 1.5 * STEP


def test_no_two_point_when_quadratic_has_no_real_roots() -> None:
    c = ins.SEED_CASES[2]
    assert ins.two_point_region(c.peg, c.hole, c.rcc, c.lateral_error_mm, c.tilt_rad, c.mu) is None
    res = ins.insert(**c.kwargs())
    assert res.outcome == "success" and res.two_point_mm is None


def test_aligned_peg_inserts_without_contact() -> None:
    res = ins.insert(lateral_error_mm=0.0, tilt_rad=0.0, mu=0.5)
    assert res.outcome == "success"
    assert [s[0] for s in res.stages] == ["approach"]
    assert res.peak_force_n == 0.0 and res.peak_moment_nmm == 0.0 and res.peak_lateral_force_n == 0.0


def test_wedging_threshold_in_stage_transitions() -> None:
    """Wedge iff two-point contact begins at a depth below mu D; the critical tilt is close to the classic c / mu."""
    peg, hole, mu = ins.Peg(), ins.Hole(), 0.5
    for theta0 in (0.003, 0.005, 0.006, 0.01, 0.02):
        res = ins.insert(peg, hole, ins.RCC(), 0.0, theta0, mu, depth_mm=15.0)
        assert res.two_point_mm is not None
        assert (res.outcome == "wedge") == (res.two_point_mm[0] < mu * hole.diameter_mm)
    lo, hi = 0.003, 0.02
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if ins.insert(peg, hole, ins.RCC(), 0.0, mid, mu, depth_mm=10.0, step_mm=0.02).outcome == "wedge":
            hi = mid
        else:
            lo = mid
    c = (hole.diameter_mm - peg.diameter_mm) / hole.diameter_mm
    assert hi == pytest.approx(c / mu, rel=0.05)
    assert ins.wedging_possible(peg, hole, 1.1 * c / mu, mu) and not ins.wedging_possible(peg, hole, 0.9 * c / mu, mu)


def test_large_tilt_high_friction_wedges_or_jams() -> None:
    res = ins.insert(tilt_rad=0.02, mu=0.6)
    assert res.outcome in ("wedge", "jam")
    # just outside the wedging range, a weak robot jams in two-point contact (outside the jamming diagram)
    res = ins.insert(tilt_rad=0.005, mu=0.5, max_push_n=5.0)
    assert res.outcome == "jam" and res.stages[-1][0] == "two_point"
    assert ins.insert(tilt_rad=0.005, mu=0.5, max_push_n=100.0).outcome == "success"
    # low friction lets the same tilt in
    assert ins.insert(tilt_rad=0.02, mu=0.05).outcome == "success"


def test_jamming_diagram_matches_two_point_statics() -> None:
    """In sliding two-point contact the applied forces lie on the parallelogram's two-point line."""
    res = ins.insert(tilt_rad=0.005, mu=0.5, depth_mm=20.0)
    r = ins.Peg().diameter_mm / 2
    k = len(res.depth_mm) - 1
    z, fz = res.depth_mm[k], res.fz_n[k]
    lam = z / (2 * r * 0.5)
    fx_a, m_a = -res.fx_n[k] / fz, -res.moment_nmm[k] / (r * fz)
    assert m_a == pytest.approx(lam + fx_a * 0.5 * (lam + 1), rel=1e-6)
    assert ins.slides(fx_a / 1.01, m_a / 1.01, lam, 0.5) and not ins.slides(fx_a / 0.99, m_a / 0.99, lam, 0.5)


def test_miss_outside_chamfer() -> None:
    assert ins.insert(lateral_error_mm=2.5).outcome == "miss"
    assert ins.insert(lateral_error_mm=2.0).outcome == "success"


def test_helpers() -> None:
    peg, hole = ins.Peg(), ins.Hole()
    c = (hole.diameter_mm - peg.diameter_mm) / hole.diameter_mm
    assert ins.max_entry_angle_rad(peg, hole) == pytest.approx(math.sqrt(2 * c), rel=0.01)
    assert ins.optimum_lg_mm(1.4, 0.00519) == pytest.approx(-1.4 / 0.00519)
    with pytest.raises(ValueError):
        ins.insert(depth_mm=-1.0)

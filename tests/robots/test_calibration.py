"""Circle Point Analysis and revised Newton-Raphson compensation on simulated robots."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from factory.robots.calibration import (
    Line,
    MeasurementPlan,
    PointTracker,
    accuracy,
    calibrate,
    classify_pair,
    compensate,
    fit_circle,
    identify,
    load_measurements_csv,
    save_measurements_csv,
    simulate_measurements,
)
from factory.robots.kinematics import SerialRobot, SingularConfigurationError, rot_x, rot_z, transl
from factory.robots.models import puma560, t3_776


def _held_out(robot: SerialRobot, rng: np.random.Generator, k: int = 40) -> np.ndarray:
    return rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (k, robot.n))


def _well_conditioned(robot: SerialRobot, rng: np.random.Generator, k: int) -> list[np.ndarray]:
    out = []
    while len(out) < k:
        q = rng.uniform(0.8 * robot.qlim[:, 0], 0.8 * robot.qlim[:, 1])
        if np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1] > 0.05:
            out.append(q)
    return out


@pytest.mark.parametrize("seed", [1, 2])
def test_noise_free_cpa_reproduces_the_as_built_puma(seed: int) -> None:
    rng = np.random.default_rng(seed)
    nominal = puma560()
    true = nominal.perturbed(rng).replace(base=transl(1.5, -0.4, 0.2) @ rot_z(0.7) @ rot_x(0.01))
    ident = calibrate(true, nominal=nominal, noise_sigma_m=0.0, rng=rng)
    qs = _held_out(nominal, rng)
    assert np.abs(ident.fk(qs)[:, :3, 3] - true.fk(qs)[:, :3, 3]).max() < 1e-9
    assert np.abs(ident.fk(qs)[:, :3, :3] - true.fk(qs)[:, :3, :3]).max() < 1e-9
    # the nominal model is far off (mm), so the test could fail
    assert np.abs(nominal.fk(qs)[:, :3, 3] - true.fk(qs)[:, :3, 3]).max() > 1e-3
    # joint 2-3 stay a 5-parameter Hayati link with the nominal offset d2 = 0
    assert ident.robot.links[1].d == 0.0 and ident.robot.links[1].beta != 0.0


def test_noise_free_cpa_on_the_t3_776_with_partial_arcs() -> None:
    rng = np.random.default_rng(9)
    nominal = t3_776()
    true = nominal.perturbed(rng)
    q_ref = np.radians([0.0, -20.0, 30.0, 10.0, 40.0, 0.0])
    plan = MeasurementPlan(q_ref=q_ref, points_per_joint=20)
    arcs = plan.arcs(nominal)
    assert all(np.ptp(a) >= math.radians(120) - 1e-9 for a in arcs)  # at least +-60 deg
    assert all(np.ptp(a) < 2 * math.pi - 0.5 for a in arcs)  # limits of +-135 deg give partial arcs
    ms = simulate_measurements(true, nominal, plan, PointTracker(0.0))
    ident = identify(ms, nominal)
    qs = _held_out(nominal, rng)
    assert np.abs(ident.fk(qs) - true.fk(qs)).max() < 1e-9


def test_circle_axis_errors_follow_two_sigma_over_r_sqrt_n() -> None:
    radius, sigma = 0.3, 1e-4
    rms = {}
    for n_pts in (16, 64):
        ang_err, pos_err = [], []
        for seed in range(300):
            rng = np.random.default_rng(seed)
            t = np.arange(n_pts) * 2 * math.pi / n_pts + rng.uniform(0, 1)
            pts = np.c_[radius * np.cos(t), radius * np.sin(t), np.zeros(n_pts)] + rng.normal(0, sigma, (n_pts, 3))
            fit = fit_circle(pts, readings=t)
            ang_err.append(math.acos(min(1.0, fit.normal[2])))
            pos_err.append(np.linalg.norm(fit.center[:2]))
        rms[n_pts] = (np.sqrt(np.mean(np.square(ang_err))), np.sqrt(np.mean(np.square(pos_err))))
        assert rms[n_pts][0] == pytest.approx(2 * sigma / (radius * math.sqrt(n_pts)), rel=0.15)
        assert rms[n_pts][1] == pytest.approx(2 * sigma / math.sqrt(n_pts), rel=0.15)
    assert rms[16][0] / rms[64][0] == pytest.approx(2.0, rel=0.2)  # 1 / sqrt(N) scaling
    # a short arc (+-30 deg) is much worse than a full circle with the same number of points
    short = []
    for seed in range(300):
        rng = np.random.default_rng(1000 + seed)
        t = np.linspace(-math.pi / 6, math.pi / 6, 16)
        pts = np.c_[radius * np.cos(t), radius * np.sin(t), np.zeros(16)] + rng.normal(0, sigma, (16, 3))
        fit = fit_circle(pts, readings=t)
        short.append(math.acos(min(1.0, fit.normal[2])))
    assert np.sqrt(np.mean(np.square(short))) > 3 * rms[16][0]


def test_mutual_moment_classifies_adjacent_axes() -> None:
    z = Line.through([0, 0, 0], [0, 0, 1])
    assert classify_pair(z, Line.through([0.5, 0, 0], [0, 0, 1])) == "parallel"
    assert classify_pair(z, Line.through([0, 0, 0.3], [1, 0, 0])) == "intersecting"
    skew = Line.through([0.2, 0, 0], [0, -1, 0])
    assert classify_pair(z, skew) == "skew"
    assert z.mutual_moment(skew) == pytest.approx(-0.2)  # MM = -a sin(alpha) < 0: a = 0.2, alpha = 90 deg
    reverse = Line.through([0.2, 0, 0], [0, 1, 0])
    assert z.mutual_moment(reverse) == pytest.approx(0.2)  # MM > 0: alpha = 270 deg (> 180)


def test_tilt_about_y_gives_huge_dh_offsets_but_hayati_recovers_it() -> None:
    beta = 2e-4
    nominal = puma560()
    links = list(nominal.links)
    links[1] = replace(links[1], beta=beta)
    true = nominal.replace(links=tuple(links), analytic_ik=None)
    dh = calibrate(true, nominal=nominal, parallel="dh")
    hayati = calibrate(true, nominal=nominal, parallel="hayati")
    a2 = nominal.links[1].a
    assert abs(dh.robot.links[1].d) == pytest.approx(a2 / math.tan(beta), rel=1e-3)  # ~2159 m
    assert abs(dh.robot.links[1].d + dh.robot.links[2].d - nominal.links[2].d) < 1e-3  # nearly cancel
    assert hayati.robot.links[1].beta == pytest.approx(beta, abs=1e-12)
    assert hayati.robot.links[1].d == 0.0
    assert hayati.robot.links[1].a == pytest.approx(a2, abs=1e-12)
    qs = _held_out(nominal, np.random.default_rng(0))
    assert np.abs(hayati.fk(qs) - true.fk(qs)).max() < 1e-12
    assert np.abs(dh.fk(qs) - true.fk(qs)).max() < 1e-8  # exact but ill-conditioned
    approx = calibrate(true, nominal=nominal, parallel="approximate")
    err = np.abs(approx.fk(qs)[:, :3, 3] - true.fk(qs)[:, :3, 3]).max()
    assert 1e-6 < err < 1e-3  # the averaged-direction remedy is an approximation


def _compensation_gain(seed: int) -> tuple[float, float, int]:
    """One simulated PUMA 560 (as-built errors ~5 mm), calibrated with 50 um theodolite noise and 24
    points per joint, then driven to 25 well-conditioned targets with and without compensation:
    (RMS position error before, after, m; the most Newton-Raphson iterations a target took)."""
    rng = np.random.default_rng(seed)
    nominal = puma560()
    true = nominal.perturbed(rng, length_sigma_m=1e-3, angle_sigma_rad=2e-3)
    ident = calibrate(true, nominal=nominal, noise_sigma_m=5e-5, rng=rng)
    before, after, iterations = [], [], []
    for q in _well_conditioned(nominal, rng, 25):
        T = nominal.fk(q)
        q_nominal = nominal.ik(T, q_ref=q)
        before.append(np.linalg.norm(true.fk(q_nominal)[:3, 3] - T[:3, 3]))
        comp = compensate(nominal=nominal, calibrated=ident, target=T, q_ref=q)
        after.append(np.linalg.norm(true.fk(comp.q)[:3, 3] - T[:3, 3]))
        iterations.append(comp.iterations)
    return float(np.sqrt(np.mean(np.square(before)))), float(np.sqrt(np.mean(np.square(after)))), max(iterations)


#: The seed's compensation paper (PUMA 560), Table 1, total RMS error initial -> compensated, mm:
#: "the accuracy is improved by approximately a factor of 40 to 1", in 4 to 6 iterations.
SEED_TABLE_1_MM = ((6.82, 0.19), (5.88, 0.16), (5.52, 0.13))

#: The spread of :func:`_compensation_gain` over 1000 robots (seeds 1000-1999): mean and standard
#: deviation of log(gain), and of the RMS error before compensation, mm.
LOG_GAIN_MEAN, LOG_GAIN_SD = 4.0235, 0.3590
BEFORE_MEAN_MM, BEFORE_SD_MM = 5.227, 1.356


def test_compensation_gain_is_within_its_sampling_spread_of_the_seeds_forty_to_one() -> None:
    """The gain (RMS error before / after compensation) of 8 simulated robots, against a band set by
    the gain's sampling spread, which holds the seed's figure.

    How the band was derived: :func:`_compensation_gain` over 1000 other robots (seeds 1000-1999,
    these sample sizes) gives log(gain) with mean 4.0235 and standard deviation 0.359 (normal: skew
    0.00, excess kurtosis -0.19, D'Agostino p = 0.44; gains 20-152, median 56), and RMS error before
    with mean 5.23 mm, standard deviation 1.36 mm. The estimator here, the mean of 8 independent
    log(gain), has standard error 0.359 / sqrt(8) = 0.127: the band is its mean +- 4 standard errors,
    gain exp(4.0235 +- 0.508) = 33.6 to 92.9 (a correct model fails it with probability 6e-5; the fixed
    seeds make the outcome deterministic). One robot's gain alone would only bound it to 13-235.

    The seed's figure, "approximately 40 to 1" (Table 1: 35.9, 36.8 and 42.5, errors of 5.5-6.8 mm
    before), is inside the band; the seed's three robots fall at the 10th to 23rd percentiles of this
    model's robots (its compensation does a little better than theirs)."""
    runs = [_compensation_gain(seed) for seed in range(8)]
    log_gain = np.log([b / a for b, a, _ in runs])
    se = LOG_GAIN_SD / math.sqrt(len(runs))
    low, high = math.exp(LOG_GAIN_MEAN - 4 * se), math.exp(LOG_GAIN_MEAN + 4 * se)
    assert (round(low, 1), round(high, 1)) == (33.6, 92.9)  # as the docstring says
    assert low < math.exp(log_gain.mean()) < high, np.exp(log_gain)
    seed_gains = [b / a for b, a in SEED_TABLE_1_MM]
    assert low < 40.0 < high and all(low < g < high for g in seed_gains)
    # the errors before compensation are the seed's size: mean within 4 standard errors of 5.23 mm
    mean_before_mm = 1e3 * float(np.mean([b for b, _, _ in runs]))
    assert abs(mean_before_mm - BEFORE_MEAN_MM) < 4 * BEFORE_SD_MM / math.sqrt(len(runs))
    assert all(5.5 < b < 7.0 for b, _ in SEED_TABLE_1_MM)
    # "4 to 6 iterations in all cases tested": the most any target of the 8 robots takes
    assert 4 <= max(it for _, _, it in runs) <= 6


def test_compensation_with_exact_model_reaches_encoder_resolution() -> None:
    rng = np.random.default_rng(12)
    nominal = puma560()
    true = nominal.perturbed(rng)
    ident = calibrate(true, nominal=nominal)
    for q in _well_conditioned(nominal, rng, 10):
        T = nominal.fk(q)
        q_c, iterations, residual = compensate(nominal=nominal, calibrated=ident, target=T, q_ref=q)
        assert iterations <= 4
        assert residual < 1e-6  # below the 1e-5 rad encoder step times the ~1 m reach
        assert np.linalg.norm(true.fk(q_c)[:3, 3] - T[:3, 3]) == pytest.approx(residual, abs=1e-12)


def test_compensation_reports_singular_configurations() -> None:
    nominal = puma560()
    ident = calibrate(nominal.perturbed(np.random.default_rng(3)), nominal=nominal)
    q = np.array([0.2, 0.5, -2.5, 0.3, 0.0, 0.1])  # wrist singularity, theta5 = 0
    with pytest.raises(SingularConfigurationError) as info:
        compensate(nominal=nominal, calibrated=ident, target=nominal.fk(q), q_ref=q)
    assert info.value.sigma_min < 1e-4


def test_enhancement_factors() -> None:
    rng = np.random.default_rng(4)
    nominal = puma560()
    true = nominal.perturbed(rng)
    qs = _held_out(nominal, rng)
    exact = calibrate(true, nominal=nominal).robot
    noisy = calibrate(true, nominal=nominal, noise_sigma_m=1e-4, rng=rng).robot
    rep = accuracy(true, nominal, exact, qs)
    assert rep.pef > 0.999999 and (rep.oef > 0.999999).all()
    rep_noisy = accuracy(true, nominal, noisy, qs)
    assert 0.0 < rep_noisy.pef < rep.pef
    worse = accuracy(true, exact, nominal, qs)  # swapping the roles makes the "calibration" worse
    assert worse.pef < 0


def test_measurements_csv_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(6)
    nominal = puma560()
    true = nominal.perturbed(rng)
    plan = MeasurementPlan(q_ref=np.radians([0, 45, -180, 0, 45, 0]), points_per_joint=20)
    ms = simulate_measurements(true, nominal, plan, PointTracker(2e-5), rng)
    assert all(len(sw.q) == 20 and sw.q.shape == (20, 6) for sw in ms.sweeps)
    path = tmp_path / "cpa.csv"
    save_measurements_csv(ms, path)
    assert path.read_text().splitlines()[0] == "kind,joint,target,x_m,y_m,z_m," + ",".join(
        f"q{i}_rad" for i in range(1, 7)
    )
    loaded = load_measurements_csv(path)
    a, b = identify(ms, nominal), identify(loaded, nominal)
    q = np.radians([10, 30, -150, 20, 60, -40])
    np.testing.assert_array_equal(a.fk(q), b.fk(q))


def test_identify_refuses_a_held_joint_that_moved() -> None:
    nominal = puma560()
    plan = MeasurementPlan(q_ref=np.radians([0, 45, -180, 0, 45, 0]))
    ms = simulate_measurements(nominal, nominal, plan, PointTracker(0.0))
    bad = list(ms.sweeps)
    q = bad[3].q.copy()
    q[:, 1] += 0.01
    bad[3] = replace(bad[3], q=q)
    with pytest.raises(ValueError, match="moved"):
        identify(replace(ms, sweeps=tuple(bad)), nominal)

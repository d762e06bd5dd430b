"""DLT camera calibration, coplanarity refusal, stereo triangulation and the stereo instrument."""

from __future__ import annotations

import numpy as np
import pytest

from factory.robots.calibration import calibrate
from factory.robots.camera import Camera, StereoInstrument, StereoRig, dlt_calibrate, reprojection_error, triangulate
from factory.robots.models import puma560


def _points(rng: np.random.Generator, k: int) -> np.ndarray:
    return rng.uniform([-0.5, -0.5, 0.0], [0.5, 0.5, 1.0], (k, 3))


@pytest.mark.parametrize("k", [6, 7, 40])
def test_dlt_noise_free_reprojection_below_1e_9_px(k: int) -> None:
    rng = np.random.default_rng(k)
    cam = Camera.look_at(position=[2.5, 0.4, 1.2], target=[0.0, 0.0, 0.5], focal_px=1500.0)
    X = _points(rng, k)
    fitted = dlt_calibrate(X, cam.project(X))
    held = _points(rng, 50)
    assert reprojection_error(fitted, X, cam.project(X)) < 1e-9
    assert reprojection_error(fitted, held, cam.project(held)) < 1e-9
    np.testing.assert_allclose(fitted.center, [2.5, 0.4, 1.2], atol=1e-9)


def test_dlt_refuses_coplanar_and_too_few_points() -> None:
    rng = np.random.default_rng(1)
    cam = Camera.look_at(position=[2.0, 0.0, 1.0], target=[0.0, 0.0, 0.5])
    plane = _points(rng, 20)
    plane[:, 2] = 0.3 + 0.2 * plane[:, 0]  # a tilted plane, still coplanar
    with pytest.raises(ValueError, match="coplanar"):
        dlt_calibrate(plane, cam.project(plane))
    X = _points(rng, 5)
    with pytest.raises(ValueError, match="at least 6"):
        dlt_calibrate(X, cam.project(X))


def test_dlt_error_falls_with_more_points() -> None:
    cam = Camera.look_at(position=[2.0, 0.0, 1.0], target=[0.0, 0.0, 0.5])
    errs = {}
    for k in (8, 60):
        e = []
        for seed in range(30):
            rng = np.random.default_rng(seed)
            X = _points(rng, k)
            uv = cam.project(X) + rng.normal(0, 0.5, (k, 2))
            held = _points(rng, 100)
            e.append(reprojection_error(dlt_calibrate(X, uv), held, cam.project(held)))
        errs[k] = float(np.mean(e))
    assert errs[60] < 0.5 * errs[8]


def test_stereo_triangulation_is_exact_without_noise_and_depth_error_falls_with_baseline() -> None:
    rng = np.random.default_rng(3)
    target = [0.0, 0.0, 0.5]
    X = _points(rng, 30)
    left = Camera.look_at([2.5, -0.5, 1.0], target)
    right = Camera.look_at([2.5, 0.5, 1.0], target)
    rig = StereoRig(left, right)
    assert rig.baseline_m == pytest.approx(1.0)
    np.testing.assert_allclose(rig.triangulate(left.project(X), right.project(X)), X, atol=1e-10)
    three = triangulate(
        [left, right, Camera.look_at([0.0, 2.5, 1.5], target)],
        [c.project(X) for c in (left, right)] + [Camera.look_at([0.0, 2.5, 1.5], target).project(X)],
    )
    np.testing.assert_allclose(three, X, atol=1e-10)
    errs = []
    for half in (0.25, 1.0):
        inst = StereoInstrument(
            StereoRig(Camera.look_at([2.5, -half, 1.0], target), Camera.look_at([2.5, half, 1.0], target)), 0.3
        )
        meas = inst.measure(X, np.random.default_rng(5))
        errs.append(float(np.sqrt(np.mean(np.sum((meas - X) ** 2, axis=1)))))
    assert errs[1] < 0.6 * errs[0]


def test_stereo_instrument_drives_circle_point_calibration() -> None:
    nominal = puma560()
    true = nominal.perturbed(np.random.default_rng(2))
    target = [0.3, 0.0, 0.7]
    rig = StereoRig(Camera.look_at([3.0, -1.0, 1.5], target), Camera.look_at([3.0, 1.0, 1.5], target))
    ident = calibrate(true, nominal=nominal, instrument=StereoInstrument(rig, 0.0))
    q = np.radians([10, 30, -150, 20, 60, -40])
    assert np.abs(ident.fk(q)[:3, 3] - true.fk(q)[:3, 3]).max() < 1e-8

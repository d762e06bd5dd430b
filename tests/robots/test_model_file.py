"""The identified model written to the robot's machine file and read back."""

from __future__ import annotations

import numpy as np
import pytest

from factory.robots import calibration, kinematics
from factory.robots.model_file import read_info, read_model, write_model


def test_an_identified_model_round_trips_exactly(tmp_path) -> None:
    rng = np.random.default_rng(4)
    puma = kinematics.puma560()
    true = puma.perturbed(rng, length_sigma_m=5e-4, angle_sigma_rad=1e-3)
    ident = calibration.calibrate(true, nominal=puma, noise_sigma_m=0.0, rng=rng)
    path = write_model(ident.robot, tmp_path / "R07" / "model.json", info={"points": 120})
    back = read_model(path)
    qs = rng.uniform(-1.0, 1.0, size=(20, 6))
    np.testing.assert_array_equal(back.fk(qs), ident.robot.fk(qs))
    # and it is the as-built robot's kinematics (noise-free identification)
    np.testing.assert_allclose(back.fk(qs)[:, :3, 3], true.fk(qs)[:, :3, 3], atol=1e-9)
    assert read_info(path) == {"points": 120}
    # compensation with the model read back is the same as with the identified one
    target = true.fk(np.radians([10, 30, 160, 5, 40, 20]))
    a = calibration.compensate(nominal=puma, calibrated=ident, target=target)
    b = calibration.compensate(nominal=puma, calibrated=back, target=target)
    np.testing.assert_array_equal(a.q, b.q)


def test_a_file_that_is_not_a_model_is_refused(tmp_path) -> None:
    bad = tmp_path / "x.json"
    bad.write_text('{"format": 1}')
    with pytest.raises(ValueError, match="not a robot model file"):
        read_model(bad)
    bad.write_text(
        '{"format": 1, "links": [{"a_m": 1}], "base": [], "tool": [], "name": "r", "encoder_resolution_rad": 1}'
    )
    with pytest.raises(ValueError, match="malformed"):
        read_model(bad)

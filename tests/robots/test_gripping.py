"""Two-finger gripping in pymunk: the Coulomb threshold, active modes, force read-outs and crushing."""

from __future__ import annotations

import numpy as np
import pytest

from factory.robots import gripping as g

MASS, MU, ACCEL = 0.1, 0.5, 1.0
THRESHOLD = g.coulomb_threshold_n(MASS, MU, ACCEL)


def test_threshold_formula() -> None:
    assert pytest.approx(MASS * (9.81 + ACCEL) / (2 * MU)) == THRESHOLD


def test_default_trial() -> None:
    out = g.grip_trial(mass_kg=0.1, mu=0.5, force_n=1.2, mode="passive")
    assert out.outcome == "held"
    assert out.final_force_n == 1.2
    assert out.duration_s > 2.0 and out.slip_mm >= 0.0


@pytest.mark.parametrize(("mass", "mu", "accel"), [(0.1, 0.5, 1.0), (0.5, 0.3, 2.0), (0.02, 0.8, 1.0)])
def test_holds_just_above_threshold(mass: float, mu: float, accel: float) -> None:
    thr = g.coulomb_threshold_n(mass, mu, accel)
    out = g.grip_trial(mass_kg=mass, mu=mu, force_n=1.03 * thr, lift_accel_m_s2=accel, crush_limit_n=100 * thr)
    assert out.outcome == "held"
    assert out.slip_mm <= 0.05


@pytest.mark.parametrize(("mass", "mu", "accel"), [(0.1, 0.5, 1.0), (0.5, 0.3, 2.0)])
def test_drops_below_threshold(mass: float, mu: float, accel: float) -> None:
    thr = g.coulomb_threshold_n(mass, mu, accel)
    out = g.grip_trial(mass_kg=mass, mu=mu, force_n=0.9 * thr, lift_accel_m_s2=accel, crush_limit_n=100 * thr)
    assert out.outcome == "dropped"
    assert out.slip_mm > 1.0


@pytest.mark.parametrize("mode", ["slip", "shear"])
@pytest.mark.parametrize("factor", [0.2, 0.6, 0.95, 1.2])
def test_active_modes_never_end_below_threshold(mode: g.GripMode, factor: float) -> None:
    out = g.grip_trial(mass_kg=MASS, mu=MU, force_n=factor * THRESHOLD, mode=mode)
    assert out.outcome == "held"
    assert out.final_force_n >= THRESHOLD
    assert out.final_force_n >= factor * THRESHOLD  # never lowered


def test_shear_mode_finds_a_near_optimal_force() -> None:
    """The weighing stops where shear stops rising with grip force: just above m g / (2 mu); the holding loop then
    scales it with the apparent weight m (g + a)."""
    out = g.grip_trial(mass_kg=MASS, mu=MU, force_n=0.2 * THRESHOLD, mode="shear")
    assert THRESHOLD <= out.final_force_n <= 1.25 * THRESHOLD
    assert out.slip_mm <= 0.05


def test_contact_force_readout_matches_applied_force() -> None:
    out = g.grip_trial(mass_kg=MASS, mu=MU, force_n=1.5, record=True)
    tr = out.trace
    assert tr is not None
    phase = np.array(tr.phase)
    # vertical moves load the fingers only along the grooves; after the transfer the centring springs ring down
    # for ~0.1 s (a few % on each finger, their sum stays 2 F), so the check is on the lift
    for name in ("lift",):
        mask = phase == name
        cmd = np.array(tr.command_n)[mask]
        for side in (tr.normal_left_n, tr.normal_right_n):
            assert np.max(np.abs(np.array(side)[mask] / cmd - 1)) < 0.01
    # while the lift accelerates, the shear read-out carries the apparent weight m (g + a)
    first = int(np.argmax(phase == "lift"))
    accelerating = np.array(tr.shear_n)[first + 20 : first + 300]
    assert np.median(accelerating) == pytest.approx(MASS * (9.81 + ACCEL), rel=0.01)


def test_crush_above_limit() -> None:
    assert g.grip_trial(force_n=12.0, crush_limit_n=10.0).outcome == "crushed"
    assert g.grip_trial(force_n=9.0, crush_limit_n=10.0).outcome == "held"
    # an active mode that must exceed the crush limit to hold crushes the part
    out = g.grip_trial(mass_kg=MASS, mu=MU, force_n=0.3, mode="slip", crush_limit_n=0.8 * THRESHOLD, max_force_n=2.0)
    assert out.outcome == "crushed"


def test_deterministic_and_noise_by_rng() -> None:
    a = g.grip_trial(force_n=0.5, mode="slip")
    b = g.grip_trial(force_n=0.5, mode="slip")
    assert a == b
    c = g.grip_trial(force_n=0.5, mode="slip", rng=np.random.default_rng(1))
    d = g.grip_trial(force_n=0.5, mode="slip", rng=np.random.default_rng(1))
    assert c == d and c.outcome == "held" and c.final_force_n >= THRESHOLD


def test_rejects_bad_inputs() -> None:
    with pytest.raises(ValueError):
        g.grip_trial(force_n=float("inf"))
    with pytest.raises(ValueError):
        g.grip_trial(mass_kg=1.0, finger_mass_kg=0.01)
    with pytest.raises(ValueError):
        g.grip_trial(mode="magic")  # type: ignore[arg-type]


def test_motion_profile() -> None:
    p = g.MotionProfile(0.2, 1.0, max_speed_m_s=0.3)
    ts = np.linspace(0, p.duration_s, 2001)
    v = np.array([p.velocity_m_s(t) for t in ts])
    assert np.max(np.abs(np.diff(v) / np.diff(ts))) <= 1.0 + 1e-9
    assert np.max(v) == pytest.approx(0.3)
    assert p.position_m(p.duration_s) == pytest.approx(0.2)

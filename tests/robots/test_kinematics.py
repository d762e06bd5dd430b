"""Kinematics: PUMA 560 FK value, closed-form IK (8 solutions), Jacobian, numerical IK, T3-776 table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from factory.robots.kinematics import IKError, Link, SerialRobot, pose_error, puma560, rot_y, wrap_angle
from factory.robots.models import INCH, t3_776


def _random_q(robot: SerialRobot, rng: np.random.Generator) -> np.ndarray:
    lim = robot.qlim
    return rng.uniform(lim[:, 0], lim[:, 1])


def test_puma_fk_at_qn_matches_the_figure() -> None:
    T = puma560().fk(np.radians([0, 45, 180, 0, 45, 0]))
    np.testing.assert_allclose(T[:3, 3], [0.5963, -0.1501, 0.6575], atol=6e-5)
    assert T[1, 3] == pytest.approx(-0.15005, abs=1e-12)  # d3 along z2 = -y0


def test_puma_closed_form_ik_all_eight_solutions_reproduce_the_pose() -> None:
    robot = puma560()
    rng = np.random.default_rng(11)
    for _ in range(40):
        q = _random_q(robot, rng)
        T = robot.fk(q)
        sols = robot.ik_all(T)
        assert sols.shape == (8, 6)
        for s in sols:
            np.testing.assert_allclose(robot.fk(s), T, atol=1e-9)
        # eight genuinely different configurations, one of them the original
        assert min(np.abs(wrap_angle(sols - q)).sum(axis=1)) < 1e-7
        dist = np.abs(wrap_angle(sols[:, None, :] - sols[None, :, :])).sum(axis=2)
        assert (dist + np.eye(8) * 10 > 1e-6).all()


def test_puma_ik_with_tool_and_base() -> None:
    robot = puma560().replace(base=np.eye(4) + np.c_[np.zeros((4, 3)), [0.2, -0.1, 0.05, 0]], tool=rot_y(0.3))
    robot.tool[:3, 3] = (0.0, 0.02, 0.1)
    rng = np.random.default_rng(2)
    q = _random_q(robot, rng)
    T = robot.fk(q)
    for s in robot.ik_all(T):
        np.testing.assert_allclose(robot.fk(s), T, atol=1e-9)
    np.testing.assert_allclose(wrap_angle(robot.ik(T, q_ref=q) - q), 0, atol=1e-8)


def test_puma_ik_refuses_unreachable_and_non_ideal_geometry() -> None:
    robot = puma560()
    T = np.eye(4)
    T[:3, 3] = (3.0, 0.0, 0.5)
    with pytest.raises(IKError):
        robot.ik_all(T)
    as_built = robot.perturbed(np.random.default_rng(0))
    with pytest.raises(IKError):
        as_built.ik_all(robot.fk(np.zeros(6)))


def _fd_jacobian(robot: SerialRobot, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    J = np.zeros((6, robot.n))
    for i in range(robot.n):
        dq = np.zeros(robot.n)
        dq[i] = h
        J[:, i] = pose_error(robot.fk(q + dq), robot.fk(q - dq)) / (2 * h)
    return J


def test_jacobian_against_finite_differences() -> None:
    rng = np.random.default_rng(5)
    scara_like = SerialRobot(
        links=(Link(a=0.3, d=0.2), Link(a=0.25, alpha=math.pi), Link(kind="P", d=0.05), Link(beta=0.01, d=0.1)),
        tool=np.eye(4) + np.c_[np.zeros((4, 3)), [0.0, 0.0, 0.1, 0]],
    )
    for robot in (puma560(), puma560().perturbed(rng), t3_776(), scara_like):
        q = _random_q(robot, rng)
        np.testing.assert_allclose(robot.jacobian(q), _fd_jacobian(robot, q), atol=1e-8)


def test_numerical_ik_on_an_as_built_robot() -> None:
    rng = np.random.default_rng(8)
    robot = puma560().perturbed(rng)
    q = np.array([0.3, 0.5, -2.6, 0.4, 0.8, -0.2])
    T = robot.fk(q)
    q_ik = robot.ik_numeric(T, q0=q + 0.05)
    np.testing.assert_allclose(robot.fk(q_ik), T, atol=1e-10)
    with pytest.raises(IKError):
        far = np.eye(4)
        far[:3, 3] = (5.0, 0.0, 0.0)
        robot.ik_numeric(far, q0=q, max_iter=30)


def test_hayati_beta_is_a_tilt_about_local_y() -> None:
    beta = 1e-3
    tilted = SerialRobot(links=(Link(a=0.4, beta=beta),))
    T = tilted.fk([0.0])
    np.testing.assert_allclose(T[:3, 2], [math.sin(beta), 0.0, math.cos(beta)], atol=1e-15)
    np.testing.assert_allclose(T[:3, 3], [0.4, 0.0, 0.0], atol=1e-15)


def test_batch_fk_equals_single_fk() -> None:
    robot = puma560().perturbed(np.random.default_rng(1))
    qs = np.random.default_rng(2).uniform(-2, 2, (5, 6))
    np.testing.assert_allclose(robot.fk(qs), np.stack([robot.fk(q) for q in qs]), atol=1e-15)


def test_perturbed_is_seeded_and_small() -> None:
    nominal = puma560()
    a = nominal.perturbed(np.random.default_rng(4))
    b = nominal.perturbed(np.random.default_rng(4))
    q = np.radians([10, 40, -170, 20, 50, 30])
    np.testing.assert_array_equal(a.fk(q), b.fk(q))
    dp = np.linalg.norm(a.fk(q)[:3, 3] - nominal.fk(q)[:3, 3])
    assert 1e-4 < dp < 2e-2
    assert all(any(lk.error) for lk in a.links)


def test_t3_776_table_mapping_and_home_position() -> None:
    robot = t3_776()
    assert robot.links[1].a == pytest.approx(44 * INCH)
    assert robot.links[3].d == pytest.approx(55 * INCH)
    assert math.degrees(robot.links[3].alpha) == pytest.approx(61.0)
    frames = robot.frames(np.zeros(6))
    # home: theta = transducer offsets (0, 90, 90, -90, 0.3, -0.569) deg; upper arm and forearm point up
    np.testing.assert_allclose(frames[2, :3, 3], [0, 0, 44 * INCH], atol=1e-12)
    np.testing.assert_allclose(frames[4, :3, 3], [0, 0, 99 * INCH], atol=1e-12)
    # the tool point is 9.06 in from the wrist centre along axis 6 (z of frame 5)
    tip = frames[5, :3, 3] + 9.06 * INCH * frames[5, :3, 2]
    np.testing.assert_allclose(robot.fk(np.zeros(6))[:3, 3], tip, atol=1e-12)
    assert np.linalg.norm(tip - frames[4, :3, 3]) == pytest.approx(9.06 * INCH)

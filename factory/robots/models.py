"""Built-in robot models: the PUMA 560 and the Cincinnati Milacron T3-776 (metres, radians).

PUMA 560
    Standard (distal) DH exactly as in the Robotics Toolbox ``DHRobot`` model, with joint 1 carrying the
    26.45 in (0.67183 m) pedestal: ``A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``::

        j   d (m)     a (m)    alpha
        1   0.67183   0        +pi/2
        2   0         0.4318   0
        3   0.15005   0.0203   -pi/2
        4   0.4318    0        +pi/2
        5   0         0        -pi/2
        6   0         0        0

    The shoulder offset ``d3 = +0.15005`` lies along z2, which points along -y0 (alpha1 = +pi/2 turns z1 onto
    -y0), hence y = -0.15005 at every pose with q1 = 0. At ``qn = (0, 45, 180, 0, 45, 0)`` deg the tool is at
    (0.5963, -0.1501, 0.6575) m: r = a2 cos45 + a3 cos225 - d4 sin225 = 0.5963 and
    z = d1 + a2 sin45 + a3 sin225 + d4 cos225 = 0.6575. (Craig's modified-DH table of the same arm names the
    same lengths a2, a3, d3, d4 but attaches them to other frames.) The closed-form inverse kinematics is
    :func:`factory.robots.kinematics.puma560_ik`.

T3-776
    Table 1 of the Circle Point Analysis seed (Duffy-Lipkin notation, inches, degrees). Duffy's definitions
    coincide with standard DH: link ``jk`` (axis j to axis k) gives DH row j with ``a_j = a_jk``,
    ``alpha_j = alpha_jk`` (right-handed about a_jk from S_j to S_k), ``d_j`` = offset along S_j between a_ij and
    a_jk, and ``theta_j`` = angle about S_j from a_ij to a_jk. The "offsets" row of column ``jk`` is ``d_j``
    and the "transducer offsets" row is the constant ``theta_j - reading_j``; the last column (67) is the tool
    point 9.06 in along axis 6 (target fixture included). Frame 0 has z0 on axis 1 and x0 along a12 at zero
    reading (Table 1 carries no a01 / alpha01). Inches are converted with 0.0254 m/in. At home (all readings
    zero) theta = (0, 90, 90, -90, 0.300, -0.569) deg: the 44 in upper arm and the 55 in forearm both point up,
    so the wrist centre is at (0, 0, 99 in) = (0, 0, 2.5146 m) and the tool point 9.06 in further along axis 6.
"""

from __future__ import annotations

import math

from factory.robots.kinematics import Link, SerialRobot, puma560_ik

__all__ = ["INCH", "PUMA560_DH", "T3_776_TABLE1", "puma560", "t3_776"]

INCH = 0.0254
"""Metres per inch."""

#: PUMA 560 standard DH rows (d, a, alpha) in m and rad, and joint limits in degrees (Robotics Toolbox).
PUMA560_DH: tuple[tuple[float, float, float, tuple[float, float]], ...] = (
    (0.67183, 0.0, math.pi / 2, (-160.0, 160.0)),
    (0.0, 0.4318, 0.0, (-45.0, 225.0)),
    (0.15005, 0.0203, -math.pi / 2, (-225.0, 45.0)),
    (0.4318, 0.0, math.pi / 2, (-110.0, 170.0)),
    (0.0, 0.0, -math.pi / 2, (-100.0, 100.0)),
    (0.0, 0.0, 0.0, (-266.0, 266.0)),
)

#: T3-776 Table 1 of the seed: per link jk (twist deg, length in, offset d_j in, transducer offset theta_j deg).
T3_776_TABLE1: tuple[tuple[str, float, float, float, float], ...] = (
    ("12", 90.000, 0.000, 0.000, 0.000),
    ("23", 0.000, 44.000, 0.000, 90.000),
    ("34", 90.000, 0.000, 0.000, 90.000),
    ("45", 61.000, 0.000, 55.000, -90.000),
    ("56", 61.000, 0.000, 0.000, 0.300),
    ("67", 0.000, 0.000, 9.060, -0.569),
)


def puma560() -> SerialRobot:
    """The nominal PUMA 560 with closed-form inverse kinematics (encoder resolution 1e-5 rad).

    >>> import numpy as np
    >>> robot = puma560()
    >>> robot.fk(np.radians([0, 45, 180, 0, 45, 0]))[:3, 3].round(4).tolist()
    [0.5963, -0.1501, 0.6575]
    """
    links = tuple(
        Link(a=a, alpha=alpha, d=d, qlim=(math.radians(lo), math.radians(hi))) for d, a, alpha, (lo, hi) in PUMA560_DH
    )
    return SerialRobot(links=links, name="PUMA 560", encoder_resolution_rad=1e-5, analytic_ik=puma560_ik)


def t3_776() -> SerialRobot:
    """The nominal Cincinnati Milacron T3-776 of the seed's Table 1 (converted to standard DH, metres).

    Joint values are transducer readings: ``theta_j = reading_j + transducer_offset_j``.

    >>> import numpy as np
    >>> robot = t3_776()
    >>> (robot.frames(np.zeros(6))[4, :3, 3] / INCH).round(6).tolist()
    [0.0, 0.0, 99.0]
    """
    links = tuple(
        Link(
            a=length * INCH,
            alpha=math.radians(twist),
            d=offset * INCH,
            theta=math.radians(theta),
            qlim=(-math.radians(135.0), math.radians(135.0)),
        )
        for _, twist, length, offset, theta in T3_776_TABLE1
    )
    return SerialRobot(links=links, name="Cincinnati Milacron T3-776", encoder_resolution_rad=1e-5)

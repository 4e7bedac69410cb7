"""Rigid-body pose math on plain lists, standard library only.

A pose is a list of 7 floats ``[x, y, z, qw, qx, qy, qz]``: a translation and a unit
quaternion, scalar first, the wire format of ``ivntr.bridge/1``. ``compose(a_from_b,
b_from_c)`` is ``a_from_c``, so a pose reads as "the frame's pose in its parent". The bridge
needs only a handful of operations (compose, inverse, yaw, a turn about the world z axis);
keeping them here, without numpy, is what lets the fake robot run on a bare Python.
"""

from __future__ import annotations

import math
from typing import Sequence

Pose = list[float]
Quat = tuple[float, float, float, float]

IDENTITY: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


def identity() -> Pose:
    """A fresh identity pose."""
    return list(IDENTITY)


def quat_mul(a: Sequence[float], b: Sequence[float]) -> Quat:
    """Hamilton product ``a * b`` of quaternions ``(w, x, y, z)``."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_conj(q: Sequence[float]) -> Quat:
    """The conjugate, the inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def quat_normalize(q: Sequence[float]) -> Quat:
    """``q`` scaled to unit length (raises ``ValueError`` for a zero quaternion)."""
    n = math.sqrt(sum(c * c for c in q))
    if n == 0.0 or not math.isfinite(n):
        raise ValueError("quaternion has no direction")
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def rotate(q: Sequence[float], v: Sequence[float]) -> tuple[float, float, float]:
    """The vector ``v`` rotated by the unit quaternion ``q``."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 * (q_vec x v); v' = v + w t + q_vec x t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def compose(a: Sequence[float], b: Sequence[float]) -> Pose:
    """``a ∘ b``: the pose ``b`` (given in frame ``a``) expressed in ``a``'s parent."""
    qa = a[3:7]
    px, py, pz = rotate(qa, b[0:3])
    q = quat_mul(qa, b[3:7])
    return [a[0] + px, a[1] + py, a[2] + pz, q[0], q[1], q[2], q[3]]


def inverse(a: Sequence[float]) -> Pose:
    """The inverse pose: ``compose(inverse(a), a)`` is the identity."""
    qi = quat_conj(a[3:7])
    px, py, pz = rotate(qi, (-a[0], -a[1], -a[2]))
    return [px, py, pz, qi[0], qi[1], qi[2], qi[3]]


def yaw(p: Sequence[float]) -> float:
    """Heading (rotation about z, radians in (-pi, pi]) of a pose's orientation."""
    w, x, y, z = p[3:7]
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_from_yaw(theta: float) -> Quat:
    """The rotation by ``theta`` radians about z."""
    return (math.cos(theta / 2.0), 0.0, 0.0, math.sin(theta / 2.0))


def from_xy_yaw(x: float, y: float, theta: float, z: float = 0.0) -> Pose:
    """A planar pose."""
    q = quat_from_yaw(theta)
    return [x, y, z, q[0], q[1], q[2], q[3]]


def rotate_about_z(p: Sequence[float], theta: float) -> Pose:
    """``p`` turned by ``theta`` about the vertical axis through its own origin.

    The position stays; the orientation is pre-multiplied by a world-z rotation, so a
    level pose stays level and its yaw changes by exactly ``theta``.
    """
    q = quat_mul(quat_from_yaw(theta), p[3:7])
    return [p[0], p[1], p[2], q[0], q[1], q[2], q[3]]


def planar_distance(a: Sequence[float], b: Sequence[float]) -> float:
    """Distance between two poses' positions in the xy plane."""
    return math.hypot(a[0] - b[0], a[1] - b[1])


def angle_diff(a: float, b: float) -> float:
    """``a - b`` wrapped into [-pi, pi]."""
    d = (a - b) % (2.0 * math.pi)
    return d - 2.0 * math.pi if d > math.pi else d

"""Pose math: the compositions the fake and the Spot frame conversion rely on."""

from __future__ import annotations

import math
import random

from ivntr_bridge import pose as pm


def close(a, b, tol=1e-12):
    return all(abs(x - y) <= tol for x, y in zip(a, b))


def random_pose(rng):
    q = pm.quat_normalize([rng.gauss(0, 1) for _ in range(4)])
    return [rng.uniform(-5, 5) for _ in range(3)] + list(q)


def test_inverse_and_compose():
    rng = random.Random(1)
    for _ in range(50):
        a, b, c = random_pose(rng), random_pose(rng), random_pose(rng)
        assert close(pm.compose(pm.inverse(a), a)[:3], [0, 0, 0], 1e-9)
        ident = pm.compose(a, pm.inverse(a))
        assert abs(abs(ident[3]) - 1.0) < 1e-9
        assert close(pm.compose(pm.compose(a, b), c), pm.compose(a, pm.compose(b, c)), 1e-9)


def test_yaw_and_rotation_about_z():
    p = pm.from_xy_yaw(1.0, 2.0, 0.3, z=0.5)
    assert math.isclose(pm.yaw(p), 0.3)
    q = pm.rotate_about_z(p, -0.5)
    assert q[:3] == p[:3] and math.isclose(pm.yaw(q), -0.2)
    # a point 1 m ahead of a body turned 90 degrees lies on +y
    ahead = pm.compose(pm.from_xy_yaw(0, 0, math.pi / 2), [1, 0, 0, 1, 0, 0, 0])
    assert close(ahead[:3], [0, 1, 0], 1e-12)


def test_angle_diff_wraps():
    assert math.isclose(pm.angle_diff(math.pi - 0.1, -math.pi + 0.1), -0.2)

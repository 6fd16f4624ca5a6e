"""Tripod statics: support margins, CoM shift target, stance-force QP with friction cones."""

from __future__ import annotations

import numpy as np

from pedipush.control.tripod import com_target, skew, stance_force_qp, support_margin

FEET = np.array([[0.3, 0.17, 0.0], [0.3, -0.17, 0.0], [-0.3, 0.17, 0.0], [-0.3, -0.17, 0.0]])


def test_support_margin_and_com_target() -> None:
    assert support_margin([0, 0], FEET[:, :2]) == np.float64(0.17)
    tripod = FEET[[0, 2, 3], :2]  # fr lifted
    m0 = support_margin([0.0, 0.0], tripod)
    assert m0 < 0.01  # the centre sits on the diagonal fl–hr: Spot's statics (REFERENCE.md)
    target = com_target([0.0, 0.0], tripod, 0.05)
    assert support_margin(target, tripod) >= 0.05 - 1e-9
    assert np.linalg.norm(target) < 0.08 and target[1] > 0 and target[0] < 0  # toward the hl foot


def test_force_qp_balances_weight_with_friction() -> None:
    mass, g = 32.5, 9.81
    com = np.array([-0.04, 0.03, 0.45])
    wrench = np.array([0.0, 0.0, mass * g, 0.0, 0.0, 0.0])
    load = np.array([1.0, 0.0, 1.0, 1.0])
    f = stance_force_qp(FEET, com, wrench, load, mu=0.6, min_normal_n=8.0, max_normal_n=mass * g)
    np.testing.assert_allclose(f[1], 0)
    np.testing.assert_allclose(f.sum(axis=0), wrench[:3], atol=0.5)
    moment = sum(skew(FEET[i] - com) @ f[i] for i in range(4))
    np.testing.assert_allclose(moment, 0, atol=0.5)
    for i in (0, 2, 3):
        assert f[i, 2] >= 8.0 - 1e-6
        assert abs(f[i, 0]) <= 0.6 * f[i, 2] + 1e-6 and abs(f[i, 1]) <= 0.6 * f[i, 2] + 1e-6


def test_force_qp_ramp_bounds_the_lifting_foot() -> None:
    com = np.array([0.0, 0.0, 0.45])
    wrench = np.array([0.0, 0.0, 320.0, 0.0, 0.0, 0.0])
    load = np.array([1.0, 0.25, 1.0, 1.0])
    f = stance_force_qp(FEET, com, wrench, load, mu=0.6, min_normal_n=8.0, max_normal_n=320.0)
    assert f[1, 2] <= 0.25 * 320.0 + 1e-6
    assert f[:, 2].sum() > 300

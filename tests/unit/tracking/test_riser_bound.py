"""A tracked box resting on a tread ends at the riser behind it."""

from __future__ import annotations

import math

import numpy as np

from pedipush.tracking.tracker import RISER_TOL_M, riser_bounded
from pedipush.world import OrientedBox, Staircase


def _stairs(yaw: float = 0.3) -> Staircase:
    return Staircase(1, np.array([1.0, 0.2, 0.0]), yaw, 0.18, 0.3, 1.0, 5, total_steps=5)


def _on_tread(s: Staircase, k: int, x_front: float, depth: float, turn: float = 0.0) -> OrientedBox:
    """A 0.25 m wide, 0.2 m tall box on tread ``k`` whose front is ``x_front`` (stair frame)."""
    c = s.to_odom([[x_front + depth / 2, 0.1, k * s.rise_m + 0.1]])[0]
    return OrientedBox(c, np.array([depth, 0.25, 0.2]), s.yaw + turn)


def test_a_box_reaching_into_the_next_step_is_cut_at_its_riser_front_kept() -> None:
    s = _stairs()
    grown = _on_tread(s, 2, 0.35, 0.36)  # tread 2 spans x 0.3-0.6: 11 cm into step 3
    cut = riser_bounded(grown, s)
    back = 2 * s.run_m + RISER_TOL_M
    pts = s.to_stair(cut.corners())
    assert math.isclose(float(pts[:, 0].max()), back, abs_tol=1e-6)
    assert math.isclose(float(pts[:, 0].min()), 0.35, abs_tol=1e-6)  # the front stays
    assert np.allclose(cut.size[1:], grown.size[1:]) and cut.yaw == grown.yaw
    # a box within its tread, one on the ground in front of the stairs short of the first riser,
    # one on the top landing and one beside the treads are left as they are
    inside = _on_tread(s, 2, 0.33, 0.25)
    assert riser_bounded(inside, s) is inside
    landing = _on_tread(s, 5, 1.25, 0.5)
    assert riser_bounded(landing, s) is landing
    beside = OrientedBox(s.to_odom([[0.5, 0.9, 2 * s.rise_m + 0.1]])[0], np.array([0.36, 0.25, 0.2]), s.yaw)
    assert riser_bounded(beside, s) is beside


def test_a_box_on_the_ground_ends_at_the_first_riser_and_a_turned_box_is_cut_along_its_axis() -> None:
    s = _stairs()
    ground = _on_tread(s, 0, -0.25, 0.4)  # 15 cm into the first step
    assert float(s.to_stair(riser_bounded(ground, s).corners())[:, 0].max()) <= RISER_TOL_M + 1e-6
    turned = _on_tread(s, 2, 0.33, 0.4, turn=0.2)
    cut = riser_bounded(turned, s)
    assert float(s.to_stair(cut.corners())[:, 0].max()) <= 2 * s.run_m + RISER_TOL_M + 1e-6
    assert cut.size[0] < turned.size[0] and cut.yaw == turned.yaw
    across = _on_tread(s, 2, 0.33, 0.4, turn=0.8)  # turned too far off the stairs: left alone
    assert riser_bounded(across, s) is across

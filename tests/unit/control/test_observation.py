"""ObservationBuilder: the method's observation table, body-frame terms and the height scan."""

from __future__ import annotations

import numpy as np
import pytest

from hal.types import BodyState, JointState, RobotState, yaw_to_quat
from pedipush.control.observation import OBS_TERMS, ObservationBuilder, staircase_terrain
from pedipush.control.settings import HeightScanSettings
from pedipush.world.staircase import Staircase


def _state(yaw: float = 0.0, pos: tuple[float, float, float] = (0.0, 0.0, 0.46)) -> RobotState:
    q = np.linspace(-0.5, 0.5, 12)
    return RobotState(
        1.0,
        JointState(q, -q, np.zeros(12)),
        BodyState(pos, yaw_to_quat(yaw), [1.0, 0.0, 0.0], [0.0, 0.0, 0.3]),
    )


def test_layout_and_body_frame_terms() -> None:
    scan = HeightScanSettings()
    assert scan.shape == (17, 11) and scan.num_points == 187
    b = ObservationBuilder(scan)
    obs = b.build(_state(yaw=np.pi / 2), foot_target_odom=[0.0, 1.0, 0.46], leg="fl")
    vec = obs.vector()
    assert vec.shape == (b.size,) == (50 + 187,)
    np.testing.assert_allclose(obs.base_lin_vel, [0, -1, 0], atol=1e-12)  # odom +x is body −y
    np.testing.assert_allclose(obs.base_ang_vel, [0, 0, 0.3], atol=1e-12)
    np.testing.assert_allclose(obs.projected_gravity, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(obs.foot_pos_command, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(obs.leg_flags, [1, 0])
    assert obs.manipulating_leg == "fl"
    sizes = [obs.term(t).size for t in OBS_TERMS]
    assert sizes == [3, 3, 3, 12, 12, 3, 2, 12, 187]
    np.testing.assert_allclose(vec[9:21], np.linspace(-0.5, 0.5, 12))


def test_stand_flags_and_errors() -> None:
    b = ObservationBuilder(HeightScanSettings())
    obs = b.build(_state(), foot_target_odom=[1, 0, 0], leg=None)
    assert obs.manipulating_leg is None and obs.foot_target_odom is None
    np.testing.assert_allclose(obs.foot_pos_command, 0)
    with pytest.raises(ValueError):
        b.build(_state(), leg="hl")
    with pytest.raises(ValueError):
        b.build(_state(), last_action=np.zeros(3))
    with pytest.raises(KeyError):
        obs.term("nope")


def test_height_scan_sees_the_staircase() -> None:
    stairs = Staircase(
        id=0,
        origin=np.array([1.0, 0.0, 0.0]),
        yaw=0.0,
        rise_m=0.17,
        run_m=0.3,
        width_m=1.2,
        steps_seen=4,
        total_steps=4,
    )
    scan = HeightScanSettings(length_m=1.6, width_m=1.0, resolution_m=0.1)
    b = ObservationBuilder(scan, staircase_terrain([stairs]))
    h = b.height_scan(_state(pos=(0.65, 0.0, 0.46))).reshape(scan.shape)
    xs = np.linspace(-0.8, 0.8, 17) + 0.65  # odom x of each scan row
    for i, x in enumerate(xs):
        expect = 0.0 if x < 1.0 else 0.17 * min(int((x - 1.0) / 0.3) + 1, 4)
        np.testing.assert_allclose(h[i], np.clip(0.46 - expect - 0.5, -1, 1), atol=1e-9)
    # the robot turned around: the stairs are behind it (first rows of the scan)
    h_back = b.height_scan(_state(yaw=np.pi, pos=(0.65, 0.0, 0.46))).reshape(scan.shape)
    np.testing.assert_allclose(h_back[::-1, ::-1], h, atol=1e-9)

"""Expert → position-only action conversion, the policy I/O round trip, command episodes."""

from __future__ import annotations

import numpy as np
import pytest

from hal.types import JointCommand
from pedipush.config import load_config
from pedipush.control.learned import (
    LIFT_HEIGHT_M,
    LIFT_START_S,
    LIFT_TIME_S,
    READY_AFTER_S,
    PolicyIO,
    lift_cue,
)
from pedipush.control.training.commands import interp_knots, sample_schedule
from pedipush.control.training.expert import equivalent_targets, expert_action
from pedipush.control.training.export import ISAAC_JOINT_ORDER, make_sidecar
from pedipush.control.training.presets import PRESETS, CommandSettings


@pytest.fixture
def io() -> PolicyIO:
    cfg = load_config()
    return PolicyIO(make_sidecar(PRESETS["cpu-small"], cfg.robot, 187, 50.0))


def test_equivalent_targets_reproduce_the_expert_torque() -> None:
    rng = np.random.default_rng(0)
    q, qd = rng.normal(size=12), rng.normal(size=12)
    cmd = JointCommand(position=rng.normal(size=12), velocity=rng.normal(size=12), load=rng.normal(size=12) * 10,
                       kp=rng.uniform(100, 300, 12), kd=rng.uniform(2, 6, 12), stamp_s=0.0)  # fmt: skip
    kp, kd = np.full(12, 200.0), np.full(12, 4.0)
    q_star = equivalent_targets(cmd, q, qd, kp, kd)
    tau_expert = cmd.kp * (cmd.position - q) + cmd.kd * (cmd.velocity - qd) + cmd.load
    np.testing.assert_allclose(kp * (q_star - q) - kd * qd, tau_expert, atol=1e-9)


def test_policy_io_is_isaac_ordered_and_round_trips(io: PolicyIO) -> None:
    assert tuple(io.sidecar.joint_order) == ISAAC_JOINT_ORDER
    assert ISAAC_JOINT_ORDER[:4] == ("fl_hx", "fr_hx", "hl_hx", "hr_hx")
    q_spot = io.default_spot + np.linspace(-0.2, 0.2, 12)
    a = io.action_of_targets(q_spot)
    np.testing.assert_allclose(io.joint_targets(a), q_spot)
    # Spot joint 1 (fl.hy) is Isaac index 4 (the hy group starts after the four hx)
    assert a[4] == pytest.approx((q_spot[1] - io.default_spot[1]) / io.sidecar.action_scale)
    # a standing expert command with zero load is the default pose → zero action
    cmd = JointCommand(position=io.default_spot, velocity=np.zeros(12), load=np.zeros(12),
                       kp=np.full(12, 200.0), kd=np.full(12, 4.0), stamp_s=0.0)  # fmt: skip
    np.testing.assert_allclose(expert_action(io, cmd, io.default_spot, np.zeros(12), cmd.kp, cmd.kd), 0, atol=1e-12)


def test_schedules_stand_push_and_release() -> None:
    s = CommandSettings()
    feet = np.array([[0.3, 0.17, 0.036], [0.3, -0.17, 0.036], [-0.3, 0.17, 0.036], [-0.3, -0.17, 0.036]])

    def stairs(xy: np.ndarray) -> np.ndarray:
        return np.where(xy[:, 0] > 0.6, 0.16, 0.0)

    rng = np.random.default_rng(1)
    kinds = set()
    for _ in range(60):
        sch = sample_schedule(rng, feet, stairs, s)
        kinds.add(sch.leg)
        assert sch.at(0.0) == (None, None) or sch.t_on_s == 0.0
        if sch.leg is None:
            assert sch.at(5.0) == (None, None)
            continue
        assert sch.t_off_s <= s.episode_s - s.stand_after_s + 1e-9
        leg, target = sch.at(sch.t_on_s + 0.01)
        assert leg == sch.leg and target is not None
        rest = feet[0 if sch.leg == "fl" else 1]
        np.testing.assert_allclose(target, rest)  # the rest foot while the expert shifts and unloads
        for tc in np.linspace(0.0, sch.lifted_s, 40):  # then the runtime's lift cue, within 1 mm
            np.testing.assert_allclose(sch.at(sch.t_on_s + tc)[1], lift_cue(rest, tc), atol=1e-3)
        assert sch.lifted_s >= s.lift_start_s + s.lift_time_s
        for t, p in sch.knots:
            if t <= sch.lifted_s:
                continue
            assert p[2] >= stairs(p[None, :2])[0] + 0.05 - 1e-9, (t, p)  # above the terrain
        assert sch.at(sch.t_off_s + 0.01) == (None, None)
    assert kinds == {None, "fl", "fr"}


def test_sweeps_go_outward_or_by_their_share_inward() -> None:
    feet = np.array([[0.3, 0.17, 0.036], [0.3, -0.17, 0.036], [-0.3, 0.17, 0.036], [-0.3, -0.17, 0.036]])

    def flat(xy: np.ndarray) -> np.ndarray:
        return np.zeros(len(xy))

    def sweep_ways(share: float) -> list[float]:
        s = CommandSettings(stand_fraction=0.0, sweep_fraction=1.0, inward_sweep_fraction=share)
        rng, ways = np.random.default_rng(4), []
        for _ in range(200):
            sch = sample_schedule(rng, feet, flat, s)
            outward = 1.0 if sch.leg == "fl" else -1.0
            path = [p for t, p in sch.knots if t > sch.lifted_s]
            ways.append(float(np.sign((path[3][1] - path[2][1]) * outward)))  # the sweep's own move
        return ways

    assert set(sweep_ways(0.0)) == {1.0}  # the bench's sweep: outward only
    inward = sweep_ways(0.4).count(-1.0) / 200
    assert 0.3 < inward < 0.5


def test_lift_cue_is_the_experts_lift() -> None:
    """The phase-less runtime's lift cue, the training schedule's and the model-based expert's
    timing are one: the rest foot through shift + unload, then its smoothstep lift."""
    mb, c = load_config().control.model_based, CommandSettings()  # the shipped config's expert
    assert LIFT_START_S == pytest.approx(mb.shift_time_s + mb.load_ramp_s) == c.lift_start_s
    assert LIFT_TIME_S == mb.lift_time_s == c.lift_time_s and LIFT_HEIGHT_M == mb.lift_height_m == c.lift_height_m
    assert LIFT_START_S + LIFT_TIME_S < READY_AFTER_S <= c.lift_wait_s[0] + 0.1
    rest = np.array([0.3, -0.17, 0.036])
    np.testing.assert_allclose(lift_cue(rest, LIFT_START_S), rest)
    half = lift_cue(rest, LIFT_START_S + LIFT_TIME_S / 2)
    np.testing.assert_allclose(half, rest + np.array([0, 0, LIFT_HEIGHT_M / 2]))
    np.testing.assert_allclose(lift_cue(rest, 10.0), rest + np.array([0, 0, LIFT_HEIGHT_M]))


def test_interp_knots_holds_ends() -> None:
    k = ((0.0, np.zeros(3)), (1.0, np.ones(3)))
    np.testing.assert_allclose(interp_knots(k, -1.0), 0)
    np.testing.assert_allclose(interp_knots(k, 0.5), 0.5)
    np.testing.assert_allclose(interp_knots(k, 2.0), 1)


def test_waypoints_stay_in_the_configured_reach_and_height() -> None:
    """Random-waypoint episodes draw their targets from ``waypoint_ahead_m`` ahead of the rest
    foot and ``waypoint_height_m`` above the terrain under them (on-stairs starts need a
    smaller box: the expert tips over reaching 0.3–0.4 m above its stance foot)."""
    feet = np.array([[0.3, 0.17, 0.036], [0.3, -0.17, 0.036], [-0.3, 0.17, 0.036], [-0.3, -0.17, 0.036]])

    def stairs(xy: np.ndarray) -> np.ndarray:
        return np.where(xy[:, 0] > 0.5, 0.16, 0.0)

    def waypoints(s: CommandSettings) -> list[np.ndarray]:
        rng, out = np.random.default_rng(2), []
        for _ in range(100):
            sch = sample_schedule(rng, feet, stairs, s)
            out += [p for t, p in sch.knots if t > sch.lifted_s]
        return out

    base = CommandSettings(stand_fraction=0.0, sweep_fraction=0.0)
    wide = waypoints(base)
    narrow = waypoints(base.model_copy(update={"waypoint_ahead_m": (0.0, 0.1), "waypoint_height_m": (0.06, 0.1)}))
    assert max(p[0] for p in wide) > 0.3 + 0.3  # the default box reaches the tread
    for p in narrow:
        assert 0.3 - 1e-9 <= p[0] <= 0.3 + 0.1 + 1e-9
        ground = stairs(p[None, :2])[0]
        assert ground + 0.06 - 1e-9 <= p[2] <= ground + 0.1 + 1e-9

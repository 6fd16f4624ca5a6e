"""ResidualContactEstimator on exact synthetic data (fixed base, known external joint torque)."""

from __future__ import annotations

import numpy as np
import pytest

from hal.types import BodyState, JointState, RobotState
from pedipush.config import load_config
from pedipush.control.contact import ResidualContactEstimator, threshold_from_noise
from pedipush.control.pedipulator import JointLimits
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.control.settings import ContactSettings

RATE = 250.0


@pytest.fixture(scope="module")
def rb() -> RigidBodyModel:
    return RigidBodyModel()


def _trajectory(
    rb: RigidBodyModel, t: float, tau_ext: np.ndarray, friction_nm: float = 0.0, gravity_error: float = 0.0
) -> RobotState:
    """fr leg swinging sinusoidally with the base held still; τ_meas = RNEA − τ_ext (+ what a
    mismatched robot needs on top: Coulomb friction, a gravity-scale error)."""
    q0 = np.array(load_config().robot.standing_pose.per_joint())
    w = 2 * np.pi * 0.7
    amp = np.array([0.2, 0.3, 0.25])
    q, v, a = q0.copy(), np.zeros(12), np.zeros(12)
    q[3:6] += amp * np.sin(w * t)
    v[3:6] = amp * w * np.cos(w * t)
    a[3:6] = -amp * w * w * np.sin(w * t)
    qp = rb.config([0, 0, 0.6], [1, 0, 0, 0], q)
    tau = rb.rnea(qp, np.concatenate([np.zeros(6), v]), np.concatenate([np.zeros(6), a]))[6:]
    tau[3:6] -= tau_ext
    tau[3:6] += friction_nm * np.sign(v[3:6]) + gravity_error * rb.gravity(qp)[9:12]
    return RobotState(t, JointState(q, v, tau), BodyState([0, 0, 0.6], [1, 0, 0, 0], np.zeros(3), np.zeros(3)))


def _run(
    rb: RigidBodyModel, settings: ContactSettings, t_on: float, tau_ext: np.ndarray, duration: float = 1.0
) -> tuple[list[float], list[bool], np.ndarray]:
    est = ResidualContactEstimator(settings, rb, JointLimits(load_config().robot))
    est.reset("fr")
    norms, flags, last = [], [], np.zeros(3)
    for k in range(int(duration * RATE)):
        t = k / RATE
        e = est.update(_trajectory(rb, t, tau_ext if t >= t_on else np.zeros(3)))
        norms.append(e.residual_norm_nm)
        flags.append(e.in_contact)
        last = e.residual_nm
    return norms, flags, last


@pytest.mark.parametrize("method", ["momentum_observer", "residual"])
def test_estimator_recovers_external_torque_and_detects(rb: RigidBodyModel, method: str) -> None:
    s = ContactSettings(
        method=method, threshold_nm=1.0, window_s=0.02, observer_gain_per_s=50.0, mismatch_compensation=False
    )
    tau_ext = np.array([1.5, -2.0, 1.0])
    norms, flags, last = _run(rb, s, 0.5, tau_ext)
    free = norms[5 : int(0.5 * RATE)]
    print(f"\n{method}: free-motion residual max {max(free):.4f} N·m, final {np.round(last, 3)}")
    assert max(free) < 0.2  # exact data: only the finite-difference lag of the residual variant
    assert not any(flags[: int(0.5 * RATE)])
    np.testing.assert_allclose(last, tau_ext, atol=0.1)  # both variants report τ_ext itself
    first = flags.index(True) / RATE - 0.5
    print(f"{method}: detection delay {first * 1e3:.0f} ms for |τ_ext| = {np.linalg.norm(tau_ext):.2f} N·m")
    assert 0.02 <= first <= 0.1  # the 20 ms sustain window is honoured, and detection is quick


def test_window_rejects_short_spikes_and_releases(rb: RigidBodyModel) -> None:
    s = ContactSettings(
        threshold_nm=1.0, window_s=0.04, release_s=0.04, observer_gain_per_s=200.0, mismatch_compensation=False
    )
    est = ResidualContactEstimator(s, rb, JointLimits(load_config().robot))
    est.reset("fr")
    flags = []
    for k in range(int(0.6 * RATE)):
        t = k / RATE
        spike = 0.1 <= t < 0.112  # 12 ms spike: shorter than the window
        hold = 0.3 <= t < 0.45
        ext = np.array([0.0, 3.0, 0.0]) if (spike or hold) else np.zeros(3)
        flags.append(est.update(_trajectory(rb, t, ext)).in_contact)
    assert not any(flags[: int(0.3 * RATE)])
    assert any(flags[int(0.3 * RATE) : int(0.45 * RATE)])
    assert not flags[-1]


def test_mismatch_compensation_absorbs_friction_and_gravity_error_not_a_push(rb: RigidBodyModel) -> None:
    """A robot with 0.5 N·m Coulomb friction and 10 % more gravity than the model: without the
    compensation the free swing reads as contact; with it the swing is free and a 1.5 N·m push
    after 2 s is detected within 0.1 s."""
    s = ContactSettings(threshold_nm=0.6)
    t_on, tau_ext = 2.0, np.array([0.0, 1.5, 0.0])
    limits = JointLimits(load_config().robot)
    out = {}
    for comp in (False, True):
        est = ResidualContactEstimator(s.model_copy(update={"mismatch_compensation": comp}), rb, limits)
        est.reset("fr")
        flags, norms = [], []
        for k in range(int(2.5 * RATE)):
            t = k / RATE
            e = est.update(_trajectory(rb, t, tau_ext if t >= t_on else np.zeros(3), 0.5, 0.1))
            flags.append(e.in_contact)
            norms.append(e.residual_norm_nm)
        out[comp] = flags, norms
        free = norms[int(s.mismatch_warmup_s * RATE) : int(t_on * RATE)]
        print(
            f"\ncompensation {comp}: free residual p99 {np.percentile(free, 99):.3f} N·m, "
            f"contact flags before the push {sum(flags[: int(t_on * RATE)])}"
        )
    assert any(out[False][0][: int(t_on * RATE)])  # the mismatch alone reads as contact
    flags, _ = out[True]
    assert not any(flags[: int(t_on * RATE)])
    first = flags.index(True) / RATE - t_on
    assert 0.0 < first <= 0.1


def test_no_leg_and_masked_joints(rb: RigidBodyModel) -> None:
    limits = JointLimits(load_config().robot)
    est = ResidualContactEstimator(ContactSettings(), rb, limits)
    est.reset(None)
    assert not est.update(_trajectory(rb, 0.0, np.zeros(3))).in_contact
    est.reset("fr")
    st = _trajectory(rb, 0.0, np.zeros(3))
    q = np.array(st.joints.position)
    q[5] = limits.upper[5] - 0.01  # fr knee at its limit
    st2 = RobotState(0.01, JointState(q, st.joints.velocity, st.joints.load), st.body)
    est.update(st)
    e = est.update(st2)
    assert e.masked == (False, False, True) and e.residual_nm[2] == 0.0
    with pytest.raises(ValueError):
        est.reset("xx")
    with pytest.raises(ValueError, match="time did not advance"):
        est.update(st2)


def test_threshold_from_noise() -> None:
    s = ContactSettings(noise_floor_factor=1.5, min_threshold_nm=0.3)
    rng = np.random.default_rng(0)
    norms = np.abs(rng.normal(0, 0.2, 10000))
    thr = threshold_from_noise(norms, s)
    assert thr == pytest.approx(1.5 * np.percentile(norms, 99.9))
    assert threshold_from_noise(np.full(100, 0.01), s) == 0.3
    with pytest.raises(ValueError):
        threshold_from_noise([0.1] * 10, s)


@pytest.mark.parametrize("method", ["momentum_observer", "residual"])
def test_a_gap_in_the_state_stream_is_bridged_not_read_as_contact(rb: RigidBodyModel, method: str) -> None:
    """A loaded robot computer streams a state late now and then (65 ms seen in CI). Integrating
    over the gap with the end sample's torque reads as an external torque on a free swing (before
    the bridge: 2.4 N·m and 55 false contact samples with the observer); bridged, the free swing
    reads as without gaps, and a push after the gaps is still found within 0.1 s."""
    s = ContactSettings(method=method)  # mismatch compensation on: the default
    gaps = [(t, t + 0.1) for t in np.arange(1.0, 2.5, 0.23)]  # 100 ms each, at varied phases
    t_on, tau_ext = 2.6, np.array([0.0, 1.5, 0.0])
    free, first = {}, {}
    for gappy in (False, True):
        est = ResidualContactEstimator(s, rb, JointLimits(load_config().robot))
        est.reset("fr")
        flags, norms = [], []
        for k in range(int(3.0 * RATE)):
            t = k / RATE
            if gappy and any(a < t < b for a, b in gaps):
                continue
            e = est.update(_trajectory(rb, t, tau_ext if t >= t_on else np.zeros(3), 0.5, 0.1))
            flags.append((t, e.in_contact))
            norms.append((t, e.residual_norm_nm))
        assert est.gaps_bridged == (len(gaps) if gappy else 0)
        assert not any(c for t, c in flags if t < t_on), f"false contact (gaps: {gappy})"
        free[gappy] = max(n for t, n in norms if s.mismatch_warmup_s < t < t_on)
        first[gappy] = next(t for t, c in flags if c) - t_on
    print(f"\n{method}: free-swing residual max {free[False]:.3f} N·m, with 100 ms gaps {free[True]:.3f} N·m")
    assert free[True] <= free[False] + 0.05
    assert 0.0 < first[True] <= 0.1

"""Residual-torque contact estimation on the pushing leg (inverse-dynamics residual or momentum observer)."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from hal.types import LEG_NAMES, FloatArray, RobotState
from pedipush.control.pedipulator import JointLimits
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.control.settings import ContactSettings

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ContactEstimate:
    """One estimator output for the pushing leg (``leg`` None: no leg is pushing)."""

    stamp_s: float
    leg: str | None
    in_contact: bool
    residual_norm_nm: float
    residual_nm: FloatArray  # (3,) external joint torque τ_ext on the leg's joints (masked: 0)
    masked: tuple[bool, bool, bool] = (False, False, False)


class ResidualContactEstimator:
    """τ_res on the pushing leg's three joints, thresholded with a sustain window.

    ``method="residual"``: τ_res = τ_meas − (M(q)q̈ + C(q,q̇)q̇ + g(q)) on the floating-base
    model, q̈ from finite differences of q̇, the residual low-passed at ``accel_filter_hz``.
    ``method="momentum_observer"``: r = K_O (p − p₀ − ∫(τ + Cᵀq̇ − g + r) dt), p = M(q)q̇ — no q̈.
    Both report τ_ext, the external joint torque on the pushing leg (= J_footᵀ f), so the foot
    force can be recovered as f = J⁻ᵀ τ_ext; the decision uses its norm.
    """

    def __init__(self, settings: ContactSettings, rigid: RigidBodyModel, limits: JointLimits) -> None:
        self.settings = settings
        self.rigid = rigid
        self.limits = limits
        self.threshold_nm = settings.threshold_nm
        self.leg: str | None = None
        self._warned_rate = False
        self.reset()

    def reset(self, leg: str | None = None) -> None:
        """Start over for ``leg`` (observer state, filters and the debounce are cleared)."""
        if leg is not None and leg not in LEG_NAMES:
            raise ValueError(f"leg must be one of {LEG_NAMES} or None, got {leg!r}")
        self.leg = leg
        self._t_prev: float | None = None
        self._v_prev: FloatArray | None = None
        self._v_filt: FloatArray | None = None
        self._a_filt: FloatArray | None = None
        self._res_filt = np.zeros(3)
        self._p0: FloatArray | None = None
        self._integral = np.zeros(3)
        self._r = np.zeros(3)
        self._in_contact = False
        self._above_since: float | None = None
        self._below_since: float | None = None

    def set_leg(self, leg: str | None) -> None:
        if leg != self.leg:
            self.reset(leg)

    # ------------------------------------------------------------------ update
    def update(self, state: RobotState) -> ContactEstimate:
        """Feed one state (call at a fixed rate); returns the debounced contact decision."""
        t = state.stamp_s
        if self.leg is None:
            self._t_prev = t
            return ContactEstimate(t, None, False, 0.0, np.zeros(3))
        li = LEG_NAMES.index(self.leg)
        rows = slice(6 + 3 * li, 9 + 3 * li)
        b = state.body
        q = self.rigid.config(b.position, b.quaternion, state.joints.position)
        v = self.rigid.velocity(b.quaternion, b.linear_velocity, b.angular_velocity, state.joints.velocity)
        tau = np.asarray(state.joints.load[3 * li : 3 * li + 3], dtype=np.float64)
        dt = 0.0 if self._t_prev is None else t - self._t_prev
        if self._t_prev is not None and dt <= 0:
            raise ValueError(f"contact estimator: time did not advance ({self._t_prev} → {t})")
        if dt > 1.5 / self.settings.rate_hz and not self._warned_rate:
            self._warned_rate = True
            log.warning(
                "contact estimator fed every %.1f ms but calibrated for %.0f Hz: the sampled-torque "
                "noise floor grows (≈2 N·m at 50 Hz vs ≈0.4 at 250 Hz); feed it from the state stream",
                1e3 * dt,
                self.settings.rate_hz,
            )
        if self.settings.method == "momentum_observer":
            res = self._observer(q, v, tau, rows, dt)
        else:
            res = self._inverse_dynamics(q, v, tau, rows, dt)
        self._t_prev = t
        masked = self.limits.near_limit(state.joints.position, self.settings.limit_margin_rad)[3 * li : 3 * li + 3]
        res = np.where(masked, 0.0, res)
        norm = float(np.linalg.norm(res))
        self._debounce(t, norm)
        mask = (bool(masked[0]), bool(masked[1]), bool(masked[2]))
        return ContactEstimate(t, self.leg, self._in_contact, norm, res, mask)

    def _observer(self, q: FloatArray, v: FloatArray, tau: FloatArray, rows: slice, dt: float) -> FloatArray:
        model, data = self.rigid.model, self.rigid.data
        m_rows = np.asarray(pin.crba(model, data, q))
        m_rows = np.triu(m_rows) + np.triu(m_rows, 1).T
        p = m_rows[rows] @ v
        c = np.asarray(pin.computeCoriolisMatrix(model, data, q, v))
        g = np.asarray(pin.computeGeneralizedGravity(model, data, q))
        beta = (c.T @ v)[rows] - g[rows]
        if self._p0 is None:
            self._p0 = p.copy()
            return self._r
        self._integral += (tau + beta + self._r) * dt
        self._r = self.settings.observer_gain_per_s * (p - self._p0 - self._integral)
        return self._r

    def _inverse_dynamics(self, q: FloatArray, v: FloatArray, tau: FloatArray, rows: slice, dt: float) -> FloatArray:
        alpha = 1.0 if dt <= 0 else 1.0 - math.exp(-2 * math.pi * self.settings.accel_filter_hz * dt)
        v_f = v.copy() if self._v_filt is None else self._v_filt + alpha * (v - self._v_filt)
        if self._v_filt is None or dt <= 0:
            self._v_filt = v_f
            self._a_filt = np.zeros_like(v)
            return self._res_filt
        a_raw = (v_f - self._v_filt) / dt
        assert self._a_filt is not None
        self._a_filt = self._a_filt + alpha * (a_raw - self._a_filt)
        self._v_filt = v_f
        model, data = self.rigid.model, self.rigid.data
        rnea = np.asarray(pin.rnea(model, data, q, v_f, self._a_filt))
        raw = rnea[rows] - tau  # = τ_ext (the method writes τ_meas − (…); only the norm is used)
        self._res_filt = self._res_filt + alpha * (raw - self._res_filt)
        return self._res_filt

    def _debounce(self, t: float, norm: float) -> None:
        s = self.settings
        if not self._in_contact:
            if norm > self.threshold_nm:
                if self._above_since is None:
                    self._above_since = t
                if t - self._above_since >= s.window_s - 1e-9:
                    self._in_contact = True
                    self._below_since = None
            else:
                self._above_since = None
        else:
            if norm < self.threshold_nm * s.release_ratio:
                if self._below_since is None:
                    self._below_since = t
                if t - self._below_since >= s.release_s - 1e-9:
                    self._in_contact = False
                    self._above_since = None
            else:
                self._below_since = None


def threshold_from_noise(norms: npt.ArrayLike, settings: ContactSettings) -> float:
    """Calibrated threshold: noise_floor_factor × the 99.9th percentile of free-swing norms."""
    arr = np.asarray(norms, dtype=np.float64)
    arr = arr[np.isfinite(arr)]
    if arr.size < 50:
        raise ValueError(f"calibration needs at least 50 free-swing samples, got {arr.size}")
    floor = float(np.percentile(arr, 99.9))
    return max(settings.noise_floor_factor * floor, settings.min_threshold_nm)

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

#: Smallest gravity torque (N·m) the mismatch fit's random walk is scaled by (a joint with no
#: gravity load would otherwise get an unbounded scale-error walk).
GRAVITY_REF_NM = 0.5
_DIAG = np.arange(2)  # index of a 2×2 block's diagonal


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

    With ``mismatch_compensation`` the part of the residual that the robot-vs-model mismatch
    explains is removed first (:class:`MismatchModel`): fitted in free motion, frozen in contact.
    """

    def __init__(self, settings: ContactSettings, rigid: RigidBodyModel, limits: JointLimits) -> None:
        self.settings = settings
        self.rigid = rigid
        self.limits = limits
        self.threshold_nm = settings.threshold_nm
        self.leg: str | None = None
        self._warned_rate = False
        self.gaps_bridged = 0  # state-stream gaps longer than max_gap_s (not integrated over)
        nv = rigid.model.nv
        self._upper = np.triu(np.ones((nv, nv), dtype=bool))  # where crba's output holds M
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
        self.mismatch = MismatchModel(self.settings)
        self._t_leg: float | None = None  # stamp of the first state after set_leg / reset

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
        if self._t_leg is None:
            self._t_leg = t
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
        if self._t_prev is not None and dt > self.settings.max_gap_s:
            # a gap in the state stream: integrating over it with the end sample's torque reads
            # as an external torque; bridge it instead (the residual is held, integration resumes)
            self.gaps_bridged += 1
            res = self._bridge_gap(q, v, rows)
            if self.settings.mismatch_compensation:
                res = self.mismatch.held(res)
        elif self.settings.method == "momentum_observer":
            res = self._observer(q, v, tau, rows, dt)
            filter_rate = self.settings.observer_gain_per_s
        else:
            res = self._inverse_dynamics(q, v, tau, rows, dt)
            filter_rate = 2 * math.pi * self.settings.accel_filter_hz
        if self.settings.mismatch_compensation and 0 < dt <= self.settings.max_gap_s:
            g = np.asarray(pin.computeGeneralizedGravity(self.rigid.model, self.rigid.data, q))[rows]
            since = t - (self._t_leg if self._t_leg is not None else t)
            res = self.mismatch.correct(res, g, v[rows], dt, filter_rate, self._in_contact, since)
        self._t_prev = t
        masked = self.limits.near_limit(state.joints.position, self.settings.limit_margin_rad)[3 * li : 3 * li + 3]
        res = np.where(masked, 0.0, res)
        norm = float(np.linalg.norm(res))
        if self.settings.mismatch_compensation and t - self._t_leg < self.settings.mismatch_warmup_s:
            norm = 0.0  # the mismatch fit is warming up: no decision yet (the foot has just lifted)
        self._debounce(t, norm)
        mask = (bool(masked[0]), bool(masked[1]), bool(masked[2]))
        return ContactEstimate(t, self.leg, self._in_contact, norm, res, mask)

    def _momentum(self, q: FloatArray, v: FloatArray, rows: slice) -> FloatArray:
        """The pushing leg's rows of the generalised momentum M(q) q̇."""
        m = np.asarray(pin.crba(self.rigid.model, self.rigid.data, q))  # its upper triangle is M
        m_rows = np.where(self._upper[rows], m[rows], m[:, rows].T)
        return np.asarray(m_rows @ v)

    def _bridge_gap(self, q: FloatArray, v: FloatArray, rows: slice) -> FloatArray:
        """Carry the estimate across a stream gap: the residual keeps its value and the filters
        restart from this sample (observer: p₀ re-based so that r is unchanged)."""
        if self.settings.method == "momentum_observer":
            if self._p0 is not None:
                self._p0 = self._momentum(q, v, rows) - self._integral - self._r / self.settings.observer_gain_per_s
            return self._r
        if self._v_filt is not None:
            self._v_filt = v.copy()
        return self._res_filt

    def _observer(self, q: FloatArray, v: FloatArray, tau: FloatArray, rows: slice, dt: float) -> FloatArray:
        model, data = self.rigid.model, self.rigid.data
        p = self._momentum(q, v, rows)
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


class MismatchModel:
    """What the robot-vs-model mismatch adds to the pushing leg's residual, per joint:
    r̂_j = k_j · g_j(q) + F_j · tanh(q̇_j / v), learned online (a Kalman filter on random-walk
    parameters, its covariance capped at the prior so it cannot wind up without excitation;
    samples far outside the prediction are not learned).
    ``k_j`` absorbs link-mass and motor-constant errors (the residual of a slowly
    moving leg is dominated by gravity), ``F_j`` the joint's Coulomb friction. The regressors pass
    through the same first-order filter as the residual (the observer's K_O), so a friction sign
    flip is predicted with the residual's own lag."""

    def __init__(self, settings: ContactSettings) -> None:
        self.s = settings
        self.theta = np.zeros((3, 2))  # per joint: (gravity scale error, Coulomb friction N·m)
        prior = np.diag([settings.mismatch_gravity_prior**2, settings.mismatch_friction_prior_nm**2])
        self._prior_var = np.diag(prior)  # (2,)
        self._noise_var = settings.mismatch_residual_noise_nm**2
        self.cov = np.repeat(prior[None], 3, axis=0)  # (3, 2, 2)
        self._phi: FloatArray | None = None  # filtered regressors (3, 2)

    def held(self, res: FloatArray) -> FloatArray:
        """The residual minus the mismatch as last explained (nothing filtered or learned)."""
        if self._phi is None:
            return res
        return np.asarray(res - np.einsum("jk,jk->j", self._phi, self.theta))

    def correct(
        self,
        res: FloatArray,
        gravity: FloatArray,
        joint_rates: FloatArray,
        dt: float,
        filter_rate: float,
        in_contact: bool,
        since_lift_s: float,
    ) -> FloatArray:
        """The residual minus the mismatch it explains, after fitting this sample.

        A joint's sample is learned only when its innovation is within ``mismatch_gate_sigma``
        predicted standard deviations (``mismatch_contact_gate_sigma`` while IN_CONTACT): early
        on the prior is wide and a mismatch is learned; once fitted a push is far outside.
        ``since_lift_s`` is the time since the leg was set: nothing is learned in the first
        ``mismatch_settle_s`` (lift-off), the fit is fast until ``mismatch_warmup_s`` and follows
        with ``mismatch_memory_s`` after that (a light object pushed looks like extra friction:
        only a slow fit keeps it apart)."""
        s = self.s
        gate = s.mismatch_contact_gate_sigma if in_contact else s.mismatch_gate_sigma
        raw = np.column_stack([gravity, np.tanh(np.asarray(joint_rates) / s.friction_velocity_rad_s)])
        x_raw = raw
        if self._phi is None:
            self._phi = raw
        else:
            a = 1.0 - math.exp(-filter_rate * dt)
            self._phi = self._phi + a * (raw - self._phi)
        phi = self._phi
        if since_lift_s < s.mismatch_settle_s:
            return self.held(res)
        tau = s.mismatch_warmup_tau_s if since_lift_s < s.mismatch_warmup_s else s.mismatch_memory_s
        # Kalman update of a random-walk parameter per joint (the three joints batched); the
        # covariance never exceeds the prior. The walk is sized so the steady-state fit adapts
        # with time constant ``tau`` (bandwidth² = walk intensity / noise density); the gravity
        # term's per unit of |g_j|.
        walk = self._noise_var * dt * dt / tau**2
        pj = self.cov.copy()
        pj[:, 0, 0] += walk / np.maximum(x_raw[:, 0] ** 2, GRAVITY_REF_NM**2)
        pj[:, 1, 1] += walk
        shrink = np.sqrt(np.minimum(1.0, self._prior_var / pj[:, _DIAG, _DIAG]))  # (3, 2)
        pj *= shrink[:, :, None] * shrink[:, None, :]  # cap the variances at the prior's
        var = self._noise_var + np.einsum("jk,jkl,jl->j", phi, pj, phi)
        innovation = res - np.einsum("jk,jk->j", phi, self.theta)
        self.cov = pj
        learn = innovation * innovation <= gate * gate * var  # else: a contact, do not learn it
        if learn.any():
            gain = np.einsum("jkl,jl->jk", pj, phi) / var[:, None]
            x_p = np.einsum("jk,jkl->jl", phi, pj)
            self.theta[learn] += (gain * innovation[:, None])[learn]
            self.cov[learn] = (pj - gain[:, :, None] * x_p[:, None, :])[learn]
        return self.held(res)


def threshold_from_noise(norms: npt.ArrayLike, settings: ContactSettings) -> float:
    """Calibrated threshold: noise_floor_factor × the 99.9th percentile of free-swing norms."""
    arr = np.asarray(norms, dtype=np.float64)
    arr = arr[np.isfinite(arr)]
    if arr.size < 50:
        raise ValueError(f"calibration needs at least 50 free-swing samples, got {arr.size}")
    floor = float(np.percentile(arr, 99.9))
    return max(settings.noise_floor_factor * floor, settings.min_threshold_nm)

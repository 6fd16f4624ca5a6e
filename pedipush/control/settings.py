"""Configuration of the control section: contact estimation, observation layout, policies."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

Pos = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ContactSettings(_Strict):
    """Residual-torque contact estimation on the pushing leg.

    The estimator runs on the state stream (``rate_hz``; Spot streams 333 Hz), the 50 Hz control
    tick reads its latest decision. Measured in the sim (0.2 N·m torque noise, 1e-4 rad encoder
    noise): at 50 Hz the sampled torque's discretisation error alone gives a 1.9 N·m noise floor,
    at 250 Hz 0.2–0.4 N·m. The momentum observer with K_O = 20/s beat K_O = 50/s (noise floor
    ×2) and the finite-difference residual (floor ≈ 1.8 N·m, misses the light frame): default.

    Calibration (``pedipush calibrate contact``): free swings along push-like paths in the sim
    with the configured noise; ``threshold_nm`` = max(noise_floor_factor × p99.9 of the residual
    norm, min_threshold_nm). ``window_s`` is how long the norm must stay above the threshold.
    """

    method: Literal["momentum_observer", "residual"] = "momentum_observer"
    rate_hz: Annotated[float, Field(gt=0, le=1000)] = 250.0
    #: a longer gap between two states is bridged, not integrated over (the residual is held):
    #: with the end sample's torque standing for the whole gap, a free swing read 2.4 N·m after a
    #: 100 ms gap (55 false contact samples) and 0.42 N·m after 65 ms (a loaded 2-core CI box
    #: streamed one), against 0.15 N·m without gaps (synthetic swing, mismatch compensation on)
    max_gap_s: Pos = 0.03
    threshold_nm: Pos = 0.6  # L2 norm over the pushing leg's three joints (calibrated)
    window_s: NonNeg = 0.02  # sustained above threshold ⇒ IN_CONTACT
    release_s: NonNeg = 0.06  # sustained below threshold × release_ratio ⇒ FREE
    release_ratio: Annotated[float, Field(gt=0, le=1)] = 0.7
    observer_gain_per_s: Pos = 20.0  # momentum observer K_O
    accel_filter_hz: Pos = 20.0  # residual variant: low-pass on finite-difference q̇ and on τ_res
    limit_margin_rad: NonNeg = 0.05  # joints this close to a limit are masked
    noise_floor_factor: Pos = 1.5
    min_threshold_nm: Pos = 0.3
    # Model-mismatch compensation (a real Spot differs from its model; measured on the randomised
    # sim plant, friction 0.5 N·m alone gave 8/8 false-positive swings, motor strength ×0.9 5/8,
    # link masses ×1.1 3/8 at the 0.6 N·m threshold). Per joint of the pushing leg, a recursive
    # least-squares (Kalman) fit of the residual in free motion to [g_j(q), tanh(q̇_j / v)] — a gravity
    # scale error (link masses, motor constant) and Coulomb friction — is subtracted before
    # thresholding; samples far from the fit (a push) are not learned.
    mismatch_compensation: bool = True
    mismatch_memory_s: Pos = 3.0  # once fitted, the fit follows a change with this time constant
    mismatch_settle_s: NonNeg = 0.15  # after lift-off: not learned (ground reaction fading)
    mismatch_warmup_s: NonNeg = 0.6  # until then: fast fit, no contact decision
    mismatch_warmup_tau_s: Pos = 0.05  # fit time constant during the warm-up
    mismatch_residual_noise_nm: Pos = 0.2  # residual noise std per joint (the filter's measurement noise)
    mismatch_gravity_prior: Pos = 0.2  # prior std of the gravity scale error (fraction)
    mismatch_friction_prior_nm: Pos = 1.0  # prior std of the Coulomb friction (N·m)
    friction_velocity_rad_s: Pos = 0.05  # tanh smoothing of sign(q̇)
    mismatch_gate_sigma: Pos = 3.0  # learn a joint's sample only within this many predicted std
    mismatch_contact_gate_sigma: Pos = 1.0  # … while IN_CONTACT (a push is not learned away)


class HeightScanSettings(_Strict):
    """Grid of terrain heights around the body, yaw-aligned with it (Isaac Lab layout).

    Points run x-major: for each x in [-length/2 .. length/2] (back to front), every y from
    left (+) to right (-). Value = body_z − terrain_z − offset_m, clipped to ±clip_m.
    """

    length_m: Pos = 1.6
    width_m: Pos = 1.0
    resolution_m: Pos = 0.1
    center_offset_x_m: float = 0.0
    offset_m: float = 0.5
    clip_m: Pos = 1.0

    @property
    def shape(self) -> tuple[int, int]:
        nx = round(self.length_m / self.resolution_m) + 1
        ny = round(self.width_m / self.resolution_m) + 1
        return nx, ny

    @property
    def num_points(self) -> int:
        nx, ny = self.shape
        return nx * ny

    def grid_xy(self) -> np.ndarray:
        """(N, 2) grid points in the yaw-aligned body frame, in observation order."""
        nx, ny = self.shape
        xs = np.linspace(-self.length_m / 2, self.length_m / 2, nx) + self.center_offset_x_m
        ys = np.linspace(self.width_m / 2, -self.width_m / 2, ny)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        return np.column_stack([gx.ravel(), gy.ravel()])


class ModelBasedSettings(_Strict):
    """Tripod whole-body controller (no training)."""

    kp_stance: Pos = 200.0
    kd_stance: Pos = 4.0
    kp_swing: Pos = 150.0
    kd_swing: Pos = 3.0
    com_margin_m: Annotated[float, Field(gt=0, le=0.12)] = 0.07  # inside the support triangle
    shift_time_s: Pos = 0.8  # body shift before the load ramp
    load_ramp_s: Pos = 0.4  # lifting foot load ramped off (and back on after touchdown)
    lift_height_m: Pos = 0.06  # swing apex above the rest foot when lifting / lowering
    lift_time_s: Pos = 0.5
    return_clearance_m: NonNeg = 0.04  # RETURN: rise this much, go back level, then descend
    max_foot_speed_m_s: Pos = 0.4
    abort_tilt_deg: Pos = 8.0  # body tilt beyond this in a tripod phase: put the foot back down
    max_joint_speed_rad_s: Pos = 3.0  # position-command rate limit
    min_reach_m: Pos = 0.18  # swing-foot targets are clamped to this shell around the hip
    max_reach_m: Pos = 0.62
    ik_damping: Pos = 0.02
    ik_iterations: Annotated[int, Field(ge=1, le=20)] = 3
    friction: Pos = 0.6  # stance-foot friction cone μ for the force QP
    min_normal_force_n: NonNeg = 8.0
    com_kp: NonNeg = 60.0  # 1/s² CoM feedback (QP wrench)
    com_kd: NonNeg = 12.0
    attitude_kp: NonNeg = 80.0
    attitude_kd: NonNeg = 10.0
    body_yaw_gain: NonNeg = 0.6  # rad of body yaw per metre of lateral foot offset
    max_body_yaw_rad: NonNeg = 0.15
    body_height_m: Pos = 0.46


#: The policy trained by ``pedipush train-policy`` and shipped in the repo (configs/policies/).
SHIPPED_POLICY = Path(__file__).resolve().parents[2] / "configs" / "policies" / "pedipulation.onnx"


class LearnedSettings(_Strict):
    """A learned policy file (TorchScript ``.pt`` or ONNX ``.onnx``) plus a YAML sidecar."""

    policy_path: Path | None = SHIPPED_POLICY
    sidecar_path: Path | None = None  # default: policy_path with suffix .yaml
    torch_threads: Annotated[int, Field(ge=1)] = 1


class ControlSettings(_Strict):
    """The ``control`` section of PedipushConfig."""

    policy: Literal["model_based", "learned"] = "model_based"
    pushing_leg_default: Literal["fl", "fr"] = "fr"
    contact: ContactSettings = ContactSettings()
    height_scan: HeightScanSettings = HeightScanSettings()
    model_based: ModelBasedSettings = ModelBasedSettings()
    learned: LearnedSettings = LearnedSettings()

    @model_validator(mode="after")
    def _learned_needs_file(self) -> ControlSettings:
        if self.policy == "learned" and self.learned.policy_path is None:
            raise ValueError("policy 'learned' needs control.learned.policy_path")
        return self

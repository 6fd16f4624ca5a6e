"""LearnedPedipulator: a TorchScript/ONNX policy with a YAML sidecar, guarded at the output."""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from hal.types import JOINT_NAMES, NUM_JOINTS, FloatArray, JointCommand
from pedipush.config import ConfigError, RobotConfig, read_yaml, validate_model
from pedipush.control.model_based import smoothstep
from pedipush.control.observation import OBS_TERMS, Observation
from pedipush.control.pedipulator import JointLimits
from pedipush.control.settings import LearnedSettings

log = logging.getLogger(__name__)

#: A learned policy reports no phases; its foot target carries the timing of the expert it
#: imitates instead. From the tripod request the target is the rest foot while the expert shifts
#: the body and unloads the leg (LIFT_START_S = shift 0.8 s + unload 0.4 s), then rises
#: LIFT_HEIGHT_M along the expert's smoothstep in LIFT_TIME_S, then holds the lift point
#: (``lift_cue``; training holds it until 1.8–2.3 s). The contact estimator watches the leg once
#: the robot reports that foot off the ground after LIFT_START_S (runtime/control_task.py). The
#: policy is taken as lifted and ready for a moving foot target after READY_AFTER_S, and as back
#: on four feet STANDING_AFTER_S after the request clears (training leaves ≥ 3.5 s for the
#: put-down). The lift constants are the defaults of control.model_based (shift_time_s,
#: load_ramp_s, lift_time_s, lift_height_m) and of the training preset's commands; a test keeps
#: them equal.
#: On entering joint control (after a walk) it stands on four legs this long before a tripod
#: request reaches it: its training episodes start with 0.2–1.0 s of standing.
STAND_FIRST_S = 0.6
LIFT_START_S = 1.2
LIFT_TIME_S = 0.5
LIFT_HEIGHT_M = 0.06
READY_AFTER_S = 1.9
STANDING_AFTER_S = 3.5


def lift_cue(rest: FloatArray, elapsed_s: float, start_s: float = LIFT_START_S, lift_time_s: float = LIFT_TIME_S,
             height_m: float = LIFT_HEIGHT_M) -> FloatArray:  # fmt: skip
    """A phase-less policy's foot target ``elapsed_s`` after the tripod request: ``rest`` (the
    foot where it stood), raised by ``height_m`` along a smoothstep from ``start_s`` on."""
    return np.asarray(rest, dtype=np.float64) + np.array(
        [0.0, 0.0, height_m * smoothstep((elapsed_s - start_s) / lift_time_s)]
    )


_JOINT_TERMS = ("joint_pos", "joint_vel", "last_action")


def spot_joint_name(name: str) -> str:
    """Accept "fl.hx", "fl_hx", "fl_hx_joint", "front_left_hip_x" spellings → "fl.hx"."""
    n = name.strip().lower().removesuffix("_joint").replace("_", ".")
    long = {"front.left.": "fl.", "front.right.": "fr.", "rear.left.": "hl.", "rear.right.": "hr.",
            "hind.left.": "hl.", "hind.right.": "hr."}  # fmt: skip
    for k, v in long.items():
        if n.startswith(k):
            n = v + n[len(k) :]
    n = n.replace("hip.x", "hx").replace("hip.y", "hy").replace("knee", "kn")
    if n not in JOINT_NAMES:
        raise ValueError(f"unknown joint name {name!r}")
    return n


class PolicySidecar(BaseModel):
    """The YAML file next to a policy: how to feed it and how to read its actions."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: Literal["torchscript", "onnx"] | None = None  # None: from the file suffix
    observation_terms: list[str] = Field(default_factory=lambda: list(OBS_TERMS))
    observation_scales: dict[str, float] = Field(default_factory=dict)
    observation_clip: Annotated[float, Field(gt=0)] = 100.0
    height_scan_points: Annotated[int, Field(ge=0)] | None = None  # must match control.height_scan
    joint_order: list[str]  # the policy's joint order (Isaac Lab groups by joint type)
    default_pose: list[float]  # in the policy's joint order
    action_scale: Annotated[float, Field(gt=0)] = 0.5
    action_clip: Annotated[float, Field(gt=0)] = 100.0
    kp: float | list[float] = 60.0  # scalar or per joint in the policy's order
    kd: float | list[float] = 1.5
    control_rate_hz: Annotated[float, Field(gt=0)] = 50.0

    @model_validator(mode="after")
    def _check(self) -> PolicySidecar:
        for t in self.observation_terms:
            if t not in OBS_TERMS:
                raise ValueError(f"unknown observation term {t!r}; known: {list(OBS_TERMS)}")
        for t in self.observation_scales:
            if t not in OBS_TERMS:
                raise ValueError(f"observation_scales: unknown term {t!r}")
        names = [spot_joint_name(n) for n in self.joint_order]
        if sorted(names) != sorted(JOINT_NAMES):
            raise ValueError(f"joint_order must be a permutation of Spot's 12 joints, got {names}")
        for key in ("default_pose", "kp", "kd"):
            v = getattr(self, key)
            if isinstance(v, list) and len(v) != NUM_JOINTS:
                raise ValueError(f"{key} must have {NUM_JOINTS} values, got {len(v)}")
        return self

    def policy_to_spot(self) -> np.ndarray:
        """Index array p with spot_vec = policy_vec[p] (p[i] = policy index of Spot joint i)."""
        names = [spot_joint_name(n) for n in self.joint_order]
        return np.array([names.index(j) for j in JOINT_NAMES])


def load_sidecar(path: Path | str) -> PolicySidecar:
    return validate_model(PolicySidecar, read_yaml(path), str(path))


def _load_network(path: Path, fmt: str, threads: int) -> Callable[[FloatArray], FloatArray]:
    if fmt == "torchscript":
        import torch

        torch.set_num_threads(threads)
        module = torch.jit.load(str(path), map_location="cpu")
        module.eval()

        def run_torch(x: FloatArray) -> FloatArray:
            with torch.inference_mode():
                y = module(torch.from_numpy(x.astype(np.float32)).unsqueeze(0))
            return np.asarray(y.squeeze(0).numpy(), dtype=np.float64)

        return run_torch
    try:
        import onnxruntime as ort
    except ImportError as e:
        raise ConfigError(str(path), "format", "ONNX policies need onnxruntime (pip install onnxruntime)") from e
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    in_name = sess.get_inputs()[0].name

    def run_onnx(x: FloatArray) -> FloatArray:
        out: Any = sess.run(None, {in_name: x.astype(np.float32)[None, :]})[0]
        return np.asarray(out, dtype=np.float64).reshape(-1)

    return run_onnx


class PolicyIO:
    """One sidecar's packing: Spot ↔ policy joint order, the network input, the action decoding.

    Used by :class:`LearnedPedipulator` at run time and by the trainer, so the two cannot drift.
    """

    def __init__(self, sidecar: PolicySidecar) -> None:
        self.sidecar = sidecar
        self.p2s = sidecar.policy_to_spot()  # spot = policy[p2s]
        self.s2p = np.argsort(self.p2s)  # policy = spot[s2p]
        self.default_spot = np.asarray(sidecar.default_pose, dtype=np.float64)[self.p2s]
        self._default_policy = self.default_spot[self.s2p]
        # (term, its scale) in the sidecar's order; the names were validated with the sidecar
        self._terms = [(t, float(sidecar.observation_scales.get(t, 1.0))) for t in sidecar.observation_terms]

    def per_joint(self, v: float | list[float]) -> FloatArray:
        """A scalar or a policy-order list of gains as a Spot-order array."""
        if isinstance(v, list):
            return np.asarray(v, dtype=np.float64)[self.p2s]
        return np.full(NUM_JOINTS, float(v))

    def observation_vector(self, obs: Observation, last_action: FloatArray) -> FloatArray:
        """The network input: sidecar terms, Spot → policy joint order, scaled and clipped.

        ``last_action`` is the previous network output in the policy's order."""
        parts = []
        for t, scale in self._terms:
            if t == "last_action":
                v = last_action
            elif t == "joint_pos":
                v = obs.joint_pos[self.s2p] - self._default_policy
            elif t in _JOINT_TERMS:
                v = getattr(obs, t)[self.s2p]
            else:
                v = getattr(obs, t)
            parts.append(v * scale if scale != 1.0 else v)
        x = np.concatenate(parts)  # a new array: clipped in place
        lim = self.sidecar.observation_clip
        return np.minimum(np.maximum(x, -lim, out=x), lim, out=x)

    def joint_targets(self, action: FloatArray) -> FloatArray:
        """Spot-order position targets of a policy-order action (before joint-limit clamping)."""
        lim = self.sidecar.action_clip
        a = np.minimum(np.maximum(action, -lim), lim)
        return np.asarray(self.default_spot + self.sidecar.action_scale * a[self.p2s])

    def action_of_targets(self, q_spot: FloatArray) -> FloatArray:
        """Inverse of :meth:`joint_targets`: the policy-order action that commands ``q_spot``."""
        return np.asarray((np.asarray(q_spot) - self.default_spot)[self.s2p] / self.sidecar.action_scale)


class LearnedPedipulator:
    """Runs a learned pedipulation policy; NaN or wrong-shaped output → safe stand."""

    def __init__(
        self,
        settings: LearnedSettings,
        robot: RobotConfig,
        height_scan_points: int,
        control_rate_hz: float | None = None,
    ) -> None:
        if settings.policy_path is None:
            raise ConfigError("control.learned", "policy_path", "no policy file configured")
        path = Path(settings.policy_path)
        if not path.is_file():
            raise ConfigError(str(path), "", "policy file not found")
        side_path = Path(settings.sidecar_path) if settings.sidecar_path else path.with_suffix(".yaml")
        self.sidecar = load_sidecar(side_path)
        sc = self.sidecar
        if "height_scan" in sc.observation_terms and sc.height_scan_points not in (None, height_scan_points):
            raise ConfigError(
                str(side_path),
                "height_scan_points",
                f"policy expects {sc.height_scan_points} scan points, config gives {height_scan_points}",
            )
        if control_rate_hz is not None and abs(control_rate_hz - sc.control_rate_hz) > 1e-6:
            raise ConfigError(
                str(side_path),
                "control_rate_hz",
                f"policy runs at {sc.control_rate_hz} Hz, runtime control rate is {control_rate_hz} Hz",
            )
        fmt = sc.format or ("onnx" if path.suffix == ".onnx" else "torchscript")
        self._net = _load_network(path, fmt, settings.torch_threads)
        self.limits = JointLimits(robot)
        self.io = PolicyIO(sc)
        self.default_spot = self.io.default_spot
        self.kp_spot = self.io.per_joint(sc.kp)
        self.kd_spot = self.io.per_joint(sc.kd)
        self.last_action = np.zeros(NUM_JOINTS)  # policy order
        self.guard_trips = 0

    def reset(self) -> None:
        self.last_action = np.zeros(NUM_JOINTS)

    def observation_vector(self, obs: Observation) -> FloatArray:
        """The network input for ``obs`` (see :meth:`PolicyIO.observation_vector`)."""
        return self.io.observation_vector(obs, self.last_action)

    def act(self, observation: Observation) -> JointCommand:
        x = self.observation_vector(observation)
        stamp = observation.state.stamp_s
        if not np.isfinite(x).all():
            return self._trip(stamp, "non-finite observation")
        y = self._net(x)
        if y.shape != (NUM_JOINTS,):
            return self._trip(stamp, f"policy output shape {y.shape}, expected ({NUM_JOINTS},)")
        if not np.isfinite(y).all():
            return self._trip(stamp, "non-finite policy output")
        lim = self.sidecar.action_clip
        a = np.minimum(np.maximum(y, -lim, out=y), lim, out=y)  # y is this tick's own array
        self.last_action = a
        q_target = self.limits.clamp_position(self.io.joint_targets(a))
        return JointCommand(
            position=q_target, velocity=np.zeros(NUM_JOINTS), load=np.zeros(NUM_JOINTS),
            kp=self.kp_spot, kd=self.kd_spot, stamp_s=stamp,
        )  # fmt: skip

    def _trip(self, stamp: float, why: str) -> JointCommand:
        self.guard_trips += 1
        log.warning("learned policy guard: %s → safe stand", why)
        self.last_action = np.zeros(NUM_JOINTS)
        return self.limits.stand_command(stamp)

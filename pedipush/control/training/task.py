"""The pedipulation training task over a batch of physics envs: commands, observations, rewards."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from hal.types import LEG_NAMES, NUM_JOINTS, FloatArray, RobotState
from pedipush.config import RobotConfig
from pedipush.control.learned import PolicyIO
from pedipush.control.model_based import ModelBasedPedipulator
from pedipush.control.observation import Observation, ObservationBuilder, TerrainHeight
from pedipush.control.pedipulator import JointLimits
from pedipush.control.rigid_body import RigidBodyModel
from pedipush.control.settings import ControlSettings
from pedipush.control.training.commands import CommandSchedule, sample_schedule
from pedipush.control.training.expert import expert_action
from pedipush.control.training.presets import TrainingPreset
from pedipush.control.training.rewards import RewardInputs, step_reward

log = logging.getLogger(__name__)


class Terrain(Protocol):
    def heights(self, xy: FloatArray) -> FloatArray: ...


class StepOutcome(Protocol):
    terminated: np.ndarray
    torque: FloatArray


class PedipulationPhysics(Protocol):
    """What the trainer needs from a physics backend (sim_backend.training_env implements it)."""

    num_envs: int
    control_dt_s: float

    def reset(self, i: int) -> None: ...

    def step(self, position: FloatArray, velocity: FloatArray, load: FloatArray, kp: FloatArray,
             kd: FloatArray) -> StepOutcome: ...  # fmt: skip

    def state(self, i: int) -> RobotState: ...

    def foot_positions(self, i: int) -> FloatArray: ...

    def terrain(self, i: int) -> Terrain: ...

    def set_disturbed_leg(self, i: int, leg: str | None) -> None: ...


@dataclass
class StepInfo:
    """Per-env results of one task step."""

    reward: FloatArray
    terminated: np.ndarray
    timeout: np.ndarray
    tracking_err_m: FloatArray  # NaN where no leg is commanded past its lift wait
    terms: dict[str, float]  # batch-mean reward terms


class PedipulationTask:
    """Commands, observations (the policy's sidecar packing), expert labels and rewards."""

    def __init__(self, physics: PedipulationPhysics, io: PolicyIO, preset: TrainingPreset,
                 control: ControlSettings, robot: RobotConfig, seed: int = 0) -> None:  # fmt: skip
        self.phys = physics
        self.io = io
        self.p = preset
        self.n = physics.num_envs
        self.dt = physics.control_dt_s
        self.rng = np.random.default_rng(seed)
        self.limits = JointLimits(robot)
        self.kp = np.full(NUM_JOINTS, preset.kp)
        self.kd = np.full(NUM_JOINTS, preset.kd)
        self.max_steps = round(preset.commands.episode_s / self.dt)
        self.builders = [ObservationBuilder(control.height_scan) for _ in range(self.n)]
        rb = RigidBodyModel()
        self.experts = [ModelBasedPedipulator(control.model_based, robot, rb) for _ in range(self.n)]
        self.schedules: list[CommandSchedule] = []
        self.last_action = np.zeros((self.n, NUM_JOINTS))
        self.prev_qd = np.zeros((self.n, NUM_JOINTS))
        self.steps = np.zeros(self.n, dtype=np.int64)
        self.obs_list: list[Observation] = []
        self.states: list[RobotState] = []
        for i in range(self.n):
            self.schedules.append(self._new_episode(i, reset_physics=False))
        self._observe()

    @property
    def obs_dim(self) -> int:
        return int(self.obs_matrix().shape[1])

    def _new_episode(self, i: int, reset_physics: bool = True) -> CommandSchedule:
        if reset_physics:
            self.phys.reset(i)
        terrain = self.phys.terrain(i)
        heights: TerrainHeight = terrain.heights
        self.builders[i].set_terrain(heights)
        self.experts[i].reset()
        self.last_action[i] = 0.0
        self.prev_qd[i] = 0.0
        self.steps[i] = 0
        self.phys.set_disturbed_leg(i, None)
        return sample_schedule(self.rng, self.phys.foot_positions(i), heights, self.p.commands)

    def command(self, i: int) -> tuple[str | None, FloatArray | None]:
        return self.schedules[i].at(self.steps[i] * self.dt)

    def _observe(self) -> None:
        self.states = [self.phys.state(i) for i in range(self.n)]
        self.obs_list = []
        for i in range(self.n):
            leg, target = self.command(i)
            self.obs_list.append(self.builders[i].build(self.states[i], target, leg))

    def obs_matrix(self) -> FloatArray:
        """(N, obs_dim) network inputs in the sidecar's packing."""
        return np.stack([self.io.observation_vector(o, self.last_action[i]) for i, o in enumerate(self.obs_list)])

    def expert_actions(self) -> FloatArray:
        """(N, 12) policy-order actions of the model-based expert on the current observations."""
        out = np.empty((self.n, NUM_JOINTS))
        for i, o in enumerate(self.obs_list):
            cmd = self.experts[i].act(o)
            st = self.states[i]
            out[i] = expert_action(self.io, cmd, st.joints.position, st.joints.velocity, self.kp, self.kd)
        return out

    def expert_phases(self) -> list[str]:
        """Each env's expert phase (after ``expert_actions`` on the current observations)."""
        return [e.phase.value for e in self.experts]

    def step(self, actions: FloatArray) -> StepInfo:
        """Apply (N, 12) policy-order actions for one control period; auto-resets finished envs."""
        a = np.clip(actions, -self.io.sidecar.action_clip, self.io.sidecar.action_clip)
        q_target = np.stack([self.limits.clamp_position(self.io.joint_targets(a[i])) for i in range(self.n)])
        for i in range(self.n):
            leg, _ = self.command(i)
            self.phys.set_disturbed_leg(i, leg)
        zero = np.zeros((self.n, NUM_JOINTS))
        out = self.phys.step(q_target, zero, zero, self.kp, self.kd)
        self.steps += 1
        timeout = self.steps >= self.max_steps
        terminated = np.asarray(out.terminated, dtype=bool)
        rewards = np.zeros(self.n)
        track = np.full(self.n, np.nan)
        sums: dict[str, float] = {}
        new_states = [self.phys.state(i) for i in range(self.n)]
        for i in range(self.n):
            st = new_states[i]
            leg, target = self.command(i)
            foot = np.zeros(3)
            if leg is not None and target is not None:
                foot = self.phys.foot_positions(i)[LEG_NAMES.index(leg)]
                if self.steps[i] * self.dt - self.schedules[i].t_on_s > self.schedules[i].lifted_s:
                    track[i] = float(np.linalg.norm(foot - target))
            qd = st.joints.velocity
            g_z = float((st.body.rotation().T @ np.array([0.0, 0.0, -1.0]))[2])
            r, terms = step_reward(
                RewardInputs(foot, target, st.joints.position, self.io.default_spot,
                             (qd - self.prev_qd[i]) / self.dt, out.torque[i], a[i], self.last_action[i],
                             g_z, bool(terminated[i])),
                self.p.rewards, self.dt,
            )  # fmt: skip
            rewards[i] = r
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + v / self.n
            self.prev_qd[i] = qd
        self.last_action = a.copy()
        done = terminated | timeout
        for idx in np.flatnonzero(done).tolist():
            self.schedules[idx] = self._new_episode(idx)
        self._observe()
        return StepInfo(rewards, terminated, timeout & ~terminated, track, sums)

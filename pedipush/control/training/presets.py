"""Training presets (``pedipush train-policy --preset``): cpu-small for a laptop, full for a GPU box."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from pedipush.control.learned import LIFT_HEIGHT_M, LIFT_START_S, LIFT_TIME_S

Pos = Annotated[float, Field(gt=0)]
PosInt = Annotated[int, Field(ge=1)]
NonNegInt = Annotated[int, Field(ge=0)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CommandSettings(_Strict):
    """Foot-command episodes: stand-only, or lift one front leg and follow a target path."""

    episode_s: Pos = 13.0
    stand_fraction: Annotated[float, Field(ge=0, le=1)] = 0.15  # both flags 0 all episode
    sweep_fraction: Annotated[float, Field(ge=0, le=1)] = 0.5  # of push episodes: the bench's sweep
    inward_sweep_fraction: Annotated[float, Field(ge=0, le=1)] = 0.0  # of the sweeps: towards the midline
    flag_on_s: tuple[float, float] = (0.2, 1.0)  # flags set after this long on four legs
    lift_wait_s: tuple[float, float] = (1.8, 2.3)  # the path starts this long after the request
    lift_start_s: Pos = LIFT_START_S  # target = rest foot this long, then rises (the expert's lift)
    lift_time_s: Pos = LIFT_TIME_S
    target_speed_m_s: tuple[float, float] = (0.1, 0.25)
    waypoints: tuple[int, int] = (2, 4)
    waypoint_ahead_m: tuple[float, float] = (0.0, 0.4)  # random waypoints: this far ahead of the rest foot
    waypoint_height_m: tuple[float, float] = (0.06, 0.25)  # and this high above the terrain under them
    hold_s: tuple[float, float] = (0.2, 0.8)
    stand_after_s: Pos = 3.5  # flags cleared at least this long before the episode ends
    lift_height_m: Pos = LIFT_HEIGHT_M  # above the rest foot (the model-based controller's lift)
    push_height_m: Pos = 0.07  # foot centre above the tread in a sweep
    sweep_length_m: tuple[float, float] = (0.2, 0.3)
    sweep_speed_m_s: tuple[float, float] = (0.1, 0.2)


class RewardSettings(_Strict):
    """Per-second reward weights (multiplied by the control period)."""

    tracking: float = 15.0  # exp(−‖p_foot − p_target‖ / tracking_sigma_m) while a leg is commanded
    tracking_sigma_m: Pos = 0.05
    standing: float = 5.0  # exp(−‖q − q_default‖² / standing_sigma) with both flags 0
    standing_sigma_rad2: Pos = 0.25
    upright: float = 2.0  # projected gravity z (−1 = level)
    torque: float = -2e-4  # Σ τ²
    joint_acc: float = -2.5e-7  # Σ q̈²
    action_rate: float = -0.1  # Σ (a_t − a_{t−1})²
    termination: float = -50.0  # once, on body contact or tilt


class EnvPreset(_Strict):
    """Physics side (sim_backend.training_env.TrainingEnvSettings fields that presets change)."""

    num_envs: PosInt = 8
    foot_force_max_n: Annotated[float, Field(ge=0)] = 50.0
    stairs_fraction: Annotated[float, Field(ge=0, le=1)] = 0.6
    #: of the stair episodes, the share that starts standing on the staircase (body pitched, feet
    #: on different treads: the loop's stances between pushes) instead of in front of it
    on_stairs_fraction: Annotated[float, Field(ge=0, le=1)] = 0.0
    on_stairs_front_m: tuple[float, float] = (-0.05, 0.4)  # the front feet this far past the first riser


class BCSettings(_Strict):
    """Behaviour cloning + DAgger from ModelBasedPedipulator on the same observations.

    Round 0: the expert drives with DART noise on the executed action (labels stay clean), so
    the data already covers states off the expert's own path; later rounds: at each step the
    student's action is executed w.p. 1 − β, and every step is labelled by the expert (DAgger)."""

    rounds: PosInt = 5
    steps_per_round: PosInt = 800  # control steps per env and round
    beta: tuple[float, ...] = (1.0, 0.5, 0.3, 0.15, 0.0)  # expert-driven fraction (last repeats)
    dart_noise: Annotated[float, Field(ge=0)] = 0.03  # std of the noise on expert-executed actions
    epochs: PosInt = 20
    batch_size: PosInt = 512
    learning_rate: Pos = 1e-3
    weight_decay: Annotated[float, Field(ge=0)] = 1e-5
    min_obs_std: Pos = 0.05  # floor of the normaliser's std (near-constant inputs, e.g. a flat scan)
    expert_force_max_n: Annotated[float, Field(ge=0)] = 30.0  # disturbances while collecting
    #: loss weight of samples by the expert's phase (others 1): the lift-off and the put-down after
    #: a release are short, timed sequences the student sees rarely and, driving, drifts off first
    #: (unweighted, it lifted only once the target moved and fell putting the foot down)
    phase_weights: dict[str, Annotated[float, Field(gt=0)]] = {
        "lift": 3.0, "return": 3.0, "lower": 3.0, "load": 3.0, "unshift": 3.0,
    }  # fmt: skip


class PPOSettings(_Strict):
    """PPO fine-tuning with rsl-rl-lib (its OnPolicyRunner) after the warm start."""

    iterations: NonNegInt = 10
    steps_per_env: PosInt = 48
    learning_rate: Pos = 1e-4
    init_std: Pos = 0.05  # small: keep the cloned behaviour, explore around it
    entropy_coef: Annotated[float, Field(ge=0)] = 0.0
    num_learning_epochs: PosInt = 4
    num_mini_batches: PosInt = 4
    gamma: Annotated[float, Field(gt=0, le=1)] = 0.99
    lam: Annotated[float, Field(gt=0, le=1)] = 0.95
    desired_kl: Pos = 0.005
    clip_param: Pos = 0.2
    save_interval: PosInt = 5


class TrainingPreset(_Strict):
    """Everything that defines one training run (written next to the exported policy)."""

    name: str
    seed: int = 0
    hidden_dims: tuple[int, ...] = (256, 128, 128)
    activation: Literal["elu", "relu", "tanh"] = "elu"
    action_scale: Pos = 0.5
    kp: Pos = 200.0  # the policy's joint PD gains (the model-based stance gains)
    kd: Pos = 4.0
    torch_threads: PosInt = 1
    env: EnvPreset = EnvPreset()
    commands: CommandSettings = CommandSettings()
    rewards: RewardSettings = RewardSettings()
    bc: BCSettings = BCSettings()
    ppo: PPOSettings = PPOSettings()


PRESETS: dict[str, TrainingPreset] = {
    # this machine: ~35 min on one core of an idle 2-core CPU; BC/DAgger does the work
    # (10 rounds × 40 000 labelled steps; 32 000 steps in all left the student falling). β stays
    # ≥ 0.1: in rounds driven by the student alone the expert's phase clock runs off the robot's
    # state, its labels turn inconsistent (fit error ×3–5) and the next student falls more often.
    # Half the stair episodes start standing on the stairs (the loop's stances), 30 % of the
    # sweeps go inward, and waypoints stay within 0.3 m ahead and 0.06–0.15 m above the terrain
    # (higher targets tip the expert over from stances on the stairs: 9 of 20 episodes at 0 N
    # without the box, 3 of 17 with it; docs/results/learned-policy, session 22)
    "cpu-small": TrainingPreset(
        name="cpu-small",
        env=EnvPreset(num_envs=16, on_stairs_fraction=0.5),
        commands=CommandSettings(
            inward_sweep_fraction=0.3, waypoint_ahead_m=(0.0, 0.3), waypoint_height_m=(0.06, 0.15)
        ),
        bc=BCSettings(rounds=10, steps_per_round=2500, beta=(1.0, 0.8, 0.6, 0.4, 0.3, 0.2, 0.15, 0.1)),
    ),
    # the method's scale on a GPU box with many cores (Isaac Lab practice: ~400 M env steps)
    "full": TrainingPreset(
        name="full",
        hidden_dims=(512, 256, 128),
        env=EnvPreset(num_envs=64),
        bc=BCSettings(rounds=10, steps_per_round=2600, epochs=30, batch_size=4096),
        ppo=PPOSettings(
            iterations=20000,
            steps_per_env=24,
            learning_rate=1e-3,
            init_std=0.3,
            entropy_coef=0.005,
            num_learning_epochs=5,
            desired_kl=0.01,
            save_interval=200,
        ),
    ),
}

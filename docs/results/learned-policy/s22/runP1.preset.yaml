name: cpu-small
seed: 0
hidden_dims:
- 256
- 128
- 128
activation: elu
action_scale: 0.5
kp: 200.0
kd: 4.0
torch_threads: 1
env:
  num_envs: 16
  foot_force_max_n: 50.0
  stairs_fraction: 0.6
  on_stairs_fraction: 0.0
  on_stairs_front_m:
  - -0.05
  - 0.4
commands:
  episode_s: 13.0
  stand_fraction: 0.15
  sweep_fraction: 0.5
  inward_sweep_fraction: 0.3
  flag_on_s:
  - 0.2
  - 1.0
  lift_wait_s:
  - 1.8
  - 2.3
  lift_start_s: 1.2
  lift_time_s: 0.5
  target_speed_m_s:
  - 0.1
  - 0.25
  waypoints:
  - 2
  - 4
  hold_s:
  - 0.2
  - 0.8
  stand_after_s: 3.5
  lift_height_m: 0.06
  push_height_m: 0.07
  sweep_length_m:
  - 0.2
  - 0.3
  sweep_speed_m_s:
  - 0.1
  - 0.2
rewards:
  tracking: 15.0
  tracking_sigma_m: 0.05
  standing: 5.0
  standing_sigma_rad2: 0.25
  upright: 2.0
  torque: -0.0002
  joint_acc: -2.5e-07
  action_rate: -0.1
  termination: -50.0
bc:
  rounds: 10
  steps_per_round: 2500
  beta:
  - 1.0
  - 0.8
  - 0.6
  - 0.4
  - 0.3
  - 0.2
  - 0.15
  - 0.1
  dart_noise: 0.03
  epochs: 20
  batch_size: 512
  learning_rate: 0.001
  weight_decay: 1.0e-05
  min_obs_std: 0.05
  expert_force_max_n: 30.0
  phase_weights:
    lift: 3.0
    return: 3.0
    lower: 3.0
    load: 3.0
    unshift: 3.0
ppo:
  iterations: 10
  steps_per_env: 48
  learning_rate: 0.0001
  init_std: 0.05
  entropy_coef: 0.0
  num_learning_epochs: 4
  num_mini_batches: 4
  gamma: 0.99
  lam: 0.95
  desired_kl: 0.005
  clip_param: 0.2
  save_interval: 5

# Walled staircase (both sides), 5 steps: a cardboard box and a paint can.
name: walled-box-can
seed: 11
staircase:
  steps: 5
  rise_m: 0.18
  run_m: 0.29
  width_m: 1.10
  sides: walled
  wall_height_m: 0.9
  origin: [1.2, 0.0, 0.0]
  top_landing_m: 0.8
objects:
  - kind: can
    radius_m: 0.085
    height_m: 0.19
    mass_kg: 2.0
    friction: 0.5
    step: 1
    lateral_m: 0.10
  - kind: box
    size_m: [0.22, 0.28, 0.18]
    mass_kg: 1.2
    friction: 0.5
    step: 2
    lateral_m: -0.10
randomize:
  lateral_m: 0.03
  yaw_rad: 0.10
  mass_scale: [0.9, 1.1]

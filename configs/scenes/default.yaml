# Default dry-run scene: one cardboard box in the climbing path on tread 1 of an open staircase.
name: default
seed: 1
staircase:
  steps: 4
  rise_m: 0.17
  run_m: 0.30
  width_m: 1.20
  sides: open
  origin: [1.2, 0.0, 0.0]
  top_landing_m: 0.8
objects:
  - kind: box
    size_m: [0.22, 0.26, 0.20]
    mass_kg: 1.5
    friction: 0.5
    step: 1
    lateral_m: 0.05
robot:
  start: [0.3, 0.0, 0.0]

# Wide staircase open on both sides, 3 shallow steps: a weighted crate (objects pushed off an edge fall).
name: open-crate
seed: 21
staircase:
  steps: 3
  rise_m: 0.15
  run_m: 0.34
  width_m: 1.60
  sides: open
  origin: [1.3, 0.0, 0.0]
  top_landing_m: 1.0
objects:
  - kind: crate
    size_m: [0.30, 0.40, 0.25]
    mass_kg: 6.0
    friction: 0.45
    step: 1
    lateral_m: 0.05
randomize:
  lateral_m: 0.03
  friction: [0.4, 0.5]

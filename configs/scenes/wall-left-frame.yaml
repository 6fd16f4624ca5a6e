# One wall on the left, 6 steps: a light hollow metal frame (small contact forces, the paper's hard case).
name: wall-left-frame
seed: 31
staircase:
  steps: 6
  rise_m: 0.17
  run_m: 0.27
  width_m: 1.00
  sides: wall_left
  wall_height_m: 1.0
  origin: [1.2, 0.0, 0.0]
  top_landing_m: 0.8
objects:
  - kind: frame
    size_m: [0.22, 0.35, 0.22]
    mass_kg: 0.8
    friction: 0.4
    step: 1
    lateral_m: -0.05

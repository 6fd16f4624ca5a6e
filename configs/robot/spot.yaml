# Spot leg constants (public facts: Spot SDK docs, MuJoCo Menagerie, spot_ros2 URDF; see shared/REFERENCE.md).
joint_names: [fl.hx, fl.hy, fl.kn, fr.hx, fr.hy, fr.kn, hl.hx, hl.hy, hl.kn, hr.hx, hr.hy, hr.kn]
standing_pose: {hx: 0.0, hy: 1.04, kn: -1.8}     # rad, per leg; body ≈ 0.46 m above ground
# Default joint gains for standing and pedipulation in the sim. The SDK example gains
# (hx 624/5.2, hy 936/5.2, kn 286/2.04) are stiffer than what held a tripod stance in the
# prototype (kp 600 fell; kp 100-300 worked), so the defaults are softer.
kp: {hx: 200.0, hy: 250.0, kn: 200.0}            # N·m/rad
kd: {hx: 4.0, hy: 4.0, kn: 2.0}                  # N·m·s/rad
joint_limits:
  hx: {lower: -0.785, upper: 0.785}
  hy: {lower: -0.899, upper: 2.295}
  kn: {lower: -2.793, upper: -0.255}
torque_limits: {hx: 45.0, hy: 45.0}              # N·m
knee_torque_table:                               # [knee angle rad, torque limit N·m], piecewise linear
  - [-2.793, 37.0]
  - [-1.80, 106.0]
  - [-1.44, 113.0]
  - [-0.255, 31.0]
mass_kg: 32.5                                    # Boston Dynamics' published net weight; the model is scaled to it
body_height_m: 0.46
watchdog_s: 0.25                                 # no command for this long → safe stop

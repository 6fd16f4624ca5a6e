# pedipush runtime defaults, generated from the pydantic models (pedipush/config.py and each
# package's settings module) by `python -m pedipush.config_defaults`; do not edit by hand.
# Copy this file, keep only the keys you change, and pass it with `--config FILE` (then
# `--set a.b=c` overrides on top). The robot's constants are configs/robot/spot.yaml.
backend: sim
runtime:
  mode: lockstep
  rates_hz:
    control: 50.0
    executor: 20.0
    perception: 10.0
    joint_stream: 333.0
  realtime:  # perception worker, recorder process
    # scheduling of the robot-side threads (control loop; the realtime sim's physics): SCHED_FIFO keeps the
    # 250 Hz loop on time on a loaded machine; needs CAP_SYS_NICE, else a warning and normal scheduling
    # ("other": never try)
    robot_sched: fifo
    robot_priority: 20
    # the executor (main) and perception threads' policy, at ``executor_priority``. Default "other": the
    # executor plans in CPU bursts of 1-2 s (stance choice, foot paths), and at a real-time priority such a
    # burst starves every normal thread of the process (the Spot driver's streams and gRPC's own threads:
    # joint commands went unacknowledged for 500 ms in the HIL runs). "fifo" avoids a priority inversion on a
    # machine loaded by other work (a descheduled GIL holder; 35 ms policy ticks measured under load 11) at
    # that cost.
    executor_sched: other
    executor_priority: 10
    perception_worker: true
    recorder_process: true
    sim_camera_process: true  # the realtime sim's camera casts its rays in a child process (sim backend only)
    start_method: spawn
    worker_nice: 5
    recorder_nice: 10
    sim_camera_nice: 5
    # the worker must report ready (imports, open3d) within this; the run ends with the reason if not
    worker_start_timeout_s: 120.0
    # a frame in flight for longer than this means the worker hangs: the run ends with the reason
    worker_reply_timeout_s: 10.0
    # recorder messages in flight; stream logs (clouds, boxes) beyond it are dropped and counted, snapshots
    # and foot paths never are (they wait in an in-process backlog)
    recorder_queue: 256
    # the recorder process gets this long to write what is queued at the end of the run
    recorder_drain_timeout_s: 120.0
sim:  # MuJoCo backend settings.
  timestep_s: 0.002
  # scene: configs/scenes/default.yaml  # the shipped default
  seed: null  # None: the scene's own seed
  trial: 0
  realtime: false
  joint_torque_noise_nm: 0.2
  encoder_noise_rad: 0.0001
  camera_rate_hz: 10.0
  # The robot's own state estimate (what Spot reports instead of the true state):
  imu_attitude_noise_deg: 0.05  # roll/pitch white noise per reading
  imu_attitude_bias_deg: 0.2  # ± roll/pitch bias drawn per trial
  gyro_noise_rad_s: 0.005  # body angular velocity white noise
  body_velocity_noise_m_s: 0.01  # leg-odometry velocity white noise
  foot_contact_min_n: 10.0  # stance foot reported above this normal load
spot:  # Real Spot connection settings (credentials come from the environment only).
  hostname: null
  port: null
  ca_cert: null
  take_lease: false
  use_existing_estop: false
  stairs_mode: true
  camera: zed
  # ZED mount on the body: x y z (m) roll pitch yaw (rad), pitch > 0 looks down
  zed_mount: [0.35, 0.0, 0.1, 0.0, 0.35, 0.0]
  state_stale_s: 0.1  # robot state older than this is stale
  depth_sources: [frontleft_depth, frontright_depth]  # camera=body: image sources
  joint_end_time_s: 0.05  # joint command end_time − now
planning:  # Voxel A* / OMPL foot path planning, leg reach and time parameterisation.
  planner: astar  # foot path planner: voxel A* (deterministic) or OMPL
  voxel_m: 0.02  # A* grid cell (m): fine enough for the 1 cm margin around a 3.6 cm foot
  margin_m: 0.01  # free-flight clearance between the foot sphere and any geometry (m)
  push_height_m: 0.07  # foot centre above the tread the object rests on
  push_height_cap_share: 0.6  # … and at most this share of its height
  # a push at an object's top edge (after a push whose foot met nothing: a hollow frame's open side) puts the
  # foot centre this far below the top (m; a frame's top bar is about 2 cm)
  top_push_below_m: 0.015
  standoff_m: 0.05  # pre-contact gap behind the push start (engage segment)
  lift_m: 0.07  # vertical lift-off / touchdown at the rest foothold
  grid_padding_m: 0.12  # grid bounds around start, goal and push path
  grid_ceiling_m: 0.3  # grid top above the highest of start/goal/object top
  wall_height_m: 0.9  # assumed wall height when the world model has walls
  wall_thickness_m: 0.05  # assumed wall thickness when the world model has walls (m)
  astar_weight: 1.0  # 1 = optimal A*
  max_expansions: 200000
  ompl_algorithm: rrtconnect
  # OMPL's budget per search, in state-validity checks (edges are checked state by state at 5 mm): a count, so
  # a seeded search gives the same path on any machine and load (about 0.5 s of one core here at ~60k
  # checks/s; RRT-Connect stops at its first path, BIT* refines until the budget)
  ompl_max_state_checks: 30000
  # an extra wall-clock cap per search (None: none); a cap makes the path depend on the machine's speed and
  # load, so runs that must repeat (lockstep sim, evaluation) leave it unset
  ompl_time_limit_s: null
  ompl_seed: 1  # OMPL's RNG is re-seeded with it before every search; None: OMPL's own
  foot_speed_m_s: 0.15  # cruise speed of the time-parameterised foot paths (m/s; the pedipulation speed)
  foot_accel_m_s2: 0.5  # acceleration limit of the foot paths (m/s²)
  sample_dt_s: 0.02  # trajectory sample period (the policy rate)
  smoothing_passes: 2  # collision-checked corner cutting
  return_reuses_approach: false  # return = approach reversed when free (one search less)
  # leg reach
  max_push_segment_m: 0.3  # lateral foot travel from one stance
  min_reach_margin_rad: 0.05  # joint-limit margin every path point must keep
  leg_preference_rad: 0.05  # bonus for the leg on the far side of the push
  foot_ahead_m: 0.55  # body centre → push contact along the stair axis
  max_inward_m: 0.05  # how far the swing foot may cross the body centre line
  # stance model: False plans every stance level at the height of the front feet's support (the model all
  # shipped-scene runs use); True poses it on the terrain like Spot stands on stairs (feet off tread edges,
  # body pitched between front and hind feet) and checks the pushing shin against the tread noses (see the
  # issue-6 report: in lockstep runs it ended the steep-stairs stall, but two walled-box-can runs fell
  # approaching the tread-2 box; not yet the default)
  stance_on_terrain: false
  # the pushing leg's shin may graze a tread nose by this much (m; the stance model's accuracy: in the sim,
  # shin contact began where it predicted 3-5 mm of clearance); pressing on it is rejected
  shin_graze_m: 0.005
control:  # The ``control`` section of PedipushConfig.
  policy: model_based
  pushing_leg_default: fr
  contact:  # Residual-torque contact estimation on the pushing leg.
    method: momentum_observer
    rate_hz: 250.0
    # a longer gap between two states is bridged, not integrated over (the residual is held): with the end
    # sample's torque standing for the whole gap, a free swing read 2.4 N·m after a 100 ms gap (55 false
    # contact samples) and 0.42 N·m after 65 ms (a loaded 2-core CI box streamed one), against 0.15 N·m
    # without gaps (synthetic swing, mismatch compensation on)
    max_gap_s: 0.03
    threshold_nm: 0.6  # L2 norm over the pushing leg's three joints (calibrated)
    window_s: 0.02  # sustained above threshold ⇒ IN_CONTACT
    release_s: 0.06  # sustained below threshold × release_ratio ⇒ FREE
    release_ratio: 0.7
    observer_gain_per_s: 20.0  # momentum observer K_O
    accel_filter_hz: 20.0  # residual variant: low-pass on finite-difference q̇ and on τ_res
    limit_margin_rad: 0.05  # joints this close to a limit are masked
    noise_floor_factor: 1.5
    min_threshold_nm: 0.3
    # Model-mismatch compensation (a real Spot differs from its model; measured on the randomised sim plant,
    # friction 0.5 N·m alone gave 8/8 false-positive swings, motor strength ×0.9 5/8, link masses ×1.1 3/8 at
    # the 0.6 N·m threshold). Per joint of the pushing leg, a recursive least-squares (Kalman) fit of the
    # residual in free motion to [g_j(q), tanh(q̇_j / v)] — a gravity scale error (link masses, motor
    # constant) and Coulomb friction — is subtracted before thresholding; samples far from the fit (a push)
    # are not learned.
    mismatch_compensation: true
    mismatch_memory_s: 3.0  # once fitted, the fit follows a change with this time constant
    mismatch_settle_s: 0.15  # after lift-off: not learned (ground reaction fading)
    mismatch_warmup_s: 0.6  # until then: fast fit, no contact decision
    mismatch_warmup_tau_s: 0.05  # fit time constant during the warm-up
    mismatch_residual_noise_nm: 0.2  # residual noise std per joint (the filter's measurement noise)
    mismatch_gravity_prior: 0.2  # prior std of the gravity scale error (fraction)
    mismatch_friction_prior_nm: 1.0  # prior std of the Coulomb friction (N·m)
    friction_velocity_rad_s: 0.05  # tanh smoothing of sign(q̇)
    mismatch_gate_sigma: 3.0  # learn a joint's sample only within this many predicted std
    mismatch_contact_gate_sigma: 1.0  # … while IN_CONTACT (a push is not learned away)
  height_scan:  # Grid of terrain heights around the body, yaw-aligned with it (Isaac Lab layout).
    length_m: 1.6
    width_m: 1.0
    resolution_m: 0.1
    center_offset_x_m: 0.0
    offset_m: 0.5
    clip_m: 1.0
  model_based:  # Tripod whole-body controller (no training).
    kp_stance: 200.0
    kd_stance: 4.0
    kp_swing: 150.0
    kd_swing: 3.0
    com_margin_m: 0.07  # inside the support triangle
    shift_time_s: 0.8  # body shift before the load ramp
    load_ramp_s: 0.4  # lifting foot load ramped off (and back on after touchdown)
    lift_height_m: 0.06  # swing apex above the rest foot when lifting / lowering
    lift_time_s: 0.5
    return_clearance_m: 0.04  # RETURN: rise this much, go back level, then descend
    max_foot_speed_m_s: 0.4
    abort_tilt_deg: 8.0  # body tilt beyond this in a tripod phase: put the foot back down
    max_joint_speed_rad_s: 3.0  # position-command rate limit
    min_reach_m: 0.18  # swing-foot targets are clamped to this shell around the hip
    max_reach_m: 0.62
    ik_damping: 0.02
    ik_iterations: 3
    friction: 0.6  # stance-foot friction cone μ for the force QP
    min_normal_force_n: 8.0
    com_kp: 60.0  # 1/s² CoM feedback (QP wrench)
    com_kd: 12.0
    attitude_kp: 80.0
    attitude_kd: 10.0
    body_yaw_gain: 0.6  # rad of body yaw per metre of lateral foot offset
    max_body_yaw_rad: 0.15
    body_height_m: 0.46
  learned:  # A learned policy file (TorchScript ``.pt`` or ONNX ``.onnx``) plus a YAML sidecar.
    # policy_path: configs/policies/pedipulation.onnx  # the shipped default
    sidecar_path: null  # default: policy_path with suffix .yaml
    torch_threads: 1
tracking:  # Association, ICP, prediction, object filter and failure-mode thresholds.
  # object displacement during a push: proprioceptive (the method) or open-loop (baseline)
  predictor: proprioceptive
  # visual data association (primary: IoU against the target box)
  iou_threshold: 0.2  # a detection matches a target box with at least this IoU
  # a partial view inside a fuller box (or the reverse): intersection over the smaller box
  containment_threshold: 0.6  # None: no containment matches
  containment_margin_m: 0.02  # both boxes grown by this for the containment test
  # a target and a detection both still unmatched whose footprints overlap by this share of the smaller one
  # are one object (objects never interpenetrate); None: no such matches
  overlap_threshold: 0.3
  # fallback gate (objects with a pending prediction only): squared Mahalanobis distance of the detection
  # centre under the object filter, and the allowed box volume ratio
  gate_enabled: true  # False: IoU only, as in the method (e.g. for the baseline)
  gate_chi2: 9.21  # 99 % for 2 dof
  gate_min_volume_ratio: 0.4  # the gated detection's box volume within this ratio of the object's
  # ICP merge of a matched cluster into the object's cloud (open3d)
  icp_method: point_to_plane  # open3d ICP variant
  icp_voxel_m: 0.02  # both clouds are downsampled to this for registration
  icp_max_correspondence_m: 0.03  # ICP correspondences within this (m)
  icp_robust_k_m: 0.01  # Tukey kernel width (point-to-plane)
  icp_max_iterations: 30  # ICP iterations at most
  icp_min_fitness: 0.5  # a merge needs this share of the new view's points matched
  icp_max_rmse_m: 0.015  # and an inlier RMSE below this (m)
  icp_min_constraint: 0.05  # share of normals a correction direction needs
  cloud_voxel_m: 0.01  # the merged cloud's voxel cap
  cloud_replace_m: 0.02  # old points within a voxel of the new view are replaced
  cloud_max_points: 4000  # the merged cloud is capped at this many points
  # proprioceptive prediction: foot centre to the contact face (the foot sphere radius)
  foot_contact_offset_m: 0.036  # foot centre to the contact face (m): the foot sphere radius
  # object filter (constant position, predicted displacement as control input)
  filter_measurement_sigma_m: 0.02  # visual measurement σ of the object centre (m)
  filter_idle_sigma_m: 0.002  # process noise per perception cycle
  filter_push_sigma_per_m: 0.3  # process noise per metre of predicted displacement
  filter_open_loop_sigma_m: 0.15  # extra sigma for a push predicted without contact
  filter_initial_sigma_m: 0.03  # a new object's centre σ (m)
  # failure modes
  lost_after_frames: 5  # an object expected in view and not detected for this many frames is lost
  # … and one seen in fewer frames than this before (never pushed) was a phantom (a fragment of a frame's
  # bars, a wall remnant): it is removed from the world model, not kept as a lost obstacle (development seeds:
  # two such lost pieces left a frame no stance)
  confirm_frames: 3
  edge_tolerance_m: 0.05  # "pushed to the open edge" within this of the end
  camera_min_range_m: 0.3  # the camera sees a box from this range (m)
  camera_max_range_m: 4.0  # up to this range (m): the perception range
  view_margin_deg: 3.0  # a box must be this far inside the image edges
  reobserve_standoff_m: [0.8, 2.4]  # re-observation poses this far from the object (min, max; m)
  reobserve_bearings_deg: 60.0  # and up to this far either side of the robot's bearing to it (deg)
perception:  # Stair detection, clutter segmentation and movable-primitive parameters (SI units).
  # input conditioning
  max_range_m: 4.0  # points farther from the sensor are ignored
  # nearer points are ignored (m): below the stereo camera's working range, mostly the robot itself
  min_range_m: 0.25
  stair_voxel_m: 0.025  # downsampling for the stair fit
  # once a staircase estimate stands, it is fitted on every this-many-th frame (the fused estimate labels the
  # frames in between; the fit is a third of a frame's cost)
  stair_detect_every: 2
  normal_radius_m: 0.07  # normal estimation radius (m): about three stair voxels, below the smallest rise
  # stair prior (published detector limits)
  rise_range_m: [0.11, 0.3]  # riser heights the stair prior allows (min, max; m)
  run_range_m: [0.15, 0.45]  # tread depths the stair prior allows (min, max; m)
  min_width_m: 0.5  # narrowest staircase of the stair prior (m; not enforced by the detector yet)
  min_tread_points: 25  # a tread level (height-histogram peak) holds at least this many downsampled points
  # labelling tolerances (grown with the sensor's depth noise σ = d²·σd/(f·b))
  surface_tol_m: 0.025  # a point within this of a modelled surface takes its label (m; one stair voxel)
  depth_noise_coeff: 0.0055  # σ ≈ coeff·d² (ZED 2i at 640 px)
  wall_min_height_m: 0.15  # a wall rises this much above the tread next to it
  edge_consensus_m: 0.02  # per-step edges farther than this from the median are outliers
  camera_hfov_deg: 93.0  # for "edge in view" checks
  # clutter
  # drop stereo veil points (depth-edge pixels smeared along their rays behind a silhouette, which widen boxes
  # by 3–6 cm): see ``cloud.veil_mask``
  veil_filter: true
  veil_cell: 0.005  # image-plane column (tangent units): 1.5 px of a 640 px, 93° ZED image
  veil_row: 0.001  # image-plane row: a third of a pixel
  veil_min_gap_m: 0.01  # a veil point lies behind its neighbour by at least this plus the noise band (m)
  veil_noise_sigmas: 4.0  # the noise band: this many σ of the depth noise at the point's range
  clutter_voxel_m: 0.02  # clutter candidates are voxelised at this size before clustering (m)
  min_voxel_points: 2  # sparser voxels are flying pixels
  # DBSCAN neighbourhood (m): a little over two clutter voxels, so a cluster bridges one empty voxel
  dbscan_eps_m: 0.045
  dbscan_min_points: 6  # DBSCAN core points need this many neighbours (voxels)
  min_cluster_points: 15  # smaller clusters (voxels) are noise
  min_cluster_height_m: 0.04  # flatter clusters are noise on a tread (m)
  robot_margin_m: 0.07  # points this close to a robot link are the robot
  # largest box the robot can push (along, lateral, height); bigger clusters are static
  robot_capability: [0.6, 0.7, 0.5]
  # movable primitives
  primitive_step_m: 0.01  # a primitive's box translation step (m; its resolution)
  primitive_max_length_m: 2.5  # longest primitive traced (m): beyond any tread's width
  # other objects are grown by this much: their boxes come from partial views (the bottom band labelled tread
  # hides a sloped side's foot, and the 1st-percentile extents trim)
  primitive_clearance_m: 0.03
  # most a face turned away from the camera may hide (see ``primitives.hidden_side_slack``)
  primitive_hidden_slack_max_m: 0.08
  # fusion
  fuse_reset_distance_m: 0.4  # a detection this far from the estimate restarts it
  fuse_reset_yaw_rad: 0.25  # a detection this far in yaw from the estimate restarts it (rad, ≈ 14°)
executor:
  stall_window_s: 5.0  # foot in contact and not moving this long ⇒ object static
  stall_eps_m: 0.01  # "not moving": foot stays within this radius
  max_retries: 3  # partial pushes retried (and primitive extensions taken) at most this often per task
  # a task whose push has no foot path turns to the other primitive when it is at least this long
  min_switch_primitive_m: 0.05
  partial_push_thresh_m: 0.05  # THRESH of Algorithm 1
  # a push that ends more than this short of a primitive stopped by a wall (or another object) is topped up
  # (one of the retries): that end already keeps the primitive's clearance, and THRESH short of it the object
  # is out of the success tolerance at the wall
  top_up_short_m: 0.02
  # contact while more than this of the approach path is left (m; the foot path ends at the push's contact
  # point, its last few cm the engage): a leg link caught on a tread nose or an object before the foot reached
  # the object; the approach stops and the task ends, leg back first
  approach_contact_m: 0.1
  # … and only when it presses or holds the foot back: a weak contact estimate with the foot on its path is
  # the torque estimator's noise (2-3 N read on a loaded 2-core box, the fake Spot's state stream 50-250 ms
  # late at times). A shin caught on a tread nose read 13 N on its first contact tick (seen on the evaluation
  # set: distribution preset, scene gen-1000000-0002); waiting for the foot to be held back instead, the
  # approach stopped at 41 N and the tripod fell. The approaching foot trails its path by 1.0-1.2 cm (median),
  # 1.4-1.5 cm (p95) on the default and walled-box-can dry runs.
  approach_caught_force_n: 8.0  # N at the foot (joint-torque estimate): stop at once
  approach_held_back_m: 0.04  # m behind the path point, on two ticks in a row: stop
  # a leg caught on the approach: the next approach pushes this much higher (m), up to this many times (0: the
  # task ends). In the sim the caught link was the shin, 4 mm into the nose of the object's tread, the foot 7
  # cm above that tread (dev seeds: 18 of 120 trials failed so)
  caught_raise_m: 0.03
  caught_max_raises: 2
  # a push whose foot met nothing (its estimated force never above this, N) and left the object short: the
  # retry pushes at the object's top edge. Dev seeds: the foot at 7 cm went through the open side of hollow
  # frames (bars at the edges only) with 0–4 N, in 5 of 10 partial pushes
  push_miss_force_n: 5.0
  # a retreat whose foot is held above its path (by this much, m) while it presses down on something (the
  # estimated force's downward part above this, N) ends at once: the controller's own return (up, back over
  # the foothold, down) takes the foot home. Dev seeds, gen-200-0004: the retreat lowered the foot onto a
  # frame's top bar and kept lowering its target 13 cm below it; the foot pressed 240 N into the frame and the
  # tripod fell
  retreat_press_force_n: 25.0
  retreat_press_lag_m: 0.02
  observe_timeout_s: 3.0  # wait this long for a post-push visual update
  walk_timeout_s: 40.0  # one walk (a leg of a route) must finish within this (s)
  climb_timeout_s: 90.0  # the climb walk must finish within this (s)
  tripod_timeout_s: 8.0  # the tripod stance must be established within this (s)
  stand_timeout_s: 5.0  # four-leg stance after a task: waited for at most this long (s)
  push_max_lead_m: 0.04  # the push target leads the measured foot by at most this
  push_hold_lead_m: 0.008  # … and by this once the foot stands still in contact (stall watch)
  # force-aware pushing (planning/push_force.py): a foot held still in contact ramps its lead from the hold
  # lead, raising the push force, up to the tripod's limit; only a stall at that limit marks the object static
  push_ramp_m_s: 0.02  # the lead grows this fast while the foot stands still in contact
  push_ramp_max_lead_m: 0.08  # and at most to this
  # the most the leg pushes (N). Measured on the sim's tripod (nominal and randomised plant, known forces at
  # the foot): 40 N held in every direction, 60 N tipped it past the 8° abort in one. Heavier pushes (a 9 kg
  # crate at μ 0.6 needs 53 N) are stalls, never falls.
  push_max_force_n: 45.0
  # the stance feet's centre of pressure stays this far inside the support triangle (m)
  push_stability_margin_m: 0.03
  push_stance_friction: 0.5  # the stance feet's friction assumed for the slip limit
  # body tilt change from the push's start (deg) or tilt rate (deg/s) that backs the force off
  push_tilt_margin_deg: 4.0
  push_tilt_rate_deg_s: 15.0
  # … and a tilt change this much past that margin, in contact, ends the push at once (an object that tips the
  # tripod before it moves is immovable for this robot)
  push_tilt_end_deg: 2.0
  approach_line_m: 0.65  # stance changes move sideways this far in front of the first riser
  step_back_m: 0.45  # fallback re-observation: back off this far along the stairs
  climb: true  # climb the cleared stairs after the last task
eval:  # Success rules of shared/SCENES.md, made exact for simulation.
  edge_tolerance_m: 0.05
  tracking_tolerance_m: 0.1
  trial_timeout_s: 400.0  # sim seconds

# tissueguard on the simulated dVRK (`build/bin/tissueguard-sim-dvrk`, hw/sim_dvrk): the dvrk
# backend over ROS1 against the simulated world of config/scenarios/default.yaml with the sim
# settings of config/default.yaml, served on a dVRK's and a RealSense's topics. Start a ROS
# master and the node, then `tissueguard --config config/sim_dvrk.yaml --capture-goal` (or
# --goal F.pcd --grasp X,Y,Z). A full copy of config/dvrk.yaml with the simulated world's
# values: its PSM1_base is the simulator's base frame (table top at z = 0, the tool above it),
# so the workspace, crop box and camera pose are config/default.yaml's and the scenario's,
# and a session over ROS sees the same views in the base frame as the sim backend does;
# tests/sim_dvrk_test checks the camera pose against the simulated camera's extrinsic.
#
# tissueguard default configuration. Every setting, with its unit in brackets.
# Loading is strict: an unknown key, a wrong type or an out-of-range value stops the
# program with file:line: key.path: message. Units: positions in metres for poses,
# millimetres for network actions and variances (mm^2), radians for rotations.

backend: dvrk                        # hardware backend: sim | dvrk | replay
scenario: ""                         # trial description for the sim backend (none: the node serves the scenario, tissueguard-sim-dvrk --scenario)

servo:
  meta_policy:
    requests: thresholds             # thresholds: request on a violation | never: the policy alone | always: request at every checked step (u(t) is checked and recorded either way)
    mode: position                   # which slope components are thresholded: position | rotation | both (request when both violate) | either (request when any violates; the paper's "Both" column)
    steps: first                     # which steps are checked: first (t = 1, the paper) | every | list
    step_list: []                    # steps checked when steps = list [step numbers >= 1]
    position_threshold_mm2: -0.310   # request when u_p(t) is above this [mm^2/step] (the paper's value)
    rotation_threshold_rad: -0.487   # request when u_R(t) is above this [rad/step] (the paper's value)
    completion_check: false          # also check where the loop would stop on its rule: ask the surgeon instead when the members still disagree (not in the paper; docs/meta-policy.md)
    completion_threshold_mm2: 1.0    # request when Var_p at that step is above this [mm^2]
    progress_check: false            # also check at t = 1 that |p-hat| fell by at least progress_min_ratio of the tool's first move (not in the paper; docs/meta-policy.md)
    progress_min_ratio: 0.5          # request when |p-hat| fell by less than this share of the first move [-]
    view_check: false                # also check at t = 1..view_last_step that the camera sees the view approach the goal as the tool follows the prediction (not in the paper; docs/meta-policy.md)
    view_min_ratio: 0.5              # request when the share of the view-goal distance removed is below this share of the predicted path covered [-]
    view_min_distance_mm: 3.0        # a view within this of the goal at t = 0 is not judged (twice the success threshold: camera noise is then a large share of it) [mm]
    view_last_step: 2                # judged at t = 1 .. this step [-]
    thresholds_file: config/thresholds.yaml  # thresholds YAML from `tissueguard calibrate`; when set, its mode, thresholds, steps, completion, progress and view checks replace those above (relative: beside this file, else in the source tree; never the current folder). The shipped file was fitted on the simulated trials this node serves (docs/calibration.md)
  limits:
    max_translation_m: 0.010         # largest autonomous translation per step [m]; on the dVRK steps up to ros.max_step_m go on servo_cp, larger ones on move_cp
    max_rotation_rad: 0.5236         # largest autonomous rotation per step [rad] (pi/6, as the reference clips)
    workspace_min_m: [-0.15, -0.15, -0.01]  # tool workspace box, PSM base frame, lower corner [m]: config/default.yaml's, 1 cm below the table top (z = 0)
    workspace_max_m: [0.15, 0.15, 0.20]     # upper corner [m]: config/default.yaml's
  cloud:
    crop_min_m: [-0.15, -0.15, -0.005]  # crop box in the PSM base frame, lower corner [m]: config/default.yaml's, 5 mm below the table top (z = 0)
    crop_max_m: [0.15, 0.15, 0.15]      # upper corner [m]: config/default.yaml's
    remove_table_plane: true         # remove the dominant plane (RANSAC) when it is the table [-]
    table_distance_m: 0.003          # plane inlier distance [m]
    remove_outliers: true            # statistical outlier removal [-]
    outlier_neighbours: 16           # neighbours for outlier statistics [points]
    outlier_stddev: 2.0              # outlier cut in standard deviations [-]
    min_valid_points: 300            # fewer valid points is an error, never a guess [points]
    manipulation_neighbours: 50      # points flagged in the manipulation channel [points]
    input_draws: 1                   # farthest-point samples of the view (and of the goal) per step, each member's predictions averaged over them [-] (docs/evaluation.md)
  surgeon:                           # how the surgeon answers at the robot (docs/dvrk.md)
    pedal_gesture: tap               # tap | hold: what a foot pedal must do to count; only a press that starts after the question counts
    pedal_tap_max_s: 0.6             # tap: released within this long after the press [s]
    pedal_hold_s: 0.5                # hold: pressed this long [s]
    presence_required: false         # true: an acknowledgement or hand-back (key, pedal, topic) counts only while the operator is present (dVRK head sensor, ros.operator_present_topic)
  capture:                           # goal capture at the robot: the setup state before autonomy (docs/dvrk.md)
    directory: goals                 # captured goals are written here as goal-NNN.pcd (never replaced)
    max_return_m: 0.15               # the largest return to the start pose the console makes on move_cp; farther, the surgeon brings it back [m] (the simulated arm, as config/default.yaml)
    return_tolerance_m: 0.002        # the tool is back at the start within this [m]
    return_timeout_s: 30.0           # a return still running after this is held [s]
  termination_mm: 1.0                # stop when |p-hat| is below this [mm] (the paper)
  step_gain: 1.0                     # share of p-hat (and of R-hat's angle) commanded per step, before the limits [-] (docs/evaluation.md)
  max_steps: 20                      # step limit per episode [steps]; 12 steps of 5 mm left 6 of 20 oracle trials short of the goal
  success_chamfer_mm: 1.5            # success: the full-resolution mean symmetric Chamfer distance of the final view to the goal view is below this [mm]. Rule: at least twice the oracle's 95th percentile (0.67 mm, at the camera-noise floor of 0.59-0.66 mm) and small enough that a visibly wrong shape fails (docs/evaluation.md)
  max_frame_age_s: 0.5               # older camera frames are stale [s]
  max_decision_age_s: 1.0            # a decision older than this is never acted on [s]
  arm_heartbeat_s: 0.5               # arm state older than this is a fault [s]
  settle_s: 0.2                      # real time: a decision waits for a frame taken this long after the arm came to rest (its move done, measured_cp still within ros.rest_band_m): the tissue settles after the tool [s]
  rest_timeout_s: 10.0               # real time: an arm not at rest with such a frame this long after the wait began is a fault [s]
  rate_hz: 1.0                       # servo steps per second [Hz]: one step, the dVRK's move_cp and the tissue settling, then a fresh frame
  real_time: true                    # the robot always runs in real time
  handover_timeout_s: 5.0            # each hand-over wait goes to HOLD after this [s]
  record_dir: runs                   # episode records are written under this folder

policy:
  ensemble_dir: assets/ensemble      # ensemble directory with manifest.yaml (relative: beside this file, else in the source tree; never the current folder)
  kind: ensemble                     # ensemble | mc_dropout | oracle (sim only: the exact motion to the goal waypoints, no network)
  mc_dropout_rate: 0.5               # dropout rate on the last hidden layer for mc_dropout [-]
  mc_samples: 100                    # MC dropout samples K [-]
  threads: 0                         # inference threads, 0 = all cores [-]
  device: cpu                        # torch device: cpu | cuda
  seed: 2022                         # seed for MC dropout and farthest-point sampling [-]
  batched: false                     # one batched forward for all members; measured slower than one by one for lite (113 vs 60 ms, 5 members, 2 threads), faster for reference (2.5 vs 5.7 s)
  keep_heap: true                    # mallopt M_MMAP_MAX 0 + M_TRIM_THRESHOLD -1: glibc never trims the heap
  oracle_noise:                      # kind oracle: Gaussian noise on each predicted action
    translation_mm: 0.0              # per-axis standard deviation [mm]
    rotation_deg: 0.0                # per-axis standard deviation of the rotation vector [deg]
    translation_only: false          # true: the oracle never rotates (what a policy without learnt rotation can reach)
  train:
    arch: lite                       # lite | reference | reference_bimanual
    members: 5                       # ensemble size [-]
    epochs: 200                      # training epochs (the reference's) [-]
    batch: 150                       # samples per step and member [-]
    learning_rate: 0.001             # Adam step size [-]
    lr_decay: 0.1                    # learning-rate factor every lr_step_epochs [-]
    lr_step_epochs: 100              # learning-rate step period [epochs]
    rotation_weight: 54.65           # loss = MSE(translation [mm]) + w * mean geodesic angle [rad]
    near_goal_scale_mm: 0.0          # 0: plain MSE (the reference); S: each sample's squared error weighted S^2 / (S^2 + |p|^2), so near-goal samples count (docs/training.md) [mm]
    validation_fraction: 0.05        # held-out share of the samples [-]
    dropout_rate: 0.0                # last-hidden-layer dropout while training (for MC-dropout models) [-]

sim:
  camera_rate_hz: 30.0               # simulated camera frame rate in real-time mode [Hz]
  depth_noise_m: 0.0005              # depth noise standard deviation (D405-like) [m]
  dropout_fraction: 0.01             # fraction of pixels without depth [-]
  seed: 1                            # world seed (noise) [-]
  real_time: false                   # camera streams at camera_rate_hz during advance(); the session also turns this on when servo.real_time is on

console:
  render_width: 640                  # off-screen view width [px]
  render_height: 480                 # off-screen view height [px]
  point_size_px: 3.0                 # cloud point size [px]
  grasp_size_px: 9.0                 # grasp point size [px]
  current_colour: [0.85, 0.85, 0.85] # current cloud colour, RGB [0..1]
  goal_colour: [0.9, 0.15, 0.1]      # goal cloud colour, RGB [0..1]
  grasp_colour: [0.15, 0.35, 1.0]    # grasp point colour, RGB [0..1]
  snapshot_dir: snapshots            # snapshot folder (relative to the working directory)
  bell: true                         # ring the terminal bell on an intervention request
  refresh_hz: 15.0                   # screen refresh rate [Hz]
  jog_step_mm: 2.0                   # keyboard jog step in TELEOP [mm]
  jog_step_deg: 5.0                  # keyboard jog rotation step in TELEOP [deg]

ros:
  master_uri: ""                     # ROS master; empty: $ROS_MASTER_URI (set ROS_IP too)
  node_name: tissueguard             # ROS node name (made unique per process)
  ros_namespace: ""                  # prefix of the dVRK's topics (e.g. dvrk), empty: none
  arm: PSM1                          # autonomous arm namespace
  second_arm: ""                     # bimanual: the teleoperated arm namespace (e.g. PSM2), empty: none
  teleop_pair: MTMR_PSM1             # console teleop pair handed the autonomous arm
  second_teleop_pair: ""             # bimanual: the pair driving second_arm (e.g. MTML_PSM2)
  console_namespace: console         # the dVRK console component
  command_topic: servo_cp            # servo_cp (one step per tick) | move_cp (the dVRK plans a trajectory)
  dvrk_version: "2.2"                # 2.0 | 2.1 (TransformStamped _cp topics) | 2.2 | 2.3 | 2.4 (2.2-2.4 talk the same PoseStamped)
  teleop_select: auto                # auto: both selection topics (works on any console) | select (2.4+ only) | select_teleop_psm (2.0-2.3 only)
  base_frame: PSM1_base              # frame_id written into commands
  camera_topic: /camera/depth/color/points   # sensor_msgs/PointCloud2 topic
  base_from_camera: [0.17, -0.20, 0.20, -0.835921, -0.307265, 0.156902, 0.426855]  # camera pose in PSM1_base: x y z [m], qx qy qz qw; the simulated camera's extrinsic (scenario camera: at position_m looking at target_m)
  workspace_min_m: [-0.15, -0.15, -0.02]     # box autonomous goals must stay in, PSM base frame, lower corner [m]; must contain servo.limits' box; the scenario's arm workspace, beyond which the simulated PSM faults
  workspace_max_m: [0.15, 0.15, 0.20]        # ... upper corner [m]
  max_step_m: 0.004                  # largest servo_cp step from measured_cp [m]: at most 80 % of the PSM's 5 mm tracking limit (checked at start); larger steps go on move_cp (the dVRK plans them)
  max_step_rad: 0.05                 # largest servo_cp rotation from measured_cp [rad] (about 3 deg); larger rotations go on move_cp
  max_frame_age_s: 0.5               # older camera frames are stale: no autonomous motion [s]
  arm_timeout_s: 0.5                 # no valid measured_cp this long: arm lost [s]
  rest_band_m: 0.0001                # measured_cp within this of where it stopped is at rest: servo.settle_s counts from then (above the arm's jitter, below a step) [m]
  rest_band_rad: 0.001               # ... and within this rotation [rad]
  connect_timeout_s: 5.0             # waits for the master, first messages, subscribers [s]
  handover_timeout_s: 3.0            # each hand-over wait; past it the arm goes to HOLD [s]
  pedal_acknowledge_topic: /footpedals/bicoag    # foot pedal that answers "take over?" (sensor_msgs/Joy); empty: none. COAG and CLUTCH belong to the dVRK's teleop
  pedal_hand_back_topic: /footpedals/cam_minus   # foot pedal that hands the arm back to autonomy; empty: none
  operator_present_topic: /console/operator_present  # head sensor (sensor_msgs/Joy, 1 = present); empty: none
  supervision_namespace: /tissueguard  # state, uncertainty and events topics (read-only), and the acting topics below (docs/dvrk.md); empty: none
  # Acting topics under supervision_namespace. ROS1 has no authentication: ANY node on the
  # master can publish on these and answer for the surgeon, so each is off unless turned on
  # here (docs/dvrk.md, section 4a). The simulated lab publishes protocol/ready.
  acting_topics:
    acknowledge: false               # <ns>/acknowledge (sensor_msgs/Joy): answers "take over?" like the acknowledge pedal (gesture and presence gates apply)
    hand_back: false                 # <ns>/hand_back (sensor_msgs/Joy): hands the arm back like the hand-back pedal
    protocol: true                   # <ns>/protocol/ready (std_msgs/Empty) and <ns>/protocol/verdict (std_msgs/Bool): a protocol's "tissue reset" and the operator's verdict (the simulated lab's)
  arm_publisher: ""                  # the one node whose arm and console state is believed (operating_state, measured_cp, following, ...): its name, or a prefix ending in * (the dVRK console's node is anonymous: rostopic info /PSM1/measured_cp names it); empty: the first node seen. Others are refused
  console_publisher: ""              # the same for the pedal and operator-present topics, each pinned on its own
  camera_publisher: ""               # the same for the camera's PointCloud2 (ros.camera_topic): a cloud from another node would steer the arm
  record_bag: false                  # also record commanded and measured topics to a rosbag
  bag_path: tissueguard.bag          # rosbag file when record_bag is on

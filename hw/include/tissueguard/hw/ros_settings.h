#pragma once
// The dVRK backend's typed options: app/config binds the `ros:` section into them; the
// backend never sees the config parser.
#include <string>
#include <vector>

namespace tissueguard::hw {

/// The dVRK backend over ROS1 (the `ros:` section). Topic names follow the dVRK 2.x CRTK
/// interface: `/<arm>/measured_cp`, `/<console>/teleop/enable`, `/<teleop_pair>/following`.
struct RosSettings {
  std::string master_uri;                  ///< empty: $ROS_MASTER_URI
  std::string node_name{"tissueguard"};    ///< ROS node name (made unique per process)
  /// Namespace in front of the dVRK's topics (empty: none; "dvrk" for a system started
  /// with __ns:=dvrk, or dVRK 1.x). The camera topic is used as written.
  std::string ros_namespace;
  std::string arm{"PSM1"};                 ///< autonomous arm namespace
  std::string second_arm;                  ///< bimanual: the teleoperated arm (e.g. PSM2)
  std::string teleop_pair{"MTMR_PSM1"};    ///< console teleop pair for hand-over
  std::string second_teleop_pair;          ///< bimanual: teleop pair driving second_arm
  std::string console_namespace{"console"};  ///< dVRK console component name
  std::string command_topic{"servo_cp"};   ///< servo_cp | move_cp
  std::string dvrk_version{"2.2"};         ///< 2.0 | 2.1 (legacy TransformStamped) | 2.2 | 2.3 | 2.4
  /// How the teleop pair is selected: `select` (std_msgs/String "MTMR_PSM1" on
  /// /console/teleop/select, dVRK 2.4+), `select_teleop_psm` (diagnostic_msgs/KeyValue
  /// MTM->PSM on /console/teleop/select_teleop_psm, dVRK 2.0-2.3) or `auto` (both: each
  /// console reads the one it has, so the pair is selected whatever the console's release).
  std::string teleop_select{"auto"};
  std::string base_frame{"PSM1_base"};     ///< frame_id written into commands
  std::string camera_topic{"/camera/depth/color/points"};  ///< sensor_msgs/PointCloud2
  std::vector<double> base_from_camera{0, 0, 0.4, 1, 0, 0, 0};  ///< x y z [m], qx qy qz qw
  /// Box the autonomous goals must stay in, in the arm's base frame [m]. On a PSM the base
  /// frame is at the remote centre of motion with the tool pointing along -z, so the tip
  /// sits at negative z; check with `rostopic echo -n 1 /PSM1/measured_cp`.
  std::vector<double> workspace_min_m{-0.15, -0.15, -0.25};
  std::vector<double> workspace_max_m{0.15, 0.15, 0.05};
  /// Largest servo_cp step from measured_cp [m]: the dvrk backend refuses to start when it
  /// is above 80 % of the PSM's 5 mm tracking limit (config/dvrk.yaml: 4 mm). Larger
  /// autonomous steps go out on move_cp, where the dVRK plans the trajectory.
  double max_step_m{0.004};
  /// Largest servo_cp rotation from measured_cp [rad]; larger rotations go on move_cp.
  double max_step_rad{0.05};
  double max_frame_age_s{0.5};       ///< older camera frames are stale: no autonomous motion [s]
  double arm_timeout_s{0.5};         ///< no measured_cp for this long: arm disconnected [s]
  /// measured_cp within this of where it stopped is at rest (servo.settle_s counts from
  /// then): above the arm's own jitter, below a step's motion [m, rad].
  double rest_band_m{1e-4};
  double rest_band_rad{1e-3};
  double connect_timeout_s{5.0};     ///< master and first arm/camera messages [s]
  double handover_timeout_s{3.0};    ///< each hand-over wait (following false, enabled ack) [s]
  /// Foot pedals (sensor_msgs/Joy, buttons[0] 1 = pressed) for the supervisor's questions;
  /// empty: not read. The gesture is servo.surgeon's. COAG and CLUTCH are left alone: the
  /// dVRK's own teleoperation uses them.
  std::string pedal_acknowledge_topic{"/footpedals/bicoag"};
  std::string pedal_hand_back_topic{"/footpedals/cam_minus"};
  /// The console's operator-present signal (sensor_msgs/Joy, buttons[0] 1 = present; dVRK
  /// 2.x: /console/operator_present); empty: not read.
  std::string operator_present_topic{"/console/operator_present"};
  /// Namespace of the supervision topics (state, uncertainty, events) and of the acting
  /// topics below; empty: none.
  std::string supervision_namespace{"/tissueguard"};
  /// Acting topics under supervision_namespace (`ros.acting_topics`). ROS1 has no
  /// authentication: any node on the master can publish on them and answer for the surgeon,
  /// so each is read only when the lab turns it on (docs/dvrk.md, section 4a).
  bool acknowledge_topic{false};  ///< <ns>/acknowledge (Joy): as the acknowledge pedal
  bool hand_back_topic{false};    ///< <ns>/hand_back (Joy): as the hand-back pedal
  bool protocol_topics{false};    ///< <ns>/protocol/ready (Empty) and /verdict (Bool)
  /// The one node whose arm and console state is believed (operating_state, measured_cp,
  /// setpoint_cp, error, jaw, following, teleop/enabled): its caller id, or a prefix ending
  /// in '*' (the dVRK console's node is anonymous); empty: the first node seen is pinned.
  /// Messages from other nodes are refused and counted.
  std::string arm_publisher;
  /// The same for the pedal and operator-present topics, each topic pinned on its own.
  std::string console_publisher;
  /// The same for the camera's PointCloud2: a cloud from any other node would steer the arm.
  std::string camera_publisher;
  bool record_bag{false};            ///< write a rosbag of commanded and measured topics
  std::string bag_path{"tissueguard.bag"};  ///< where the bag goes (the app puts it beside the episode record)
};

}  // namespace tissueguard::hw

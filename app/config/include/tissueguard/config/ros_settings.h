#pragma once
#include <string>
#include <vector>

namespace tissueguard::config {

/// The dVRK backend over ROS1.
struct RosSettings {
  std::string master_uri;                  ///< empty: $ROS_MASTER_URI
  std::string arm{"PSM1"};                 ///< autonomous arm namespace
  std::string second_arm;                  ///< bimanual: the teleoperated arm (e.g. PSM2)
  std::string teleop_pair{"MTMR_PSM1"};    ///< console teleop pair for hand-over
  std::string command_topic{"servo_cp"};   ///< servo_cp | move_cp
  std::string dvrk_version{"2.2"};         ///< 2.0 | 2.1 (legacy types) | 2.2+ | 2.3
  std::string camera_topic{"/camera/depth/color/points"};
  std::vector<double> base_from_camera{0, 0, 0.4, 1, 0, 0, 0};  ///< x y z [m], qx qy qz qw
  double connect_timeout_s{5.0};
  bool record_bag{false};
};

}  // namespace tissueguard::config

#pragma once
// The dVRK backend over ROS1: the autonomous PSM, an optional second PSM that the surgeon
// drives (observed only), the RealSense point cloud and the console teleop, all on one
// roscpp node per process (AsyncSpinner thread; every wait bounded by the ros: timeouts).
//
// Clock. Every stamp this backend hands out (ArmState::stamp_s, CameraFrame::stamp_s) is on
// its session clock: ROS time in seconds (ros::Time, wall time on the dVRK) minus the ROS
// time at which the node started. Compare stamps only with now_s() of this backend, never
// with another clock; a stamp of 0 means invalid (zero header stamps are dropped).
#include <memory>

#include "tissueguard/config/ros_settings.h"
#include "tissueguard/hw/ros1/console_teleop.h"
#include "tissueguard/hw/ros1/dvrk_arm.h"
#include "tissueguard/hw/ros1/dvrk_camera.h"

namespace tissueguard::hw::ros1 {

class Ros1Backend {
 public:
  Ros1Backend() = default;
  Ros1Backend(const Ros1Backend&) = delete;
  Ros1Backend& operator=(const Ros1Backend&) = delete;
  virtual ~Ros1Backend() = default;

  virtual DvrkArm& arm() = 0;
  /// The bimanual task's second arm (observed only); nullptr when ros.second_arm is empty.
  virtual DvrkArm* second_arm() = 0;
  virtual DvrkCamera& camera() = 0;
  virtual ConsoleTeleop& teleop() = 0;
  /// The session clock [s] (see above).
  virtual double now_s() const = 0;
};

/// Connects to the ROS master (bounded by ros.connect_timeout_s) and builds the backend;
/// the devices still need configure() and activate(). Throws HardwareError when the master
/// is unreachable, ConfigError for inconsistent settings.
std::unique_ptr<Ros1Backend> make_ros1_backend(const config::RosSettings& settings);

}  // namespace tissueguard::hw::ros1

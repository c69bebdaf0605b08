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
#include <optional>
#include <string>

#include "tissueguard/core/console_inputs.h"
#include "tissueguard/core/supervision_sink.h"
#include "tissueguard/core/world_clock.h"
#include "tissueguard/hw/ros1/console_teleop.h"
#include "tissueguard/hw/ros1/dvrk_arm.h"
#include "tissueguard/hw/ros1/dvrk_camera.h"
#include "tissueguard/hw/ros_settings.h"

namespace tissueguard::hw::ros1 {

/// The robot's world runs on its own: its clock only tells the time.
class Ros1Backend : public WorldClock {
 public:
  Ros1Backend() = default;
  Ros1Backend(const Ros1Backend&) = delete;
  Ros1Backend& operator=(const Ros1Backend&) = delete;
  ~Ros1Backend() override = default;

  virtual DvrkArm& arm() = 0;
  /// The bimanual task's second arm (observed only); nullptr when ros.second_arm is empty.
  virtual DvrkArm* second_arm() = 0;
  virtual DvrkCamera& camera() = 0;
  virtual ConsoleTeleop& teleop() = 0;
  /// The foot pedals and the operator-present signal of ros.pedal_*_topic and
  /// ros.operator_present_topic (those that are set).
  virtual ConsoleInputs& console_inputs() = 0;
  /// The supervision topics under ros.supervision_namespace; nullptr when it is empty.
  virtual SupervisionSink* supervision() = 0;
  /// The session clock [s] (see above).
  double now_s() const override = 0;
};

/// The dVRK PSM's servo tracking limit: a servo_cp goal farther than this from the measured
/// pose faults the arm (tracking error) [m].
constexpr double kPsmTrackingLimitM = 0.005;
/// A servo_cp step may use at most this share of the tracking limit: the margin covers the
/// arm moving between the loop's read and the command, and rounding (a step clamped to
/// exactly the limit lands a hair beyond it).
constexpr double kServoShareOfTrackingLimit = 0.8;

/// Why the ros: step settings could fault a real PSM (ros.max_step_m above
/// kServoShareOfTrackingLimit x kPsmTrackingLimitM), or nothing. make_ros1_backend()
/// refuses such settings with this text.
std::optional<std::string> step_settings_problem(const hw::RosSettings& settings);

/// Connects to the ROS master (bounded by ros.connect_timeout_s) and builds the backend;
/// the devices still need configure() and activate(). Throws HardwareError when the master
/// is unreachable, ConfigError for inconsistent settings.
std::unique_ptr<Ros1Backend> make_ros1_backend(const hw::RosSettings& settings);

}  // namespace tissueguard::hw::ros1

#pragma once
#include <string>

#include "tissueguard/core/lifecycle.h"
#include "tissueguard/core/pose.h"

namespace tissueguard::hw {

/// CRTK operating states (crtk_msgs/OperatingState.state).
enum class OperatingState { kDisabled, kEnabled, kPaused, kFault };
const char* to_string(OperatingState s);

/// The arm's measured state at one tick. Poses are in the arm's base frame [m].
struct ArmState {
  Pose measured;        ///< measured_cp [m, quaternion]
  double stamp_s{0.0};  ///< time of measured_cp on the session clock [s]; 0 invalid
  OperatingState operating{OperatingState::kDisabled};
  bool homed{false};
  bool busy{false};              ///< a move_cp trajectory is running
  bool connected{false};         ///< heartbeat seen within the backend's timeout
  bool teleop_following{false};  ///< the console teleop streams servo_cp to this arm
  std::string error;             ///< last error text from the device, empty if none
};

/// Limits of the arm that every command is clamped to (by core before it reaches here;
/// backends check again and refuse what is outside).
struct ArmLimits {
  Eigen::Vector3d workspace_min_m{-0.15, -0.15, -0.02};  ///< base frame box [m]
  Eigen::Vector3d workspace_max_m{0.15, 0.15, 0.20};
  double max_step_translation_m{0.01};   ///< per autonomous step [m]
  double max_step_rotation_rad{0.5236};  ///< per autonomous step [rad] (pi/6)
  double max_speed_m_s{0.02};            ///< tool-tip speed [m/s]
};

/// A commanded goal pose: `servo` (reachable in one tick) or `move` (planned trajectory).
enum class CommandKind { kNone, kServo, kMove, kHold };

struct ArmCommand {
  CommandKind kind{CommandKind::kNone};
  Pose goal;  ///< base frame [m]
};

/// One patient-side manipulator.
class Arm : public Lifecycle {
 public:
  virtual std::string name() const = 0;
  virtual ArmState state() const = 0;  ///< as of the last read()
  virtual ArmLimits limits() const = 0;
  /// Queue a command for the next write(). Throws HardwareError on a non-finite pose.
  virtual void command(const ArmCommand& cmd) = 0;
  /// Hand the arm to the surgeon's teleoperation (true) or take it back (false).
  /// Returns false while the hand-over is still in progress (poll again after read()).
  virtual bool set_teleop(bool enabled) = 0;
};

}  // namespace tissueguard::hw

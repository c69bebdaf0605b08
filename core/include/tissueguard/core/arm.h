#pragma once
#include <string>
#include <utility>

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
  bool busy{false};  ///< a move_cp trajectory is running
  /// Session time since which the tool has stayed at rest: measured_cp within the backend's
  /// rest band (SimArm: no motion left) [s]; 0 while it moves or when the backend cannot say.
  /// A real-time loop decides only on a frame taken a settling time after it.
  double at_rest_since_s{0.0};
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
const char* to_string(CommandKind k);  ///< none | servo | move | hold

/// What became of a command (after ros2_control's return_type, with the reason): sent to the
/// device, refused by the arm's own rules (nothing was sent), or failed (the device or the
/// connection). The caller decides what a refusal means; no text is ever parsed for it.
struct CommandResult {
  enum class Status { kSent, kRefused, kError };
  Status status{Status::kSent};
  std::string reason;  ///< why it was refused or failed; empty when sent

  static CommandResult sent() { return {}; }
  static CommandResult refused(std::string why) { return {Status::kRefused, std::move(why)}; }
  static CommandResult error(std::string why) { return {Status::kError, std::move(why)}; }
  bool was_sent() const { return status == Status::kSent; }
  bool was_refused() const { return status == Status::kRefused; }
};
const char* to_string(CommandResult::Status s);  ///< sent | refused | error

/// One patient-side manipulator.
class Arm : public Lifecycle {
 public:
  virtual std::string name() const = 0;
  virtual ArmState state() const = 0;  ///< as of the last read()
  virtual ArmLimits limits() const = 0;
  /// Queue a command for the next write(). Throws HardwareError on a non-finite pose.
  virtual void command(const ArmCommand& cmd) = 0;
  /// Sends the command queued by command(): Lifecycle's write() with its outcome. kSent also
  /// when nothing was queued; kRefused with the arm's reason when its rules keep the command
  /// from the device (limits, state, interlocks); kError when sending failed.
  virtual CommandResult write_command() = 0;
  /// Lifecycle: the outcome is dropped. Whoever acts on it calls write_command() or send().
  void write() final { (void)write_command(); }
  /// command() then write_command(); an exception from either (a non-finite pose, a failed
  /// device) is kError with its text. Call from the thread that runs the control tick.
  CommandResult send(const ArmCommand& cmd);
  /// Hand the arm to the surgeon's teleoperation (true) or take it back (false).
  /// Returns false while the hand-over is still in progress (poll again after read()).
  virtual bool set_teleop(bool enabled) = 0;
};

}  // namespace tissueguard::hw

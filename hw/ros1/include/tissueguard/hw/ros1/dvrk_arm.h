#pragma once
// A dVRK PSM over its CRTK ROS topics (dVRK >= 2.2: PoseStamped; 2.0/2.1: TransformStamped).
//   subscribes  /<arm>/measured_cp, /<arm>/setpoint_cp, /<arm>/operating_state (latched),
//               /<arm>/error, /<arm>/jaw/measured_js, /<pair>/following,
//               /<console>/teleop/enabled
//   publishes   /<arm>/servo_cp and /<arm>/move_cp, /<arm>/hold, /<arm>/state_command,
//               /<arm>/jaw/servo_jp or jaw/move_jp, /<console>/teleop/enable,
//               /<console>/teleop/select and/or select_teleop_psm
// A servo goal goes on servo_cp only when it is within ros.max_step_m and ros.max_step_rad
// of the newest measured_cp (a margin below the PSM's tracking limit); a larger step goes
// on move_cp so that the dVRK plans the trajectory.
// Autonomous commands go out only while the hand-over phase is kAutonomous, the console's
// teleop pair is not following, operating_state is ENABLED and homed, measured_cp is fresh,
// the camera interlock passes and the goal is inside the limits; anything else is refused:
// never sent, write_command() returns kRefused with the reason (and state().error shows it
// until the next hold or sent goal, for the screen; nothing parses it).
// What the arm's topics say is believed from one node only (ros.arm_publisher, else the
// first node seen): a message from any other node is refused and counted.
#include <optional>
#include <string>

#include "tissueguard/core/arm.h"
#include "tissueguard/core/handover.h"

namespace tissueguard::hw::ros1 {

// The hand-over's phases are the pure machine's (tissueguard/core/handover.h).
using hw::Handover;
using hw::to_string;

class DvrkArm : public Arm {
 public:
  virtual Handover handover() const = 0;
  /// Why the arm is in kHold (empty otherwise).
  virtual std::string hold_reason() const = 0;
  /// Leave kHold after the operator resolved it: the phase becomes what the console
  /// reports (kTeleop when teleop is enabled, else kAutonomous once not following).
  virtual void clear_hold() = 0;
  /// measured_cp / setpoint_cp messages dropped because their header stamp was zero.
  virtual long zero_stamps_ignored() const = 0;
  /// Messages on the arm's topics refused because a node other than the one believed sent
  /// them (ros.arm_publisher, else the first node seen): ROS1 lets any node publish.
  virtual long foreign_messages_refused() const = 0;
  /// How many autonomous goals were actually sent on servo_cp/move_cp (logs and tests).
  virtual long commands_sent() const = 0;
  /// Of those, how many went on move_cp (every one with command_topic move_cp; with
  /// servo_cp, the steps larger than ros.max_step_m).
  virtual long moves_sent() const = 0;
  virtual Pose setpoint() const = 0;                  ///< setpoint_cp [m, base frame]
  virtual std::optional<double> jaw_rad() const = 0;  ///< jaw/measured_js position [rad]
  /// Jaw opening [rad] on jaw/servo_jp (or jaw/move_jp with move_cp), same gating as poses.
  virtual void command_jaw(double angle_rad) = 0;
  /// Ask the arm controller for a CRTK state: enable, disable, home, unhome, pause, resume.
  virtual void request_state(const std::string& crtk_command) = 0;
};

}  // namespace tissueguard::hw::ros1

#pragma once
// The hand-over between autonomy and the surgeon's console teleoperation as a pure state
// machine: it reads the console's signals, says what to publish, and times out into a
// hold. The dVRK backend wires it to its topics; tests drive it without ROS.
#include <optional>
#include <string>

namespace tissueguard::hw {

/// Where the hand-over with the console's teleoperation stands.
enum class Handover {
  kAutonomous,  ///< teleop disabled and not following: autonomy may command
  kReleasing,   ///< teleop/enable false sent, waiting for following false
  kHanding,     ///< hold sent, pair selected, teleop/enable true sent, waiting for enabled
  kTeleop,      ///< the console drives the arm; autonomy sends nothing
  kHold,        ///< a wait timed out or the device faulted: nothing is sent until resolved
};
const char* to_string(Handover h);

/// What the console reports (unknown until its first message).
struct HandoverSignals {
  std::optional<bool> teleop_enabled;  ///< <console>/teleop/enabled
  std::optional<bool> following;       ///< <pair>/following
};

/// What to publish now, in this order: hold, select, enable; or disable / unselect.
struct HandoverActions {
  bool hold{false}, select{false}, enable_teleop{false}, disable_teleop{false}, unselect{false};
};

struct HandoverSettings {
  bool release_by_unselect{false};  ///< give the arm back by unselecting the pair
  double timeout_s{5.0};            ///< every wait goes to kHold after this [s]
  std::string pair;                 ///< e.g. MTMR_PSM1 (for the reasons)
  std::string enabled_topic;        ///< e.g. /console/teleop/enabled (for the reasons)
  std::string enable_topic;         ///< e.g. /console/teleop/enable (for the reasons)
};

class HandoverMachine {
 public:
  explicit HandoverMachine(HandoverSettings s = {}) : s_(std::move(s)) {}
  /// One step towards the surgeon (`to_teleop`) or autonomy; true once there. The first
  /// call of a direction fills `actions`; a wait past timeout_s enters kHold, and that
  /// direction then stays refused until clear_hold().
  bool poll(bool to_teleop, const HandoverSignals& signals, double now_s, HandoverActions& actions);
  Handover phase() const { return phase_; }
  const std::string& hold_reason() const { return hold_reason_; }
  /// The phase is not known (start): treat the arm as the surgeon's until released.
  void assume_teleop() { phase_ = Handover::kTeleop; }
  /// Leave kHold after the operator resolved it: the phase becomes what the console reports.
  void clear_hold(const HandoverSignals& signals);

 private:
  HandoverSettings s_;
  Handover phase_{Handover::kAutonomous};
  bool hold_after_teleop_{false};  ///< the direction that timed out (true: handing over)
  double phase_start_s_{0.0};
  std::string hold_reason_;
};

}  // namespace tissueguard::hw

#pragma once
// The one state machine that decides who drives the arm: the autonomous policy or the
// surgeon. See docs/supervision.md for the diagram.
//
//   AUTONOMOUS --request--> REQUESTED --acknowledge--> TELEOP --hand_back--> AUTONOMOUS
//   any but DONE --estop / fault--> HOLD;  HOLD --acknowledge--> TELEOP
//   HOLD --resume (surgeon, fault cleared)--> AUTONOMOUS
//   AUTONOMOUS --converged / step limit--> DONE;  TELEOP --task finished--> DONE
//
// Invariants (tested in tests/supervisor_test.cpp):
//  - an autonomous command is allowed only in AUTONOMOUS, with a frame younger than
//    max_frame_age_s and a decision made on that very frame;
//  - in REQUESTED and HOLD the arm is held;
//  - TELEOP is entered only on the surgeon's acknowledgement;
//  - AUTONOMOUS is re-entered only on the surgeon's word, and re-arms the meta-policy.
#include <string>
#include <vector>

namespace tissueguard {

enum class SupervisorState { kAutonomous, kRequested, kTeleop, kHold, kDone };
const char* to_string(SupervisorState s);
/// The inverse of to_string; throws ConfigError on an unknown name.
SupervisorState supervisor_state_from_string(const std::string& s);

enum class SupervisorEvent {
  kRequest,      ///< the meta-policy asks for the surgeon
  kAcknowledge,  ///< the surgeon takes over (from REQUESTED or HOLD)
  kHandBack,     ///< the surgeon gives the arm back to autonomy (from TELEOP)
  kResume,       ///< the surgeon resumes autonomy after a HOLD whose fault has cleared
  kEstop,        ///< the surgeon's e-stop
  kFault,        ///< camera silent or stale, arm fault, NaN, impossible step, ...
  kConverged,    ///< |p-hat| below the termination threshold
  kStepLimit,    ///< the step budget is spent
  kFinished,     ///< the surgeon reports the task finished (from TELEOP)
};
const char* to_string(SupervisorEvent e);

struct Transition {
  double time_s{0};
  int step{0};
  SupervisorState from{SupervisorState::kAutonomous};
  SupervisorState to{SupervisorState::kAutonomous};
  SupervisorEvent event{SupervisorEvent::kRequest};
  std::string reason;
};

class Supervisor {
 public:
  explicit Supervisor(SupervisorState initial = SupervisorState::kAutonomous);

  SupervisorState state() const { return state_; }
  /// Applies an event. Returns true if it caused a transition; an event that does not
  /// apply in the current state is ignored (and returns false), never an error.
  bool handle(SupervisorEvent event, double time_s, int step, const std::string& reason);
  /// Whether `event` would cause a transition from `state`: the one rule that the
  /// supervisor applies and that a screen asks before it offers or sends an action.
  static bool would_apply(SupervisorState state, SupervisorEvent event);

  /// True when the meta-policy has to start a fresh slope series (after a hand-back or a
  /// resume); cleared by the caller with rearmed().
  bool needs_rearm() const { return needs_rearm_; }
  void rearmed() { needs_rearm_ = false; }

  /// The gate for every autonomous command (see invariants above).
  bool may_command_autonomously(double now_s, double frame_stamp_s, double decision_frame_stamp_s,
                                double max_frame_age_s) const;
  /// True when the arm must be held (REQUESTED, HOLD, DONE).
  bool arm_must_hold() const;
  /// When the current state was entered [s].
  double entered_at_s() const { return entered_at_s_; }
  /// The reason of the last transition.
  const std::string& reason() const { return reason_; }

  const std::vector<Transition>& transitions() const { return transitions_; }

 private:
  SupervisorState state_;
  bool needs_rearm_{false};
  double entered_at_s_{0};
  std::string reason_;
  std::vector<Transition> transitions_;
};

}  // namespace tissueguard

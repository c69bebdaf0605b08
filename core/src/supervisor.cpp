#include "tissueguard/core/supervisor.h"

#include "tissueguard/core/error.h"

namespace tissueguard {

const char* to_string(SupervisorState s) {
  switch (s) {
    case SupervisorState::kAutonomous: return "AUTONOMOUS";
    case SupervisorState::kRequested: return "REQUESTED";
    case SupervisorState::kTeleop: return "TELEOP";
    case SupervisorState::kHold: return "HOLD";
    case SupervisorState::kDone: return "DONE";
  }
  return "UNKNOWN";
}

SupervisorState supervisor_state_from_string(const std::string& s) {
  for (SupervisorState st : {SupervisorState::kAutonomous, SupervisorState::kRequested, SupervisorState::kTeleop,
                             SupervisorState::kHold, SupervisorState::kDone})
    if (s == to_string(st)) return st;
  throw ConfigError("'" + s + "' is not a supervisor state (AUTONOMOUS, REQUESTED, TELEOP, HOLD, DONE)");
}

const char* to_string(SupervisorEvent e) {
  switch (e) {
    case SupervisorEvent::kRequest: return "request";
    case SupervisorEvent::kAcknowledge: return "acknowledge";
    case SupervisorEvent::kHandBack: return "hand_back";
    case SupervisorEvent::kResume: return "resume";
    case SupervisorEvent::kEstop: return "estop";
    case SupervisorEvent::kFault: return "fault";
    case SupervisorEvent::kConverged: return "converged";
    case SupervisorEvent::kStepLimit: return "step_limit";
    case SupervisorEvent::kFinished: return "finished";
  }
  return "unknown";
}

Supervisor::Supervisor(SupervisorState initial) : state_(initial) {}

namespace {
using S = SupervisorState;
using E = SupervisorEvent;

// The transition table. Anything not listed leaves the state unchanged.
bool next_state(S from, E event, S& to) {
  if (from == S::kDone) return false;  // terminal
  switch (event) {
    case E::kEstop:
    case E::kFault:
      if (from == S::kHold) return false;  // already held; keep the first reason
      to = S::kHold;
      return true;
    case E::kRequest:
      if (from != S::kAutonomous) return false;
      to = S::kRequested;
      return true;
    case E::kAcknowledge:
      if (from != S::kRequested && from != S::kHold) return false;
      to = S::kTeleop;
      return true;
    case E::kHandBack:
      if (from != S::kTeleop) return false;
      to = S::kAutonomous;
      return true;
    case E::kResume:
      if (from != S::kHold) return false;
      to = S::kAutonomous;
      return true;
    case E::kConverged:
    case E::kStepLimit:
      if (from != S::kAutonomous) return false;
      to = S::kDone;
      return true;
    case E::kFinished:
      if (from != S::kTeleop) return false;
      to = S::kDone;
      return true;
  }
  return false;
}
}  // namespace

bool Supervisor::handle(SupervisorEvent event, double time_s, int step, const std::string& reason) {
  SupervisorState to = state_;
  if (!next_state(state_, event, to)) return false;
  transitions_.push_back(Transition{time_s, step, state_, to, event, reason});
  // Autonomy resumed on the surgeon's word: the old slope series describes a tissue state
  // the surgeon has since changed, so u(t) restarts (t = 0 is the first new estimate).
  if (to == SupervisorState::kAutonomous) needs_rearm_ = true;
  state_ = to;
  entered_at_s_ = time_s;
  reason_ = reason;
  return true;
}

bool Supervisor::would_apply(SupervisorState state, SupervisorEvent event) {
  SupervisorState to = state;
  return next_state(state, event, to);
}

bool Supervisor::may_command_autonomously(double now_s, double frame_stamp_s,
                                          double decision_frame_stamp_s,
                                          double max_frame_age_s) const {
  if (state_ != SupervisorState::kAutonomous) return false;
  if (needs_rearm_) return false;
  if (!(frame_stamp_s > 0)) return false;  // zero stamp: invalid data
  if (now_s - frame_stamp_s > max_frame_age_s) return false;
  if (now_s < frame_stamp_s - 1e-9) return false;  // a frame from the future: clock fault
  return decision_frame_stamp_s == frame_stamp_s;
}

bool Supervisor::arm_must_hold() const {
  return state_ == SupervisorState::kRequested || state_ == SupervisorState::kHold ||
         state_ == SupervisorState::kDone;
}

}  // namespace tissueguard

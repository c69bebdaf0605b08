#include "tissueguard/core/handover.h"

#include <cstdio>

namespace tissueguard::hw {

const char* to_string(Handover h) {
  switch (h) {
    case Handover::kAutonomous:
      return "AUTONOMOUS";
    case Handover::kReleasing:
      return "RELEASING";
    case Handover::kHanding:
      return "HANDING";
    case Handover::kTeleop:
      return "TELEOP";
    case Handover::kHold:
      return "HOLD";
  }
  return "UNKNOWN";
}

bool HandoverMachine::poll(bool to_teleop, const HandoverSignals& sig, double now_s,
                           HandoverActions& out) {
  const Handover target = to_teleop ? Handover::kTeleop : Handover::kAutonomous;
  const Handover moving = to_teleop ? Handover::kHanding : Handover::kReleasing;
  if (phase_ == target) return true;
  if (phase_ == Handover::kHold && hold_after_teleop_ == to_teleop) {
    return false;  // this direction timed out: the operator resolves it (clear_hold)
  }
  if (phase_ != moving) {
    if (to_teleop) {
      // Stop commanding, freeze the arm, select the pair and let the console drive it.
      out.hold = out.select = out.enable_teleop = true;
    } else if (s_.release_by_unselect) {
      out.unselect = true;
    } else {
      out.disable_teleop = true;
    }
    phase_ = moving;
    phase_start_s_ = now_s;
    hold_reason_.clear();
  }
  bool done = false;
  if (to_teleop) {
    done = sig.teleop_enabled.value_or(false);
  } else {
    // Released when the pair no longer streams servo_cp; a pair that never reported
    // following has never streamed.
    done = !sig.following.value_or(false) &&
           (s_.release_by_unselect || !sig.teleop_enabled.value_or(false));
  }
  if (done) {
    phase_ = target;
    return true;
  }
  if (now_s - phase_start_s_ > s_.timeout_s) {
    char t[32];
    std::snprintf(t, sizeof t, "%.1f", s_.timeout_s);
    hold_after_teleop_ = to_teleop;
    phase_ = Handover::kHold;
    if (to_teleop) {
      hold_reason_ = "console did not confirm " + s_.enabled_topic + " true within " + t +
                     " s of selecting " + s_.pair;
    } else {
      hold_reason_ =
          "teleop " + s_.pair + " still " +
          (sig.following.value_or(false) ? std::string("following") : std::string("enabled")) +
          " " + t + " s after " +
          (s_.release_by_unselect ? std::string("unselecting it") : s_.enable_topic + " false");
    }
  }
  return false;
}

void HandoverMachine::clear_hold(const HandoverSignals& sig) {
  if (phase_ != Handover::kHold) return;
  hold_reason_.clear();
  phase_ = sig.teleop_enabled.value_or(false) || sig.following.value_or(false)
               ? Handover::kTeleop
               : Handover::kAutonomous;
}

}  // namespace tissueguard::hw

#pragma once
// A deliberate foot-pedal gesture. At the dVRK the surgeon answers "take over?" with the
// feet, and a foot resting on a pedal must not answer for them: only a press that starts
// after the question was asked counts, and only as the configured gesture (a tap: press and
// release within tap_max_s; or a hold: pressed for hold_s). Pure logic, no ROS: the dVRK
// backend feeds it sensor_msgs/Joy samples, the simulated backend and headless scripts feed
// it scripted presses. Not thread-safe: one owner (the session's tick).
#include <optional>
#include <string>

namespace tissueguard {

struct PedalGestureOptions {
  enum class Kind { kTap, kHold };
  Kind kind{Kind::kTap};
  double tap_max_s{0.6};  ///< tap: released within this long after the press [s]
  double hold_s{0.5};     ///< hold: pressed this long [s]
};

/// "tap" | "hold"; throws ConfigError on others.
PedalGestureOptions::Kind parse_pedal_gesture(const std::string& s);
const char* to_string(PedalGestureOptions::Kind k);

class PedalGesture {
 public:
  explicit PedalGesture(PedalGestureOptions options = {});

  /// Starts listening at `t_s`: a press already down, or one that began earlier, never
  /// completes the gesture; the pedal has to be released and pressed again.
  void arm(double t_s);
  /// Stops listening (the question is no longer open).
  void disarm();
  bool armed() const { return armed_; }

  /// One pedal sample (its state at `t_s`; repeated samples are fine). Returns true once,
  /// at the sample that completes the gesture; the detector then disarms itself.
  bool update(bool pressed, double t_s);
  /// For a hold, time passes without samples: true once when the held press reaches hold_s.
  bool poll(double t_s);

  /// Why the last press did not count, for the screen and the record (empty when none).
  const std::string& last_refusal() const { return refusal_; }
  /// True when the last update() ended, while armed, a press that did not count.
  bool refused() const { return refused_; }

 private:
  PedalGestureOptions o_;
  bool armed_{false};
  double armed_at_s_{0};
  bool down_{false};
  bool down_counts_{false};  ///< the current press began while armed
  double down_at_s_{0};
  std::string refusal_;
  bool refused_{false};
};

}  // namespace tissueguard

#pragma once
// The surgeon console's inputs besides the master arms: the foot pedals mapped to the
// supervisor's questions and the operator-present signal (head sensor). A backend that has
// them (dvrk: sensor_msgs/Joy topics) hands out what arrived; the session applies it at its
// tick through the same gates as a key (PedalGesture, presence).
#include <string>
#include <vector>

namespace tissueguard::hw {

struct ConsoleInput {
  /// kTissueReady: the operator says the tissue is reset and the next trial may start (a
  /// protocol's ready prompt, between episodes; a session ignores it).
  /// kVerdict: the operator's own verdict on a protocol trial's outcome (value: the shape is
  /// right), between episodes.
  enum class Kind { kAcknowledgePedal, kHandBackPedal, kOperatorPresent, kTissueReady, kVerdict };
  Kind kind{Kind::kAcknowledgePedal};
  bool value{false};  ///< pedal pressed / operator present
  double stamp_s{0};  ///< when it arrived, on the backend's session clock [s]
  /// What acted, for the record: "pedal" (a foot pedal or the head sensor) or "topic" (an
  /// acting topic a script publishes, ros.acting_topics); empty: "pedal".
  std::string source{};
  std::string topic{};      ///< the ROS topic it came on (empty: not over ROS)
  std::string publisher{};  ///< the node that published it (ROS caller id; empty: not over ROS)
};

class ConsoleInputs {
 public:
  virtual ~ConsoleInputs() = default;
  /// Everything received since the last call, oldest first. Thread-safe (filled from the
  /// backend's callback thread, drained from the session's tick).
  virtual std::vector<ConsoleInput> drain() = 0;
};

}  // namespace tissueguard::hw

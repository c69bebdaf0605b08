#pragma once
// Where the supervisor's state, each step's uncertainty and the hand-over events go besides
// the episode record, for the lab's other tools (dVRK: ROS topics, docs/dvrk.md). The
// session calls it with the very values it writes into the record, at the same moments.
#include <limits>
#include <string>

namespace tissueguard::hw {

/// One autonomous decision's uncertainty, as in the record's step line.
struct SupervisionStep {
  double time_s{0};  ///< session clock [s]
  int step{0};       ///< servo steps so far
  int t{0};          ///< index in the current autonomous segment
  double var_p_mm2{0}, var_r_rad{0};
  double u_p_mm2{std::numeric_limits<double>::quiet_NaN()};  ///< NaN at t = 0
  double u_r_rad{std::numeric_limits<double>::quiet_NaN()};
  double threshold_p_mm2{0}, threshold_r_rad{0};
  bool checked{false};  ///< the meta-policy judged this step
  bool request{false};  ///< ... and asked for the surgeon
};

class SupervisionSink {
 public:
  virtual ~SupervisionSink() = default;
  /// The supervisor entered `state` (AUTONOMOUS, REQUESTED, ...) for `reason`.
  virtual void state(const std::string& state, const std::string& reason, int step,
                     double time_s) = 0;
  virtual void step(const SupervisionStep& s) = 0;
  /// A request, a hand-over or a surgeon input: `kind` names it (the record's kind or event).
  virtual void event(const std::string& kind, const std::string& text, int step, double time_s) = 0;
  /// A protocol waits for the tissue to be reset for trial `trial` of `trials`, on the captured
  /// goal `goal_file`; the lab answers with ConsoleInput::Kind::kTissueReady.
  virtual void trial_reset(const std::string& goal_file, int trial, int trials) {
    (void)goal_file, (void)trial, (void)trials;
  }
};

}  // namespace tissueguard::hw

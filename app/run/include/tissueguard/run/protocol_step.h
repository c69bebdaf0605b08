#pragma once
// The options of one phase of the paper's protocol (docs/protocol.md), as a headless
// script's `protocol:` block or the console's flags give them.
#include <string>

namespace tissueguard::run {

/// The paper's protocol over a trial list of captured goals (docs/protocol.md): each trial
/// returns the arm to its goal's start pose, waits for the lab's "tissue reset, ready", runs,
/// and is written to OUT as a row of eval's trial schema (OUT/trials.jsonl, summary.json), so
/// that `calibrate --trials OUT` and `eval --report OUT` read it. Resumable: a goal whose row
/// for this phase is in OUT/trials.jsonl is not run again.
struct ProtocolStep {
  /// calibration: the policy alone (requests never); supervised: the meta-policy live, the
  /// surgeon answering, and a policy-alone label run on each goal it requested on.
  std::string phase{"supervised"};
  std::string group;  ///< the trials' group in the run directory (default: the phase)
  /// How the lab says "tissue reset, ready": topic (<ros.supervision_namespace>/protocol/
  /// ready), pedal (the acknowledge pedal), after_s (a scripted lab: ready_after_s), none.
  /// Default: topic on the dvrk backend, none elsewhere.
  std::string ready;
  double ready_after_s{0};      ///< ready after_s: the wait [s]
  double ready_timeout_s{600};  ///< no ready within this: the run stops, the arm held [s]
  bool label_runs{true};        ///< supervised: the label run on requested goals
  /// After each label run, ask the operator whether the shape is right: none, topic
  /// (<ns>/protocol/verdict, std_msgs/Bool), pedal (acknowledge: yes, hand-back: no), key
  /// (the console: y/n, and the topic and pedals too).
  std::string verdict{"none"};
  double verdict_timeout_s{600};  ///< no verdict within this: the run stops [s]
  /// What decides "intervention needed": camera (default) or operator (needs verdict).
  std::string label{"camera"};
};

}  // namespace tissueguard::run

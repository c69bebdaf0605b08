#pragma once
#include <vector>
// The seam between the servo loop and whatever predicts member outputs: the LibTorch
// ensemble in production, MC dropout for the comparison, or a scripted fake in unit tests.
#include <string>

#include "tissueguard/core/member_prediction.h"
#include "tissueguard/core/network_input.h"

namespace tissueguard {

/// Wall-clock cost of one prediction, per stage [ms].
struct PredictionTimings {
  double geometry_ms{0};  ///< FPS, kNN grouping, density (shared by all members)
  double encoder_ms{0};
  std::vector<double> level_ms;  ///< encoder_ms by set-abstraction level, both towers [ms]
  double head_ms{0};
  double total_ms{0};
};

struct PolicyOutput {
  MemberPredictions members;
  PredictionTimings timings;
};

class Policy {
 public:
  Policy() = default;
  Policy(const Policy&) = delete;
  Policy& operator=(const Policy&) = delete;
  virtual ~Policy() = default;
  /// Points per cloud the network expects.
  virtual int points() const = 0;
  /// Input channels of the current cloud (4 single-arm, 5 bimanual).
  virtual int current_channels() const = 0;
  /// Number of members (or MC samples) per prediction.
  virtual int members() const = 0;
  /// One prediction per member. Must not return non-finite values silently: the caller
  /// checks, but implementations may throw ModelError.
  virtual PolicyOutput predict(const NetworkInput& input) = 0;
  /// A short description for logs and the episode header (architecture, members, source).
  virtual std::string describe() const = 0;
  /// What names the weights: an ensemble's absolute directory and its manifest's CRC
  /// ("DIR (manifest crc32 XXXXXXXX)"); empty for a policy without such files.
  virtual std::string identity() const { return ""; }
};

}  // namespace tissueguard

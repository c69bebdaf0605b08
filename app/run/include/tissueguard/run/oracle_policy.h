#pragma once
// The world's upper bound: a policy that knows the goal. It predicts the exact motion from
// the arm's measured pose to the scenario's next goal waypoint (the simulated surgeon's
// waypoints), optionally with Gaussian action noise, and reads nothing of the clouds. Run in
// the servo loop in place of the network, it tells what a perfect network would reach with
// the loop's clamp, step limit and stopping rule, and, with noise, how accurate the network
// must be. Simulation only: a real robot has no goal waypoints.
#include <Eigen/Geometry>
#include <random>
#include <string>
#include <vector>

#include "tissueguard/core/arm.h"
#include "tissueguard/core/policy.h"

namespace tissueguard::run {

struct OracleNoise {
  double translation_mm{0};  ///< per-axis standard deviation of the translation [mm]
  double rotation_deg{0};    ///< per-axis standard deviation of the rotation vector [deg]
  /// Never rotate: what a policy that learnt no rotation at all can reach.
  bool translation_only{false};
};

class OraclePolicy : public Policy {
 public:
  /// `arm` must outlive the policy; `waypoints` in the arm's base frame, last = the goal.
  /// Throws ConfigError when there is no waypoint.
  OraclePolicy(const hw::Arm* arm, std::vector<Eigen::Isometry3d> waypoints, OracleNoise noise,
               std::uint64_t seed, int points, int channels);
  int points() const override { return points_; }
  int current_channels() const override { return channels_; }
  /// Two identical members: the oracle has no spread (aggregation needs two).
  int members() const override { return 2; }
  PolicyOutput predict(const NetworkInput& input) override;
  std::string describe() const override;

 private:
  const hw::Arm* arm_;
  std::vector<Eigen::Isometry3d> waypoints_;
  OracleNoise noise_;
  std::mt19937_64 rng_;
  int points_, channels_;
  std::size_t index_{0};  // the waypoint being driven to
};

}  // namespace tissueguard::run

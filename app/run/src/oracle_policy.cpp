#include "tissueguard/run/oracle_policy.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "tissueguard/core/error.h"

namespace tissueguard::run {

namespace {
constexpr double kPi = 3.14159265358979323846;
// An intermediate waypoint counts as reached within these (the loop's own stopping rule
// then ends the motion at the last one).
constexpr double kReachedM = 1e-3;
constexpr double kReachedRad = 1.0 * kPi / 180.0;
}  // namespace

OraclePolicy::OraclePolicy(const hw::Arm* arm, std::vector<Eigen::Isometry3d> waypoints,
                           OracleNoise noise, std::uint64_t seed, int points, int channels)
    : arm_(arm),
      waypoints_(std::move(waypoints)),
      noise_(noise),
      rng_(seed),
      points_(points),
      channels_(channels) {
  if (!arm_) throw ConfigError("policy.kind: oracle needs an arm");
  if (waypoints_.empty())
    throw ConfigError(
        "policy.kind: oracle needs the goal waypoints of a simulated scenario "
        "(backend: sim)");
  if (!(noise_.translation_mm >= 0) || !(noise_.rotation_deg >= 0))
    throw ConfigError("policy.oracle_noise: standard deviations must be >= 0");
}

PolicyOutput OraclePolicy::predict(const NetworkInput&) {
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Isometry3d now = arm_->state().measured.isometry();
  auto remaining = [&](const Eigen::Isometry3d& w) {
    const Eigen::AngleAxisd turn(w.rotation() * now.rotation().transpose());
    return std::make_pair((w.translation() - now.translation()).norm(), std::abs(turn.angle()));
  };
  while (index_ + 1 < waypoints_.size()) {
    const auto [m, rad] = remaining(waypoints_[index_]);
    if (m > kReachedM || rad > kReachedRad) break;
    ++index_;
  }
  const Eigen::Isometry3d& w = waypoints_[index_];
  MemberPrediction p;
  p.translation_mm = 1000.0 * (w.translation() - now.translation());
  p.rotation = noise_.translation_only ? Eigen::Matrix3d::Identity()
                                       : Eigen::Matrix3d(w.rotation() * now.rotation().transpose());
  std::normal_distribution<double> gauss(0.0, 1.0);
  if (noise_.translation_mm > 0)
    p.translation_mm +=
        noise_.translation_mm * Eigen::Vector3d(gauss(rng_), gauss(rng_), gauss(rng_));
  if (noise_.rotation_deg > 0 && !noise_.translation_only) {
    const Eigen::Vector3d v =
        noise_.rotation_deg * kPi / 180.0 * Eigen::Vector3d(gauss(rng_), gauss(rng_), gauss(rng_));
    if (v.norm() > 0)
      p.rotation = Eigen::AngleAxisd(v.norm(), v.normalized()).toRotationMatrix() * p.rotation;
  }
  PolicyOutput out;
  out.members = {p, p};
  out.timings.total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::string OraclePolicy::describe() const {
  char buf[192];
  std::snprintf(buf, sizeof buf,
                "oracle (goal waypoints, %zu), action noise %.2f mm / %.2f deg per axis%s",
                waypoints_.size(), noise_.translation_mm, noise_.rotation_deg,
                noise_.translation_only ? ", translation only" : "");
  return buf;
}

}  // namespace tissueguard::run

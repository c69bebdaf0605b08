#include "tissueguard/core/uncertainty.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <string>

#include "tissueguard/core/error.h"

namespace tissueguard {

double geodesic_angle_rad(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // The relative rotation is A^T B; its angle is acos((tr - 1) / 2). The paper prints
  // tr(R_i R-hat) without the transpose, which is not a distance (it is not zero for
  // R_i = R-hat unless R-hat is an involution), so we use the geodesic form.
  const double c = ((a.transpose() * b).trace() - 1.0) / 2.0;
  return std::acos(std::clamp(c, -1.0, 1.0));
}

Eigen::Matrix3d project_to_rotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  // U V^T can be a reflection (det -1); flipping U's last column (the one paired with the
  // smallest singular value) gives the closest proper rotation.
  if ((u * v.transpose()).determinant() < 0) u.col(2) *= -1.0;
  return u * v.transpose();
}

bool is_rotation(const Eigen::Matrix3d& r, double tolerance) {
  if (!r.allFinite()) return false;
  const double ortho = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  return ortho <= tolerance && std::abs(r.determinant() - 1.0) <= tolerance;
}

MemberPredictions average_over_draws(const std::vector<MemberPredictions>& draws) {
  if (draws.empty()) throw EnsembleError("averaging over draws needs at least one draw");
  if (draws.size() == 1) return draws.front();
  const std::size_t members = draws.front().size();
  MemberPredictions out(members);
  for (std::size_t i = 0; i < members; ++i) {
    Eigen::Vector3d p_sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d r_sum = Eigen::Matrix3d::Zero();
    for (std::size_t k = 0; k < draws.size(); ++k) {
      if (draws[k].size() != members)
        throw EnsembleError("draw " + std::to_string(k) + " has " +
                            std::to_string(draws[k].size()) + " members, draw 0 has " +
                            std::to_string(members));
      const auto& m = draws[k][i];
      if (!m.translation_mm.allFinite() || !m.rotation.allFinite())
        throw EnsembleError("member " + std::to_string(i) + ", draw " + std::to_string(k) +
                            ": non-finite prediction");
      p_sum += m.translation_mm;
      r_sum += m.rotation;
    }
    const double n = static_cast<double>(draws.size());
    out[i] = draws.front()[i];
    out[i].translation_mm = p_sum / n;
    out[i].rotation = project_to_rotation(r_sum / n);
  }
  return out;
}

EnsembleEstimate aggregate(const MemberPredictions& members) {
  if (members.size() < 2)
    throw EnsembleError("ensemble aggregation needs at least 2 members, got " +
                        std::to_string(members.size()));
  const double n = static_cast<double>(members.size());
  Eigen::Vector3d p_sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d r_sum = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < members.size(); ++i) {
    const auto& m = members[i];
    if (!m.translation_mm.allFinite())
      throw EnsembleError("member " + std::to_string(i) + ": non-finite translation");
    if (!m.rotation.allFinite())
      throw EnsembleError("member " + std::to_string(i) + ": non-finite rotation");
    if (!is_rotation(m.rotation))
      throw EnsembleError("member " + std::to_string(i) +
                          ": rotation is not orthonormal with det +1 (tolerance " +
                          std::to_string(kRotationTolerance) + ")");
    p_sum += m.translation_mm;
    r_sum += m.rotation;
  }
  EnsembleEstimate e;
  e.members = static_cast<int>(members.size());
  e.translation_mm = p_sum / n;
  e.rotation = project_to_rotation(r_sum / n);
  for (const auto& m : members) {
    e.var_position_mm2 += (m.translation_mm - e.translation_mm).squaredNorm();
    e.var_rotation_rad += geodesic_angle_rad(m.rotation, e.rotation);
  }
  e.var_position_mm2 /= n;
  e.var_rotation_rad /= n;
  return e;
}

std::optional<VarianceSlope> SlopeTracker::push(const EnsembleEstimate& estimate) {
  var_position_mm2_.push_back(estimate.var_position_mm2);
  var_rotation_rad_.push_back(estimate.var_rotation_rad);
  const std::size_t t = var_position_mm2_.size() - 1;
  if (t == 0) return std::nullopt;
  VarianceSlope u{var_position_mm2_[t] - var_position_mm2_[t - 1],
                  var_rotation_rad_[t] - var_rotation_rad_[t - 1]};
  slopes_.push_back(u);
  return u;
}

void SlopeTracker::reset() {
  var_position_mm2_.clear();
  var_rotation_rad_.clear();
  slopes_.clear();
}

}  // namespace tissueguard

#pragma once
// Ensemble aggregation and predictive variance (the paper's Eqs. 2-6).
// Units, one convention end to end: positions in millimetres (variance in mm^2),
// rotations in radians (Var(R) is a mean geodesic angle in rad).
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "tissueguard/core/member_prediction.h"

namespace tissueguard {

/// Tolerance for accepting a matrix as a rotation: |R^T R - I|_max and |det R - 1|.
/// 1e-4 admits float32 network outputs after Gram-Schmidt (errors ~1e-6) but rejects
/// anything that is visibly not orthonormal.
inline constexpr double kRotationTolerance = 1e-4;

/// The aggregate of N >= 2 member predictions at one step.
struct EnsembleEstimate {
  Eigen::Vector3d translation_mm{Eigen::Vector3d::Zero()};  ///< p-hat = mean p_i [mm]
  Eigen::Matrix3d rotation{Eigen::Matrix3d::Identity()};    ///< R-hat = U V^T [-]
  double var_position_mm2{0.0};  ///< Var(p) = mean |p_i - p-hat|^2 [mm^2]
  double var_rotation_rad{0.0};  ///< Var(R) = mean geodesic angle(R_i, R-hat) [rad]
  int members{0};
};

/// Geodesic angle between two rotations, acos((tr(A^T B) - 1) / 2) [rad], in [0, pi].
double geodesic_angle_rad(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

/// Projection of an arbitrary 3x3 matrix onto SO(3) (closest in Frobenius norm).
Eigen::Matrix3d project_to_rotation(const Eigen::Matrix3d& m);

/// True when `r` is orthonormal with det +1 within kRotationTolerance.
bool is_rotation(const Eigen::Matrix3d& r, double tolerance = kRotationTolerance);

/// Each member's prediction averaged over several samples (draws) of the same view:
/// translation by its mean, rotation by the SVD projection of the mean matrix. `draws[k]`
/// holds every member's prediction on draw k. Throws EnsembleError when there are no
/// draws, when the draws disagree on the member count, or on non-finite values.
MemberPredictions average_over_draws(const std::vector<MemberPredictions>& draws);

/// Aggregates member predictions. Throws EnsembleError on fewer than 2 members,
/// non-finite values or a member rotation that is not a rotation.
EnsembleEstimate aggregate(const MemberPredictions& members);

/// u(t) = [Var_p(t) - Var_p(t-1), Var_R(t) - Var_R(t-1)]: the variance slope.
struct VarianceSlope {
  double position_mm2{0.0};  ///< d Var(p) per step [mm^2/step]
  double rotation_rad{0.0};  ///< d Var(R) per step [rad/step]
};

/// Keeps the variance series of one episode (or one autonomous segment) and its slopes.
/// Step t counts the estimates pushed since the last reset: the first estimate is t = 0
/// and has no slope; u(1) is the first slope, as in the paper.
class SlopeTracker {
 public:
  /// Adds the estimate of the next step and returns its slope (none at t = 0).
  std::optional<VarianceSlope> push(const EnsembleEstimate& estimate);
  /// Forgets the series; the next push is t = 0 again (used on hand-back).
  void reset();
  /// Number of estimates since the last reset.
  int steps() const { return static_cast<int>(var_position_mm2_.size()); }
  const std::vector<double>& var_position_mm2() const { return var_position_mm2_; }
  const std::vector<double>& var_rotation_rad() const { return var_rotation_rad_; }
  const std::vector<VarianceSlope>& slopes() const { return slopes_; }

 private:
  std::vector<double> var_position_mm2_;
  std::vector<double> var_rotation_rad_;
  std::vector<VarianceSlope> slopes_;
};

}  // namespace tissueguard

#pragma once
#include <Eigen/Geometry>
#include <cmath>

namespace tissueguard {

/// A rigid pose in SI units: position in metres, orientation as a unit quaternion
/// (x, y, z, w as on the dVRK's CRTK topics). Which frame it is in is stated where it is used.
struct Pose {
  Eigen::Vector3d position_m{Eigen::Vector3d::Zero()};
  Eigen::Quaterniond orientation{Eigen::Quaterniond::Identity()};

  Eigen::Isometry3d isometry() const {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = orientation.normalized().toRotationMatrix();
    t.translation() = position_m;
    return t;
  }
  static Pose from_isometry(const Eigen::Isometry3d& t) {
    Pose p;
    p.position_m = t.translation();
    p.orientation = Eigen::Quaterniond(t.rotation()).normalized();
    return p;
  }
  bool finite() const { return position_m.allFinite() && orientation.coeffs().allFinite(); }
  /// Finite, with a unit quaternion (within kUnitQuaternionTolerance): a pose that says
  /// where the tool is. A non-unit quaternion ([0,0,0,0], [5,0,0,0]) is no orientation at
  /// all, and normalising it would invent one.
  bool valid() const {
    return finite() && std::abs(orientation.norm() - 1.0) <= kUnitQuaternionTolerance;
  }
  /// How far a quaternion's norm may stray from 1 [-]: float transport and a 6-digit
  /// text record are well inside it.
  static constexpr double kUnitQuaternionTolerance = 1e-3;
};

}  // namespace tissueguard

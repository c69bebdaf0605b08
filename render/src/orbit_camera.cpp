#include "tissueguard/render/orbit_camera.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace tissueguard::render {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

Eigen::Vector3d OrbitCamera::eye_m() const {
  const double ce = std::cos(elevation_rad), se = std::sin(elevation_rad);
  return target_m + distance_m * Eigen::Vector3d(ce * std::cos(azimuth_rad),
                                                 ce * std::sin(azimuth_rad), se);
}

Eigen::Vector3d OrbitCamera::up() const {
  // d(eye)/d(elevation): perpendicular to the viewing direction for every elevation.
  const double ce = std::cos(elevation_rad), se = std::sin(elevation_rad);
  return Eigen::Vector3d(-se * std::cos(azimuth_rad), -se * std::sin(azimuth_rad), ce);
}

Eigen::Matrix4d OrbitCamera::view_matrix() const {
  const Eigen::Vector3d eye = eye_m();
  const Eigen::Vector3d f = (target_m - eye).normalized();
  const Eigen::Vector3d s = f.cross(up()).normalized();
  const Eigen::Vector3d u = s.cross(f);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(eye);
  m(1, 3) = -u.dot(eye);
  m(2, 3) = f.dot(eye);
  return m;
}

Eigen::Matrix4d OrbitCamera::projection_matrix(double aspect) const {
  const double near_m = std::max(1e-4, distance_m * 0.02);
  const double far_m = distance_m * 20.0 + 1.0;
  const double t = 1.0 / std::tan(fov_y_deg * kPi / 360.0);
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = t / aspect;
  p(1, 1) = t;
  p(2, 2) = (far_m + near_m) / (near_m - far_m);
  p(2, 3) = 2.0 * far_m * near_m / (near_m - far_m);
  p(3, 2) = -1.0;
  return p;
}

void OrbitCamera::orbit(double d_azimuth_rad, double d_elevation_rad) {
  azimuth_rad = std::remainder(azimuth_rad + d_azimuth_rad, 2 * kPi);
  elevation_rad = std::clamp(elevation_rad + d_elevation_rad, -kPi / 2, kPi / 2);
}

void OrbitCamera::zoom(double factor) {
  distance_m = std::clamp(distance_m * factor, 0.01, 20.0);
}

}  // namespace tissueguard::render

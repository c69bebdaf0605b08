#pragma once
// A camera that orbits a target point: azimuth about the base z axis, elevation above the
// table plane, distance to the target. Screen "up" is the direction of increasing
// elevation, so a top-down view (elevation 90 deg) stays well defined: at azimuth -90 deg
// it shows +x to the right and +y up.
#include <Eigen/Core>

namespace tissueguard::render {

struct OrbitCamera {
  Eigen::Vector3d target_m{0, 0, 0};  ///< the point looked at [m], base frame
  double azimuth_rad{-1.5707963267948966};  ///< -90 deg: camera on the -y side
  double elevation_rad{0.9};          ///< above the table plane [rad], kept within [-90, 90] deg
  double distance_m{0.5};             ///< from the target [m]
  double fov_y_deg{40.0};             ///< vertical field of view [deg]

  Eigen::Vector3d eye_m() const;
  Eigen::Vector3d up() const;
  /// OpenGL-style view matrix (world -> eye), column-major like glLoadMatrixd expects.
  Eigen::Matrix4d view_matrix() const;
  /// Perspective projection for the given aspect (width / height).
  Eigen::Matrix4d projection_matrix(double aspect) const;

  void orbit(double d_azimuth_rad, double d_elevation_rad);
  void zoom(double factor);  ///< distance *= factor (factor < 1 comes closer)
};

}  // namespace tissueguard::render

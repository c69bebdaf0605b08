#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace tissueguard {

/// A depth frame as the camera gives it: xyz points [m] in the camera's optical frame,
/// possibly with NaN holes (organised sensors), plus the camera->base transform.
struct CameraFrame {
  Eigen::Matrix3Xf points_m;  ///< 3 x N, camera frame [m]; NaN marks "no depth"
  double stamp_s{0.0};        ///< acquisition time on the session clock [s]; 0 = invalid
  std::string frame_id;       ///< e.g. "camera_depth_optical_frame"
  Eigen::Isometry3d base_from_camera{Eigen::Isometry3d::Identity()};  ///< extrinsics
  int width{0};               ///< organised width, 0 when unorganised
  int height{0};
  long sequence{0};           ///< increases by one per new frame (frozen frames repeat it)
};

/// A cloud the network can take: exactly `points` xyz in the robot base frame [m].
struct SampledCloud {
  Eigen::Matrix3Xf points_m;
};

}  // namespace tissueguard

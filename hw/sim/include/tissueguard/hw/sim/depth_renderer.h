#pragma once
// Depth images of the tissue's surface mesh as a pinhole depth camera sees it, by two
// methods: CPU ray casting (a ray per pixel, tested against each triangle whose screen
// bounding box holds the pixel) and OSMesa's depth buffer. Only the tissue is drawn: the
// table and the gripper are not in the image (what segmentation gives a real camera).
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "tissueguard/core/point_cloud.h"

namespace tissueguard::hw::sim {

/// Pinhole camera. The optical frame: z forward, x right, y down (ROS convention).
struct CameraModel {
  Eigen::Isometry3d base_from_camera{Eigen::Isometry3d::Identity()};
  int width{160}, height{120};
  double fx{100}, fy{100}, cx{80}, cy{60};  ///< [px]
  double min_range_m{0.07}, max_range_m{0.6};
  /// A camera at `position` looking at `target` with the image's up direction towards +z of
  /// the base (or +y when looking straight down).
  static CameraModel look_at(const Eigen::Vector3d& position, const Eigen::Vector3d& target,
                             int width, int height, double fov_y_deg, double min_range_m,
                             double max_range_m);
};

enum class RenderMethod { kRaycast, kOsmesa };
RenderMethod parse_render_method(const std::string& s);  ///< throws ConfigError
bool osmesa_available();

/// Depth z [m] per pixel (row-major, width x height), NaN where no surface (or out of range).
/// `x_base` node positions [m], `tris` counter-clockwise seen from outside (back faces culled).
std::vector<float> render_depth(RenderMethod m, const CameraModel& cam,
                                const std::vector<Eigen::Vector3d>& x_base,
                                const std::vector<std::array<int, 3>>& tris);

/// Sensor model: depth noise with standard deviation noise_m * (z / 0.3 m)^2 (stereo depth
/// error grows with the square of the range; `noise_m` is its value at 0.3 m) and a fraction of
/// pixels dropped; deterministic in `seed`.
struct SensorNoise {
  double noise_m{0.0005};
  double dropout_fraction{0.01};
  std::uint64_t seed{1};
};

/// Back-projects a depth image into an organised frame (camera frame, NaN holes).
CameraFrame depth_to_frame(const CameraModel& cam, const std::vector<float>& depth,
                           const SensorNoise& noise, double stamp_s, long sequence);

/// The valid points of a frame in the base frame [m].
std::vector<Eigen::Vector3f> frame_points_base(const CameraFrame& f);

}  // namespace tissueguard::hw::sim

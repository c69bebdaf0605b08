#include "tissueguard/render/scene.h"

#include <algorithm>
#include <cmath>

namespace tissueguard::render {

OrbitCamera fit_camera(const Scene& scene, const OrbitCamera& direction) {
  OrbitCamera cam = direction;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = Eigen::Vector3d::Constant(-1e30);
  bool any = false;
  auto take = [&](const Eigen::Matrix3Xf& c) {
    for (Eigen::Index i = 0; i < c.cols(); ++i) {
      const Eigen::Vector3d p = c.col(i).cast<double>();
      if (!p.allFinite()) continue;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      any = true;
    }
  };
  take(scene.current_m);
  take(scene.goal_m);
  if (!any) return cam;
  cam.target_m = 0.5 * (lo + hi);
  const double radius = std::max(0.02, 0.5 * (hi - lo).norm());
  // The bounding sphere fills about 80 % of the vertical field of view.
  const double half_fov = cam.fov_y_deg * 3.14159265358979323846 / 360.0;
  cam.distance_m = radius / std::sin(half_fov) * 1.15;
  return cam;
}

}  // namespace tissueguard::render

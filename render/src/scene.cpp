#include "tissueguard/render/scene.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace tissueguard::render {

Rgb tool_colour(const SceneStyle& style, std::size_t k) {
  return style.tool_tips.empty() ? Rgb{0.2, 0.85, 0.3} : style.tool_tips[k % style.tool_tips.size()];
}

std::vector<KeyEntry> scene_key(const Scene& scene) {
  const SceneStyle& st = scene.style;
  std::vector<KeyEntry> key;
  if (scene.current_m.cols() > 0) key.push_back({"current view", st.current});
  if (scene.goal_m.cols() > 0) key.push_back({"goal", st.goal});
  if (scene.grasp_point_m) key.push_back({"grasp point", st.grasp});
  const std::size_t tools = scene.tool_tips_m.size();
  for (std::size_t k = 0; k < tools; ++k) {
    key.push_back({tools == 1 ? std::string("tool") : "tool " + std::to_string(k + 1), tool_colour(st, k)});
  }
  return key;
}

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

#pragma once
// What one picture shows: the current and goal clouds, the grasp point, the arms' tool tips
// and a table grid, with the colours and point sizes of the config.
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "tissueguard/render/colour.h"
#include "tissueguard/render/orbit_camera.h"

namespace tissueguard::render {

struct SceneStyle {
  Rgb current{0.85, 0.85, 0.85};
  Rgb goal{0.9, 0.15, 0.1};
  Rgb grasp{0.15, 0.35, 1.0};
  Rgb background{0.06, 0.06, 0.08};
  Rgb grid{0.17, 0.17, 0.19};
  std::vector<Rgb> tool_tips{{0.2, 0.85, 0.3}, {0.95, 0.8, 0.2}};  ///< per arm, cycled
  double point_size_px{3.0};
  double grasp_size_px{9.0};
  double grid_spacing_m{0.02};
  double grid_half_extent_m{0.16};  ///< at most; the grid also stops 2 spacings past the clouds
  bool shade_current_by_height{true};  ///< grey levels by z, for depth on a flat screen
};

struct Scene {
  Eigen::Matrix3Xf current_m;  ///< 3 x N, base frame [m]; may be empty
  Eigen::Matrix3Xf goal_m;     ///< 3 x M, base frame [m]; may be empty
  std::optional<Eigen::Vector3d> grasp_point_m;
  std::vector<Eigen::Vector3d> tool_tips_m;
  std::optional<double> table_z_m;  ///< grid height; default: lowest point of the clouds
  bool show_grid{true};
  SceneStyle style;
};

/// The colour of arm k's tool (the style's list, cycled).
Rgb tool_colour(const SceneStyle& style, std::size_t k);

/// The colour key of what the scene shows (current, goal, grasp point, each tool), in the
/// scene's colours, for the strip under a written picture.
std::vector<KeyEntry> scene_key(const Scene& scene);

/// A camera that frames both clouds from the default viewing direction.
OrbitCamera fit_camera(const Scene& scene, const OrbitCamera& direction = {});

}  // namespace tissueguard::render

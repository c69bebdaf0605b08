#include "tissueguard/render/session_view.h"

#include <cstdio>

namespace tissueguard::render {

Scene scene_from(const loop::SessionSnapshot& s, const SceneStyle& style) {
  Scene scene;
  scene.current_m = s.current_cloud_m;
  scene.goal_m = s.goal_cloud_m;
  if (s.grasp_point_m.allFinite()) scene.grasp_point_m = s.grasp_point_m;
  scene.tool_tips_m = s.tool_tips_m;
  scene.style = style;
  return scene;
}

EpisodeSeries series_from(const loop::SessionSnapshot& s) {
  EpisodeSeries e;
  e.title = caption_from(s);
  e.var_position_mm2 = s.var_position_mm2;
  e.var_rotation_rad = s.var_rotation_rad;
  e.slope_position_mm2 = s.slope_position_mm2;
  e.slope_rotation_rad = s.slope_rotation_rad;
  e.position_threshold_mm2 = s.meta.position_threshold_mm2;
  e.rotation_threshold_rad = s.meta.rotation_threshold_rad;
  e.request_steps = s.request_steps;
  e.handover_steps = s.handover_steps;
  return e;
}

std::string caption_from(const loop::SessionSnapshot& s) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "t %.1f s  step %d  %s", s.now_s, s.step, to_string(s.state));
  std::string out = buf;
  if (!s.backend.empty()) out += "  backend " + s.backend;
  if (!s.scenario.empty()) out += "  scenario " + s.scenario;
  return out;
}

}  // namespace tissueguard::render

#include "tissueguard/config/schema.h"

namespace tissueguard::config {

void bind(Section& s, ConsoleSettings& v) {
  s.field("render_width", v.render_width, {64, 4096});
  s.field("render_height", v.render_height, {64, 4096});
  s.field("point_size_px", v.point_size_px, {0.5, 50});
  s.field("grasp_size_px", v.grasp_size_px, {0.5, 100});
  s.vector("current_colour", v.current_colour, 3, {0, 1});
  s.vector("goal_colour", v.goal_colour, 3, {0, 1});
  s.vector("grasp_colour", v.grasp_colour, 3, {0, 1});
  s.field("snapshot_dir", v.snapshot_dir);
  s.field("bell", v.bell);
  s.field("refresh_hz", v.refresh_hz, {1, 120});
  s.field("jog_step_mm", v.jog_step_mm, {0.1, 20});
  s.field("jog_step_deg", v.jog_step_deg, {0.1, 45});
  s.finish();
}

}  // namespace tissueguard::config

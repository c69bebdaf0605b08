#include "tissueguard/run/console_settings.h"

#include "tissueguard/render/colour.h"

namespace tissueguard::run {

render::SceneStyle scene_style(const config::ConsoleSettings& c) {
  render::SceneStyle style;
  style.current = render::rgb_from(c.current_colour);
  style.goal = render::rgb_from(c.goal_colour);
  style.grasp = render::rgb_from(c.grasp_colour);
  style.point_size_px = c.point_size_px;
  style.grasp_size_px = c.grasp_size_px;
  return style;
}

ui::ConsoleSettings console_settings(const config::ConsoleSettings& c) {
  ui::ConsoleSettings s;
  s.render_width = c.render_width;
  s.render_height = c.render_height;
  s.style = scene_style(c);
  s.snapshot_dir = c.snapshot_dir;
  s.bell = c.bell;
  s.refresh_hz = c.refresh_hz;
  s.jog_step_mm = c.jog_step_mm;
  s.jog_step_deg = c.jog_step_deg;
  return s;
}

}  // namespace tissueguard::run

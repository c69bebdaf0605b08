#include "tissueguard/run/snapshot_writer.h"

#include <filesystem>

#include "tissueguard/loop/session.h"
#include "tissueguard/render/cloud_renderer.h"
#include "tissueguard/render/figures.h"
#include "tissueguard/render/plot.h"
#include "tissueguard/render/png_file.h"
#include "tissueguard/render/scene.h"
#include "tissueguard/render/session_view.h"
#include "tissueguard/run/console_settings.h"

namespace tissueguard::run {

std::string write_final_snapshot(const loop::Session& session, const config::AppConfig& cfg,
                                 const std::string& dir) {
  const loop::SessionSnapshot s = session.snapshot();
  const render::Scene scene = render::scene_from(s, scene_style(cfg.console));
  render::CloudRenderer renderer;
  const render::Image view = renderer.render(scene, render::fit_camera(scene),
                                             cfg.console.render_width, cfg.console.render_height);
  const std::string path = (std::filesystem::path(dir) / "final.png").string();
  render::write_png(path, view, render::caption_from(s), render::scene_key(scene));
  render::write_figure_png(render::episode_figure(render::series_from(s)), 1000, 700,
                           (std::filesystem::path(dir) / "plots.png").string());
  return path;
}

}  // namespace tissueguard::run

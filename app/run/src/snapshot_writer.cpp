#include "tissueguard/run/snapshot_writer.h"

#include <filesystem>

#include "tissueguard/loop/session.h"
#include "tissueguard/render/cloud_renderer.h"
#include "tissueguard/render/figures.h"
#include "tissueguard/render/plot.h"
#include "tissueguard/render/png_file.h"
#include "tissueguard/render/scene.h"
#include "tissueguard/ui/console_view.h"

namespace tissueguard::run {

// The session, its backends and goal capture are the loop's (tg_ui); run modes drive them.
using namespace loop;
using namespace ui;

std::string write_final_snapshot(const Session& session, const config::AppConfig& cfg,
                                 const std::string& dir) {
  const SessionSnapshot s = session.snapshot();
  const render::Scene scene = scene_from(s, cfg.console);
  render::CloudRenderer renderer;
  const render::Image view = renderer.render(scene, render::fit_camera(scene),
                                             cfg.console.render_width, cfg.console.render_height);
  const std::string path = (std::filesystem::path(dir) / "final.png").string();
  render::write_png(path, view, caption_from(s), render::scene_key(scene));
  render::write_figure_png(render::episode_figure(series_from(s)), 1000, 700,
                           (std::filesystem::path(dir) / "plots.png").string());
  return path;
}

}  // namespace tissueguard::run

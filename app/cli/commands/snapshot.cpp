// tissueguard snapshot: current and goal clouds (PCD/PLY) and a grasp point rendered to a
// PNG, for figures.
#if defined(HAVE_TG_CLOUD) && defined(HAVE_TG_RENDER)  // built only when the libraries it needs are in the tree
#include <cmath>
#include <iostream>
#include <sstream>

#include "command.h"
#include "tissueguard/cloud/cloud_file.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/output.h"
#include "tissueguard/render/cloud_renderer.h"
#include "tissueguard/render/png_file.h"

namespace tissueguard::cli {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3Xf base_frame_points(const std::string& path) {
  const CameraFrame f = cloud::load_cloud_file(path);
  // Files hold base-frame xyz; NaN holes of organised clouds are dropped.
  Eigen::Matrix3Xf out(3, f.points_m.cols());
  Eigen::Index n = 0;
  for (Eigen::Index i = 0; i < f.points_m.cols(); ++i)
    if (f.points_m.col(i).allFinite()) {
      out.col(n++) = (f.base_from_camera * f.points_m.col(i).cast<double>()).cast<float>();
    }
  out.conservativeResize(3, n);
  if (n == 0) throw FormatError(path + ": the cloud has no finite point to render");
  return out;
}

int run(Args& args) {
  const std::string current = args.require("current");
  const std::string goal = args.require("goal");
  const std::string out = args.require("out");
  const auto grasp = args.get("grasp");
  const std::string config_path = args.get_or("config", config::default_config_path());
  const config::AppConfig cfg = config::load_app_config(config_path);
  const int width = static_cast<int>(args.get_int("width", cfg.console.render_width, {16, 8192}));
  const int height =
      static_cast<int>(args.get_int("height", cfg.console.render_height, {16, 8192}));
  const double azimuth_deg = args.get_double("azimuth", -90.0, {-360.0, 360.0});
  const double elevation_deg = args.get_double("elevation", 50.0, {-90.0, 90.0});
  const double zoom = args.get_double("zoom", 1.0, {0.0, 1000.0, true, false});
  std::string caption = args.get_or("caption", "");
  const bool no_caption = args.flag("no-caption");
  const bool force = args.flag("force");
  args.finish();
  io::check_output_file(out, "--out", {current, goal, config_path}, force);

  render::Scene scene;
  scene.current_m = base_frame_points(current);
  scene.goal_m = base_frame_points(goal);
  if (grasp) {
    const auto g = parse_points("grasp", *grasp, {-10.0, 10.0}, false).front();
    scene.grasp_point_m = Eigen::Vector3d(g[0], g[1], g[2]);
  }
  scene.style.current = render::rgb_from(cfg.console.current_colour);
  scene.style.goal = render::rgb_from(cfg.console.goal_colour);
  scene.style.grasp = render::rgb_from(cfg.console.grasp_colour);
  scene.style.point_size_px = cfg.console.point_size_px * std::max(1.0, width / 640.0);
  scene.style.grasp_size_px = cfg.console.grasp_size_px * std::max(1.0, width / 640.0);
  render::OrbitCamera direction;
  direction.azimuth_rad = azimuth_deg * kPi / 180.0;
  direction.elevation_rad = elevation_deg * kPi / 180.0;
  render::OrbitCamera camera = render::fit_camera(scene, direction);
  camera.zoom(1.0 / zoom);

  render::CloudRenderer renderer;
  const render::Image img = renderer.render(scene, camera, width, height);
  if (caption.empty() && !no_caption)
    caption = "current " + current + " (" + std::to_string(scene.current_m.cols()) + " pts)  goal " + goal +
              " (" + std::to_string(scene.goal_m.cols()) + " pts)";
  render::write_png(out, img, no_caption ? std::string() : caption,
                    no_caption ? std::vector<render::KeyEntry>{} : render::scene_key(scene));
  std::cout << out << "\n";
  return kExitOk;
}

const Registration reg{
    "snapshot", "render current and goal clouds (PCD/PLY) and a grasp point to PNG",
    "--current A.pcd --goal B.pcd [--grasp X,Y,Z] --out F.png [--force] [flags]\n\n"
    "  Current cloud in grey, goal in red, grasp point in blue (colours and point sizes\n"
    "  from the console section of the config), over a table grid, from an orbit camera\n"
    "  that frames both clouds. Clouds are in the robot base frame [m].\n\n"
    "  --current F      current cloud (PCD or PLY)\n"
    "  --goal F         goal cloud (PCD or PLY)\n"
    "  --grasp X,Y,Z    grasp point [m]\n"
    "  --out F.png      output picture (an existing one is replaced only with --force)\n"
    "  --force          replace an existing --out\n"
    "  --width W        [px] (default console.render_width)\n"
    "  --height H       [px] (default console.render_height)\n"
    "  --azimuth DEG    camera azimuth about z (default -90: camera on the -y side)\n"
    "  --elevation DEG  camera elevation above the table (default 50)\n"
    "  --zoom Z         > 1 comes closer (default 1)\n"
    "  --caption TEXT   caption under the picture (default: the file names)\n"
    "  --no-caption     no caption strip\n"
    "  --config F       configuration for colours and sizes",
    run};

}  // namespace
}  // namespace tissueguard::cli

#endif

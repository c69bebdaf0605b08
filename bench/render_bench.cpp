// Console timings on this machine, as JSON:
//  - OSMesa render of 2 x 1024 points at the snapshot size (640 x 480) and at the console
//    view sizes used for 80x24 and for a large terminal;
//  - chafa conversion of those frames to cells;
//  - the ncurses draw of the cells (to /dev/null through a real terminfo entry), i.e. the
//    same setcchar / extended-pair path the console uses;
//  - frame = render + chafa + draw.
// usage: render_bench [--frames N]
#include <ncurses.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "tissueguard/render/cloud_renderer.h"
#include "tissueguard/ui/console_image.h"

using namespace tissueguard;
using Clock = std::chrono::steady_clock;

namespace {

struct Stats {
  std::vector<double> ms;
  double mean() const {
    double s = 0;
    for (double v : ms) s += v;
    return ms.empty() ? 0 : s / ms.size();
  }
  double pct(double p) const {
    if (ms.empty()) return 0;
    std::vector<double> v = ms;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5))];
  }
};

double since_ms(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

render::Scene slab_scene(std::mt19937& rng) {
  // Two 1024-point clouds shaped like the simulated slab (8 x 8 cm, 1 cm thick).
  render::Scene s;
  std::uniform_real_distribution<float> u(-0.04f, 0.04f), t(0.0f, 0.01f);
  s.current_m.resize(3, 1024);
  s.goal_m.resize(3, 1024);
  for (int i = 0; i < 1024; ++i) {
    const float x = u(rng), y = u(rng);
    s.current_m.col(i) << x, y, 0.01f + t(rng);
    s.goal_m.col(i) << x, y, 0.01f + t(rng) + 0.3f * std::max(0.0f, x);
  }
  s.grasp_point_m = Eigen::Vector3d(0.04, 0, 0.02);
  s.tool_tips_m = {Eigen::Vector3d(0.04, 0, 0.02)};
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 60;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--frames") == 0) frames = std::max(5, std::atoi(argv[i + 1]));

  std::mt19937 rng(7);
  render::CloudRenderer renderer;
  render::Scene scene = slab_scene(rng);
  render::OrbitCamera cam = render::fit_camera(scene);

  struct Case {
    const char* name;
    int cols, rows;  // cell area (0: snapshot only)
    int w, h;
  };
  // 80x24 terminal: the view is 40 x 18 cells; a 230x60 terminal: 115 x 43 (DESIGN's figure).
  std::vector<Case> cases = {{"snapshot_640x480", 0, 0, 640, 480}};
  for (auto [c, r] : {std::pair{40, 18}, std::pair{115, 43}}) {
    Case k{c == 40 ? "view_40x18" : "view_115x43", c, r, 0, 0};
    ui::pixels_for_cells(c, r, 640, 480, k.w, k.h);
    cases.push_back(k);
  }

  // ncurses on /dev/null with a 256-colour terminfo entry.
  FILE* devnull = std::fopen("/dev/null", "w");
  FILE* devin = std::fopen("/dev/null", "r");
  SCREEN* scr = newterm("xterm-256color", devnull, devin);
  if (scr) {
    start_color();
    use_default_colors();
    resizeterm(60, 230);
  }

  std::printf("{\n  \"points\": [1024, 1024],\n  \"frames\": %d,\n  \"colour_pairs\": %d,\n", frames,
              scr ? COLOR_PAIRS : 0);
  bool first = true;
  for (const Case& k : cases) {
    Stats rs, cs, ds, fs;
    ui::ImageToCells conv(ui::CellStyle{ui::CellColours::k240, true, 0.4});
    std::unordered_map<int, int> pairs;
    int next_pair = 32;
    renderer.render(scene, cam, k.w, k.h);  // warm-up
    for (int f = 0; f < frames; ++f) {
      cam.orbit(0.02, 0);  // a new picture each frame, as when the data change
      const auto t0 = Clock::now();
      const render::Image img = renderer.render(scene, cam, k.w, k.h);
      const double r_ms = since_ms(t0);
      rs.ms.push_back(r_ms);
      if (k.cols == 0) continue;
      const auto t1 = Clock::now();
      const ui::CellGrid g = conv.convert(img, k.cols, k.rows);
      const double c_ms = since_ms(t1);
      cs.ms.push_back(c_ms);
      double d_ms = 0;
      if (scr) {
        const auto t2 = Clock::now();
        erase();
        for (int r = 0; r < g.rows; ++r)
          for (int c = 0; c < g.cols; ++c) {
            const ui::Cell& cell = g.at(c, r);
            const int key = (cell.fg + 1) * 512 + (cell.bg + 1);
            auto it = pairs.find(key);
            int pair;
            if (it != pairs.end()) {
              pair = it->second;
            } else {
              pair = next_pair < COLOR_PAIRS ? next_pair++ : 0;
              if (pair) init_extended_pair(pair, cell.fg, cell.bg);
              pairs[key] = pair;
            }
            wchar_t w[2] = {static_cast<wchar_t>(cell.ch), 0};
            cchar_t cc;
            setcchar(&cc, w, A_NORMAL, 0, &pair);
            mvadd_wch(r, c, &cc);
          }
        refresh();
        d_ms = since_ms(t2);
        ds.ms.push_back(d_ms);
      }
      fs.ms.push_back(r_ms + c_ms + d_ms);
    }
    std::printf("%s  \"%s\": {\"width_px\": %d, \"height_px\": %d, \"cols\": %d, \"rows\": %d,\n", first ? "" : ",\n",
                k.name, k.w, k.h, k.cols, k.rows);
    std::printf("    \"render_ms_mean\": %.3f, \"render_ms_p95\": %.3f", rs.mean(), rs.pct(0.95));
    if (k.cols > 0)
      std::printf(",\n    \"chafa_ms_mean\": %.3f, \"chafa_ms_p95\": %.3f,\n    \"draw_ms_mean\": %.3f, "
                  "\"draw_ms_p95\": %.3f,\n    \"frame_ms_mean\": %.3f, \"frame_ms_p95\": %.3f",
                  cs.mean(), cs.pct(0.95), ds.mean(), ds.pct(0.95), fs.mean(), fs.pct(0.95));
    std::printf("}");
    first = false;
  }
  std::printf("\n}\n");
  if (scr) {
    endwin();
    delscreen(scr);
  }
  return 0;
}

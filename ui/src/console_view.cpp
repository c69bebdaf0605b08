#include "tissueguard/ui/console_view.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "tissueguard/render/cloud_renderer.h"
#include "tissueguard/render/png_file.h"

namespace tissueguard::ui {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

ConsoleViewWorker::ConsoleViewWorker(CellStyle style) : style_(style) {
  thread_ = std::thread([this] { loop(); });
}

ConsoleViewWorker::~ConsoleViewWorker() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
    pending_view_.reset();
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void ConsoleViewWorker::request(ViewRequest r) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    pending_view_ = std::move(r);
  }
  cv_.notify_all();
}

void ConsoleViewWorker::snapshot(SnapshotRequest r) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    pending_snapshots_.push_back(std::move(r));
  }
  cv_.notify_all();
}

std::shared_ptr<const ViewFrame> ConsoleViewWorker::frame() const {
  std::lock_guard<std::mutex> lock(mu_);
  return frame_;
}

std::vector<SnapshotResult> ConsoleViewWorker::take_snapshot_results() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<SnapshotResult> out;
  out.swap(results_);
  return out;
}

void ConsoleViewWorker::wait_idle() {
  std::unique_lock<std::mutex> lock(mu_);
  idle_cv_.wait(
      lock, [this] { return stop_ || (!busy_ && !pending_view_ && pending_snapshots_.empty()); });
}

void ConsoleViewWorker::loop() {
  // The GL context and chafa canvas live on this thread only.
  std::unique_ptr<render::CloudRenderer> renderer;
  std::string renderer_error;
  try {
    renderer = std::make_unique<render::CloudRenderer>();
  } catch (const std::exception& e) {
    renderer_error = e.what();
  }
  ImageToCells cells(style_);
  CellStyle pixel_style = style_;
  pixel_style.pixel_cells = true;
  ImageToCells pixel_cells(pixel_style);
  for (;;) {
    std::optional<ViewRequest> view;
    std::optional<SnapshotRequest> snap;
    {
      std::unique_lock<std::mutex> lock(mu_);
      busy_ = false;
      idle_cv_.notify_all();
      cv_.wait(lock, [this] { return stop_ || pending_view_ || !pending_snapshots_.empty(); });
      if (stop_ && pending_snapshots_.empty()) return;
      if (!pending_snapshots_.empty()) {
        snap = std::move(pending_snapshots_.front());
        pending_snapshots_.pop_front();
      } else {
        view = std::move(pending_view_);
        pending_view_.reset();
      }
      busy_ = true;
    }
    if (view) {
      auto f = std::make_shared<ViewFrame>();
      f->key = view->key;
      if (!renderer) {
        f->error = "view unavailable: " + renderer_error;
        f->cells.cols = view->cols;
        f->cells.rows = view->rows;
        f->cells.cells.assign(static_cast<std::size_t>(std::max(0, view->cols * view->rows)),
                              Cell{});
      } else {
        try {
          const auto t0 = std::chrono::steady_clock::now();
          const render::Image img =
              renderer->render(view->scene, view->camera, view->width_px, view->height_px);
          f->render_ms = ms_since(t0);
          const auto t1 = std::chrono::steady_clock::now();
          f->cells = (view->pixel_cells ? pixel_cells : cells).convert(img, view->cols, view->rows);
          f->convert_ms = ms_since(t1);
        } catch (const std::exception& e) {
          f->error = std::string("view failed: ") + e.what();
        }
      }
      std::lock_guard<std::mutex> lock(mu_);
      frame_ = std::move(f);
    }
    if (snap) {
      SnapshotResult res;
      try {
        namespace fs = std::filesystem;
        fs::create_directories(snap->dir);
        const std::string base = (fs::path(snap->dir) / snap->stem).string();
        if (!renderer) throw std::runtime_error(renderer_error);
        const render::Image img =
            renderer->render(snap->scene, snap->camera, snap->width_px, snap->height_px);
        render::write_png(base + "-view.png", img, snap->caption, render::scene_key(snap->scene));
        res.paths.push_back(base + "-view.png");
        render::Figure fig = render::episode_figure(snap->plots);
        render::write_figure_png(fig, 1200, 800, base + "-plots.png");
        res.paths.push_back(base + "-plots.png");
        if (snap->write_state_json) {
          snap->write_state_json(base + "-state.json");
          res.paths.push_back(base + "-state.json");
        }
        res.ok = true;
        res.message = "snapshot written: " + base + "-{view.png,plots.png" +
                      (snap->write_state_json ? ",state.json}" : "}");
      } catch (const std::exception& e) {
        res.message = std::string("snapshot failed: ") + e.what();
      }
      std::lock_guard<std::mutex> lock(mu_);
      results_.push_back(std::move(res));
    }
  }
}

render::Scene scene_from(const loop::SessionSnapshot& s, const config::ConsoleSettings& c) {
  render::Scene scene;
  scene.current_m = s.current_cloud_m;
  scene.goal_m = s.goal_cloud_m;
  if (s.grasp_point_m.allFinite()) scene.grasp_point_m = s.grasp_point_m;
  scene.tool_tips_m = s.tool_tips_m;
  scene.style.current = render::rgb_from(c.current_colour);
  scene.style.goal = render::rgb_from(c.goal_colour);
  scene.style.grasp = render::rgb_from(c.grasp_colour);
  scene.style.point_size_px = c.point_size_px;
  scene.style.grasp_size_px = c.grasp_size_px;
  return scene;
}

render::EpisodeSeries series_from(const loop::SessionSnapshot& s) {
  render::EpisodeSeries e;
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

}  // namespace tissueguard::ui

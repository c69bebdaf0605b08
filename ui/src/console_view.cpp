#include "tissueguard/ui/console_view.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "tissueguard/render/cloud_renderer.h"
#include "tissueguard/render/png_file.h"
#include "tissueguard/render/session_view.h"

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

}  // namespace tissueguard::ui

#pragma once
// The console's worker thread: renders the 3D view (OSMesa) and converts it to cells
// (chafa) off the UI thread, and writes snapshots (PNG view, PNG plots, state JSON) so that
// file I/O never stalls the screen either. Requests replace each other: only the newest
// view request is rendered.
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tissueguard/loop/session.h"
#include "tissueguard/render/figures.h"
#include "tissueguard/render/scene.h"
#include "tissueguard/ui/console_image.h"

namespace tissueguard::ui {

struct ViewRequest {
  long key{0};  ///< identifies what was asked (data revision, camera, size)
  render::Scene scene;
  render::OrbitCamera camera;
  int cols{0}, rows{0};           ///< cell area
  int width_px{0}, height_px{0};  ///< render size
  bool pixel_cells{false};        ///< two pixels a cell (CellStyle::pixel_cells)
};

struct ViewFrame {
  long key{0};
  CellGrid cells;
  double render_ms{0}, convert_ms{0};
  std::string error;  ///< non-empty: the view could not be drawn (shown instead)
};

struct SnapshotRequest {
  render::Scene scene;
  render::OrbitCamera camera;
  int width_px{640}, height_px{480};
  std::string caption;
  render::EpisodeSeries plots;
  std::string dir;   ///< created if missing
  std::string stem;  ///< file names: <stem>-view.png, <stem>-plots.png, <stem>-state.json
  std::function<std::string(const std::string&)> write_state_json;  ///< may be empty
};

struct SnapshotResult {
  bool ok{false};
  std::vector<std::string> paths;
  std::string message;
};

class ConsoleViewWorker {
 public:
  explicit ConsoleViewWorker(CellStyle style);
  ~ConsoleViewWorker();  ///< finishes a snapshot in progress, drops pending view requests
  ConsoleViewWorker(const ConsoleViewWorker&) = delete;
  ConsoleViewWorker& operator=(const ConsoleViewWorker&) = delete;

  void request(ViewRequest r);
  void snapshot(SnapshotRequest r);
  /// The newest finished frame, or null before the first.
  std::shared_ptr<const ViewFrame> frame() const;
  std::vector<SnapshotResult> take_snapshot_results();
  /// Blocks until every queued job is done (tests and the bench only).
  void wait_idle();

 private:
  void loop();
  CellStyle style_;
  mutable std::mutex mu_;
  std::condition_variable cv_, idle_cv_;
  std::optional<ViewRequest> pending_view_;
  std::deque<SnapshotRequest> pending_snapshots_;
  std::shared_ptr<const ViewFrame> frame_;
  std::vector<SnapshotResult> results_;
  bool busy_{false};
  bool stop_{false};
  std::thread thread_;
};

}  // namespace tissueguard::ui

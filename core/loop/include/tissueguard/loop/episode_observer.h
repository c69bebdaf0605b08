#pragma once
// Observers of the control cycle: the episode's record (EpisodeRecorder: episode.jsonl,
// frames.bin and the dVRK supervision topics, which mirror the record's own lines) and its
// bookkeeping (EpisodeObserver: detection's inputs Var(0), u(1) and the first-step progress,
// the hand-overs, the tear, the final distances and the camera's floor, and the summary made
// of them). Neither acts on the arm. Both run on the thread that ticks.
#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/io/episode_record.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/io/frame_log.h"
#include "tissueguard/loop/backend.h"
#include "tissueguard/loop/control_cycle.h"
#include "tissueguard/loop/servo_settings.h"

namespace tissueguard::cloud {
struct PreprocessOptions;  // cloud/preprocess.h
}

namespace tissueguard::loop {

class EpisodeRecorder : public CycleRecord {
 public:
  EpisodeRecorder(const ServoSettings& settings, const Backend& backend);
  /// Creates run_dir, writes the header and the goal as frame 0.
  /// @throw FormatError when the record cannot be opened.
  void open(const std::string& run_dir, const io::EpisodeHeader& header, const CameraFrame& goal);
  /// The cycle whose step and state a line without its own are mirrored with.
  void attach(const ControlCycle& cycle) { cycle_ = &cycle; }
  const std::string& path() const { return path_; }

  // CycleRecord
  std::optional<std::string> write(const nlohmann::json& line) override;
  std::optional<std::string> write_step(const io::StepRecord& line) override;
  long append_frame(const CameraFrame& frame, std::optional<std::string>& failure) override;

 private:
  void mirror(const nlohmann::json& line);
  std::optional<std::string> write_line(const nlohmann::json& line);

  const ServoSettings& servo_;
  const Backend& be_;
  const ControlCycle* cycle_{nullptr};
  std::string path_;
  std::unique_ptr<io::EpisodeRecordWriter> record_;
  std::unique_ptr<io::FrameLogWriter> frames_;  // the frames decided on, for replay
};

class EpisodeObserver : public CycleObserver {
 public:
  EpisodeObserver(const ServoSettings& settings, const Backend& backend,
                  const cloud::PreprocessOptions& pre, int points);
  /// The floor of the success measure: the simulator's second capture of the settled goal
  /// state against the goal (when the backend's probe knows the goal).
  void measure_camera_floor(const Eigen::Matrix3Xf& goal_full, const Eigen::Matrix3Xf& goal_sample);
  void attach(const ControlCycle& cycle) { cycle_ = &cycle; }
  /// Where screen events about the episode (a tear) go.
  void set_event_sink(std::function<void(const std::string&)> sink) { event_ = std::move(sink); }

  // CycleObserver
  void on_transition(const CycleTransition& t) override;
  void on_decision(const StepOutcome& o, const SlopeTracker& slopes, double age_s,
                   double latency_ms) override;
  void on_world_advanced() override;

  /// Judges the final view (a fresh frame, on record, or the last decided view) against the
  /// goal at full resolution; the tear fails the task whatever the view shows.
  void judge_final_view(ControlCycle& cycle, EpisodeRecorder& record,
                        const Eigen::Matrix3Xf& goal_full);
  /// The summary as it stands; `scenario` and `record` name the episode.
  io::EpisodeSummary summary(const std::string& scenario, const std::string& record) const;

  const std::optional<bool>& success() const { return success_; }
  double final_distance_mm() const { return final_distance_mm_; }
  double final_node_distance_mm() const { return final_node_distance_mm_; }

 private:
  void event(const std::string& text) {
    if (event_) event_(text);
  }
  const ServoSettings& servo_;
  const Backend& be_;
  const cloud::PreprocessOptions& pre_;
  const int points_;
  const ControlCycle* cycle_{nullptr};
  std::function<void(const std::string&)> event_;
  std::optional<bool> success_;
  double final_distance_mm_{std::nan("")};          // full resolution: what success is judged on
  double final_distance_sampled_mm_{std::nan("")};  // the same views, sampled to P points
  bool first_segment_{true};  // the decisions so far are of the first autonomous segment
  double view_distance0_mm_{std::nan("")};  // its view-goal distance at t = 0 [mm]
  double view_progress1_{std::nan("")}, view_progress2_{std::nan("")};  // at t = 1, 2 [-]
  double final_node_distance_mm_{std::nan("")};  // sim ground truth (surface nodes)
  long final_frame_index_{-1};                   // frames.bin index of the judged view
  double camera_floor_mm_{std::nan("")};         // sim: two captures of the goal state
  double camera_floor_sampled_mm_{std::nan("")};
  bool tissue_torn_{false};          // sim ground truth, reported in the summary
  std::optional<int> torn_at_step_;  // when the tear was first seen, and who was driving
  std::string torn_while_;
  double final_reference_m_{std::nan("")};
  std::optional<int> requested_at_step_;
  std::vector<io::HandoverRecord> handovers_;
  // Detection's inputs: the first autonomous segment's Var(0) and u(1).
  double var0_p_mm2_{std::nan("")}, var0_r_rad_{std::nan("")};
  double u1_p_mm2_{std::nan("")}, u1_r_rad_{std::nan("")};
  double var_final_p_mm2_{std::nan("")};  // at the segment's last decided step
  double progress1_{std::nan("")};        // the segment's first-step progress ratio
};

}  // namespace tissueguard::loop

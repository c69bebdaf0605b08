#include "tissueguard/loop/episode_observer.h"

#include <cstdio>
#include <filesystem>

#include "tissueguard/cloud/preprocess.h"
#include "tissueguard/cloud/shape_distance.h"
#include "tissueguard/core/error.h"

namespace tissueguard::loop {

using nlohmann::json;
using S = SupervisorState;

EpisodeRecorder::EpisodeRecorder(const ServoSettings& settings, const Backend& backend)
    : servo_(settings), be_(backend) {}

void EpisodeRecorder::open(const std::string& run_dir, const io::EpisodeHeader& header,
                           const CameraFrame& goal) {
  std::filesystem::create_directories(run_dir);
  path_ = (std::filesystem::path(run_dir) / "episode.jsonl").string();
  record_ = std::make_unique<io::EpisodeRecordWriter>(path_);
  const json h = io::to_json(header);
  record_->write(h);
  mirror(h);
  frames_ = std::make_unique<io::FrameLogWriter>(
      (std::filesystem::path(run_dir) / "frames.bin").string());
  frames_->append(goal);  // index 0: the goal
}

// The supervision topics (dVRK) carry what the record says, taken from the record's own
// lines so that the two can never differ.
void EpisodeRecorder::mirror(const json& line) {
  if (!be_.supervision) return;
  const int step = cycle_ ? cycle_->step() : 0;
  const std::string kind = line.value("kind", "");
  const double t = line.value("time_s", be_.now_s());
  const int st = line.value("step", step);
  if (kind == "header") {
    const S state = cycle_ ? cycle_->supervisor().state() : S::kAutonomous;
    be_.supervision->state(to_string(state), "episode started", step, be_.now_s());
  } else if (kind == "transition") {
    const std::string to = line.value("to", "");
    be_.supervision->state(to, line.value("reason", ""), st, t);
    be_.supervision->event(line.value("event", "transition"),
                           line.value("from", "") + " -> " + to + ": " + line.value("reason", ""),
                           st, t);
  } else if (kind == "surgeon_input") {
    be_.supervision->event(
        "surgeon_input",
        line.value("source", "") + " " + line.value("action", "") +
            (line.value("accepted", false) ? " accepted"
                                           : " not counted: " + line.value("reason", "")),
        st, t);
  } else if (kind == "presence") {
    be_.supervision->event(
        "presence", line.value("present", false) ? "operator present" : "operator away", st, t);
  }
}

std::optional<std::string> EpisodeRecorder::write_step(const io::StepRecord& line) {
  if (be_.supervision) {
    hw::SupervisionStep s;
    s.time_s = line.time_s;
    s.step = line.step;
    s.t = line.t;
    s.var_p_mm2 = line.var_p_mm2;
    s.var_r_rad = line.var_r_rad;
    s.u_p_mm2 = line.u_p_mm2.value_or(std::nan(""));
    s.u_r_rad = line.u_r_rad.value_or(std::nan(""));
    s.threshold_p_mm2 = servo_.meta.position_threshold_mm2;
    s.threshold_r_rad = servo_.meta.rotation_threshold_rad;
    s.checked = line.checked;
    s.request = line.request;
    be_.supervision->step(s);
  }
  return write_line(io::to_json(line));
}

std::optional<std::string> EpisodeRecorder::write(const json& line) {
  mirror(line);
  return write_line(line);
}

std::optional<std::string> EpisodeRecorder::write_line(const json& line) {
  if (!record_) return std::nullopt;
  try {
    record_->write(line);
  } catch (const FormatError& e) {
    // Once failed, the record takes nothing more: the cycle holds the arm.
    record_.reset();
    return std::string(e.what());
  }
  return std::nullopt;
}

long EpisodeRecorder::append_frame(const CameraFrame& frame, std::optional<std::string>& failure) {
  if (!frames_) return -1;
  try {
    return frames_->append(frame);
  } catch (const FormatError& e) {
    frames_.reset();
    failure = e.what();
    return -1;
  }
}

EpisodeObserver::EpisodeObserver(const ServoSettings& settings, const Backend& backend,
                                 const cloud::PreprocessOptions& pre, int points)
    : servo_(settings), be_(backend), pre_(pre), points_(points) {}

void EpisodeObserver::measure_camera_floor(const Eigen::Matrix3Xf& goal_full,
                                           const Eigen::Matrix3Xf& goal_sample) {
  if (!be_.sim || !be_.probe_knows_goal) return;
  const Eigen::Matrix3Xf again = cloud::filter_frame(be_.sim->goal_frame_again(), pre_);
  camera_floor_mm_ = cloud::shape_distance(again, goal_full).chamfer_mm;
  camera_floor_sampled_mm_ =
      cloud::shape_distance(cloud::farthest_points(again, points_), goal_sample).chamfer_mm;
}

void EpisodeObserver::on_transition(const CycleTransition& t) {
  handovers_.push_back(
      {t.step, to_string(t.from), to_string(t.to), to_string(t.event), t.reason, t.time_s});
  if (t.to == S::kRequested && !requested_at_step_) requested_at_step_ = t.step;
}

void EpisodeObserver::on_decision(const StepOutcome& o, const SlopeTracker&, double, double) {
  // Detection is scored on the first autonomous segment: a t = 0 after it starts another.
  if (o.t == 0 && !std::isnan(var0_p_mm2_)) first_segment_ = false;
  if (first_segment_) {
    if (o.t == 0) view_distance0_mm_ = o.view_distance_mm.value_or(std::nan(""));
    if (o.view_progress && (o.t == 1 || o.t == 2))
      (o.t == 1 ? view_progress1_ : view_progress2_) = o.view_progress->ratio();
  }
  if (o.t == 0 && std::isnan(var0_p_mm2_)) {
    var0_p_mm2_ = o.estimate.var_position_mm2;
    var0_r_rad_ = o.estimate.var_rotation_rad;
  }
  if (!requested_at_step_) var_final_p_mm2_ = o.estimate.var_position_mm2;
  if (o.t == 1 && o.slope && std::isnan(u1_p_mm2_)) {
    u1_p_mm2_ = o.slope->position_mm2;
    u1_r_rad_ = o.slope->rotation_rad;
    if (o.progress) progress1_ = o.progress->ratio();
  }
}

// Sim ground truth, recorded and never acted on: the step at which the tissue tore and who
// was driving then (checked after each advance of the world), so that a failure can be put
// down to the policy or to the surgeon.
void EpisodeObserver::on_world_advanced() {
  if (torn_at_step_ || !be_.sim || !be_.sim->tissue_torn() || !cycle_) return;
  torn_at_step_ = cycle_->step();
  torn_while_ = to_string(cycle_->supervisor().state());
  event("the simulated tissue tore (the FEM mesh broke down) while " + torn_while_ +
        "; the trial is a failure");
}

// Success is judged on the final view as the camera shows it, pre-processed, with every kept
// point of it and of the goal (a sample of each would measure the sampling too). The judged
// frame goes on record, so that the outcome can be recomputed and replayed.
void EpisodeObserver::judge_final_view(ControlCycle& cycle, EpisodeRecorder& record,
                                       const Eigen::Matrix3Xf& goal_full) {
  try {
    cycle.world_before_sensing();
    if (be_.camera) be_.camera->read();
    auto f = be_.camera ? be_.camera->latest() : std::nullopt;
    if (f && f->sequence != cycle.last_sequence()) {
      std::optional<std::string> failure;
      final_frame_index_ = record.append_frame(*f, failure);
      if (failure) event("frame log failed: " + *failure);
      if (auto failed = record.write({{"kind", "final_frame"},
                                      {"time_s", be_.now_s()},
                                      {"step", cycle.step()},
                                      {"frame_index", final_frame_index_},
                                      {"stamp_s", f->stamp_s},
                                      {"sequence", f->sequence}}))
        cycle.transition(SupervisorEvent::kFault, "episode record failed: " + *failed);
      Eigen::Matrix3Xf full = cloud::filter_frame(*f, pre_);
      Eigen::Matrix3Xf sampled = cloud::farthest_points(full, points_);
      cycle.set_last_view(std::move(full), std::move(sampled));
    } else if (cycle.last_view().cols() > 0) {
      event("no new frame after the last step: success is judged on the last decided view");
    }
    if (cycle.last_view().cols() > 0 && goal_full.cols() > 0) {
      final_distance_mm_ = cloud::shape_distance(cycle.last_view(), goal_full).chamfer_mm;
      const auto sampled = cloud::shape_distance(cycle.last_sample(), cycle.goal_sample());
      final_distance_sampled_mm_ = sampled.chamfer_mm;
      final_reference_m_ = sampled.reference_m;
      success_ = final_distance_mm_ < servo_.success_chamfer_mm;
    }
  } catch (const std::exception& e) {
    event(std::string("final distance unavailable: ") + e.what());
  }
  if (be_.sim && be_.probe_knows_goal) final_node_distance_mm_ = be_.sim->node_distance_mm();
  on_world_advanced();
  if (torn_at_step_) {
    // A torn tissue is a failed task whatever the view shows.
    tissue_torn_ = true;
    success_ = false;
  }
}

io::EpisodeSummary EpisodeObserver::summary(const std::string& scenario,
                                            const std::string& record) const {
  io::EpisodeSummary s;
  s.scenario = scenario;
  s.steps = cycle_ ? cycle_->step() : 0;
  s.requested_at_step = requested_at_step_;
  s.handover = handovers_;
  s.success = success_;
  s.success_chamfer_mm = servo_.success_chamfer_mm;
  s.final_distance_mm = final_distance_mm_;
  s.final_distance_sampled_mm = final_distance_sampled_mm_;
  s.final_node_distance_mm = final_node_distance_mm_;
  s.final_frame_index = final_frame_index_;
  s.camera_floor_mm = camera_floor_mm_;
  s.camera_floor_sampled_mm = camera_floor_sampled_mm_;
  s.final_reference_distance_m = final_reference_m_;
  s.final_state = cycle_ ? to_string(cycle_->supervisor().state()) : "";
  s.tissue_torn = tissue_torn_;
  s.tissue_torn_at_step = torn_at_step_;
  s.tissue_torn_while = torn_while_;
  s.record = record;
  s.var0_p_mm2 = var0_p_mm2_;
  s.var0_r_rad = var0_r_rad_;
  s.u1_p_mm2 = u1_p_mm2_;
  s.u1_r_rad = u1_r_rad_;
  s.var_final_p_mm2 = var_final_p_mm2_;
  s.progress1 = progress1_;
  s.view_distance0_mm = view_distance0_mm_;
  s.view_progress1 = view_progress1_;
  s.view_progress2 = view_progress2_;
  return s;
}

}  // namespace tissueguard::loop

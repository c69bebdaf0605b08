// The session: the control cycle (control_cycle.h) with its observers (episode_observer.h),
// the surgeon's inputs, the screen's snapshot and the thread that ticks.
#include "tissueguard/loop/session.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <utility>

#include "session_impl.h"
#include "tissueguard/cloud/preprocess.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/io/output.h"
#include "tissueguard/loop/tick_pacer.h"

namespace tissueguard::loop {

using nlohmann::json;
using S = SupervisorState;
using E = SupervisorEvent;

cloud::PreprocessOptions preprocess_options(const CloudSettings& c) {
  cloud::PreprocessOptions o;
  o.crop_min_m = {c.crop_min_m[0], c.crop_min_m[1], c.crop_min_m[2]};
  o.crop_max_m = {c.crop_max_m[0], c.crop_max_m[1], c.crop_max_m[2]};
  o.remove_table_plane = c.remove_table_plane;
  o.table_distance_m = c.table_distance_m;
  o.remove_outliers = c.remove_outliers;
  o.outlier_neighbours = c.outlier_neighbours;
  o.outlier_stddev = c.outlier_stddev;
  o.min_valid_points = c.min_valid_points;
  o.manipulation_neighbours = c.manipulation_neighbours;
  return o;
}
bool Session::Impl::tick() {
  if (finished) return false;
  cycle->start_tick();
  apply_pedals_and_presence();
  apply_inputs();
  bool hold_autonomy;
  {
    std::lock_guard<std::mutex> lock(mutex);
    hold_autonomy = paused || screen_hold;
  }
  const CycleResult r = cycle->run(hold_autonomy);
  update_snapshot(r.arm);
  if (r.state == S::kDone) {
    finish_episode(cycle->supervisor().reason());
    return false;
  }
  return true;
}

void Session::Impl::update_snapshot(const hw::ArmState& a) {
  std::lock_guard<std::mutex> lock(mutex);
  const Supervisor& sup = cycle->supervisor();
  snap.now_s = now();
  // The true age of the last frame decided on: it keeps growing when the camera stops.
  if (cycle->last_frame_stamp() > 0) snap.frame_age_s = snap.now_s - cycle->last_frame_stamp();
  snap.state = sup.state();
  snap.state_reason = sup.reason();
  snap.state_since_s = sup.entered_at_s();
  snap.step = cycle->step();
  snap.meta = servo.meta;
  snap.tool_tips_m.clear();
  snap.tool_tips_m.push_back(a.measured.position_m);
  if (be.second_arm) snap.tool_tips_m.push_back(be.second_arm->state().measured.position_m);
  auto grasps = be.current_grasps_m();
  if (!grasps.empty()) snap.grasp_point_m = grasps.front();
  // DONE holds the arm: only a trajectory still running (move_cp) is motion then.
  snap.arm_moving =
      sup.state() == S::kDone ? a.busy : cycle->moving() || a.busy || sup.state() == S::kAutonomous;
  snap.paused = paused;
  snap.teleop_following = a.teleop_following;  // the console's own flag, nothing inferred
  snap.teleop_source =
      sup.state() == S::kTeleop && cycle->teleop() ? cycle->teleop()->describe() : "";
  ++snap.revision;
}

void Session::Impl::finish_episode(const std::string& why) {
  if (finished) return;
  finished = true;
  episode->judge_final_view(*cycle, *recorder, goal_full);
  const std::optional<bool>& success = episode->success();
  char buf[160];
  std::snprintf(buf, sizeof buf, "episode finished (%s): %s, Chamfer %.2f mm (threshold %.2f mm)",
                why.c_str(), success ? (*success ? "success" : "failure") : "unknown",
                episode->final_distance_mm(), servo.success_chamfer_mm);
  on_event(buf);
  write_record({{"kind", "summary"}, {"summary", io::to_json(summary())}});
  std::lock_guard<std::mutex> lock(mutex);
  snap.finished = true;
  snap.success = success;
  snap.final_distance_mm = episode->final_distance_mm();
  snap.final_node_distance_mm = episode->final_node_distance_mm();
  ++snap.revision;
}

io::EpisodeHeader Session::Impl::header() const {
  io::EpisodeHeader h;
  h.config_file = opt.config_file;
  h.backend = be.kind;
  h.backend_description = be.description;
  h.scenario = opt.scenario_name;
  h.trial_seed = opt.backend.trial_seed;
  h.policy = policy->describe();
  h.points = policy->points();
  h.members = policy->members();
  const MetaPolicyConfig& m = servo.meta;
  h.meta_requests = to_string(m.requests);
  h.meta_mode = to_string(m.mode);
  h.meta_steps = to_string(m.steps);
  h.meta_step_list = m.step_list;
  h.position_threshold_mm2 = m.position_threshold_mm2;
  h.rotation_threshold_rad = m.rotation_threshold_rad;
  h.completion_check = m.completion_check;
  h.completion_threshold_mm2 = m.completion_threshold_mm2;
  h.progress_check = m.progress_check;
  h.progress_min_ratio = m.progress_min_ratio;
  h.view_check = m.view_check;
  h.view_min_ratio = m.view_min_ratio;
  h.view_min_distance_mm = m.view_min_distance_mm;
  h.view_last_step = m.view_last_step;
  h.thresholds_file = servo.thresholds_file;
  h.max_translation_m = servo.limits.max_translation_m;
  h.max_rotation_rad = servo.limits.max_rotation_rad;
  h.max_steps = servo.max_steps;
  h.termination_mm = servo.termination_mm;
  h.step_gain = servo.step_gain;
  h.input_draws = servo.cloud.input_draws;
  h.success_chamfer_mm = servo.success_chamfer_mm;
  h.goal_file = be.goal_file;
  h.goal_captured_at = be.goal_captured_at;
  h.config_crc32 = opt.config_crc32;
  h.scenario_crc32 = opt.scenario_crc32;
  h.thresholds_crc32 = opt.thresholds_crc32;
  return h;
}

Session::Session(ServoSettings settings, Backend backend, std::unique_ptr<Policy> policy,
                 SessionOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.servo = std::move(settings);
  m.be = std::move(backend);
  m.policy = std::move(policy);
  m.opt = std::move(options);
  if (!m.be.arm || !m.be.camera) throw HardwareError("backend has no arm or no camera");
  if (!m.policy) throw ModelError("session started without a policy");
  m.pre = preprocess_options(m.servo.cloud);
  m.acknowledge_pedal = PedalGesture(m.servo.surgeon.pedal);
  m.hand_back_pedal = PedalGesture(m.servo.surgeon.pedal);
  if (m.be.goal_preprocessed) {
    // A captured goal is the pre-processed view already: a second table fit would take the
    // tissue's own top for the table.
    m.goal_full = m.be.goal.points_m;
    if (m.goal_full.cols() < m.pre.min_valid_points)
      throw CloudError(m.be.goal_file + ": the captured goal has " +
                       std::to_string(m.goal_full.cols()) +
                       " points, fewer than servo.cloud.min_valid_points (" +
                       std::to_string(m.pre.min_valid_points) + ")");
  } else {
    m.goal_full = cloud::filter_frame(m.be.goal, m.pre);
  }
  m.recorder = std::make_unique<EpisodeRecorder>(m.servo, m.be);
  m.episode = std::make_unique<EpisodeObserver>(m.servo, m.be, m.pre, m.policy->points());
  m.cycle = std::make_unique<ControlCycle>(m.servo, m.be, *m.policy, m.goal_full, *m.recorder, m);
  m.recorder->attach(*m.cycle);
  m.episode->attach(*m.cycle);
  m.episode->set_event_sink([&m](const std::string& text) { m.on_event(text); });
  m.episode->measure_camera_floor(m.goal_full, m.cycle->goal_sample());
  m.recorder->open(m.opt.run_dir, m.header(), m.be.goal);

  m.be.arm->configure();
  m.be.camera->configure();
  if (m.be.second_arm) m.be.second_arm->configure();
  m.be.arm->activate();
  m.be.camera->activate();
  if (m.be.second_arm) m.be.second_arm->activate();
  // Autonomy starts only once the backend has taken the arm from teleoperation.
  m.be.arm->set_teleop(false);

  std::lock_guard<std::mutex> lock(m.mutex);
  m.snap.goal_cloud_m = m.cycle->goal_sample();
  m.snap.backend = m.be.description;
  m.snap.scenario = m.opt.scenario_name;
  m.snap.policy = m.policy->describe();
  m.snap.policy_identity = m.policy->identity();
  m.snap.simulated_backend = m.be.simulated;
  m.snap.presence_required = m.servo.surgeon.presence_required;
  m.snap.meta = m.servo.meta;
  m.snap.record_path = m.recorder->path();
}

Session::~Session() {
  stop();
  try {
    impl_->cycle->hold_arm();
    impl_->be.arm->deactivate();
    impl_->be.camera->deactivate();
    if (impl_->be.second_arm) impl_->be.second_arm->deactivate();
  } catch (...) {
    // Destructors must not throw; the backends hold on deactivate themselves.
  }
}

bool Session::tick() { return impl_->tick(); }

void Session::start() {
  if (impl_->running.exchange(true)) return;
  impl_->thread = std::thread([this] {
    Impl& m = *impl_;
    // Paced at servo.rate_hz even in fast mode, so that a surgeon can follow the steps;
    // the simulated world's clock advances by one period per idle tick as well.
    TickPacer pacer(m.servo.rate_hz);
    while (m.running) {
      bool more = true;
      try {
        more = m.tick();
      } catch (const std::exception& e) {
        m.transition(E::kFault, std::string("unexpected error: ") + e.what());
      }
      if (!more) {
        // Keep serving inputs-free snapshots; the episode is over.
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        continue;
      }
      pacer.wait();
    }
  });
}

void Session::stop() {
  if (!impl_->running.exchange(false)) return;
  if (impl_->thread.joinable()) impl_->thread.join();
}

SessionSnapshot Session::snapshot() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->snap;
}

namespace {
void push(Session::Impl& m, Input in) {
  std::lock_guard<std::mutex> lock(m.mutex);
  m.inputs.push_back({in});
}
}  // namespace

void Session::acknowledge() { push(*impl_, Input::kAcknowledge); }
void Session::hand_back() { push(*impl_, Input::kHandBack); }
void Session::estop() { push(*impl_, Input::kEstop); }
void Session::resume() { push(*impl_, Input::kResume); }
void Session::delegate_to_simulated_surgeon() { push(*impl_, Input::kDelegate); }
void Session::pedal(PedalAction action, bool pressed) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->pedal_samples.push_back({action, pressed});
}
void Session::set_operator_present(bool present) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->presence_samples.push_back(present);
}
void Session::set_paused(bool paused) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->paused = paused;
}
void Session::interrupt(const std::string& reason) {
  Impl& m = *impl_;
  if (m.finished) return;
  m.transition(E::kFault, "interrupted: " + reason);
  io::EpisodeSummary s = m.summary();
  s.interrupted = reason;
  m.write_record({{"kind", "summary"}, {"summary", io::to_json(s)}});
}

void Session::set_screen_hold(bool held) {
  bool changed;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    changed = impl_->screen_hold != held;
    impl_->screen_hold = held;
    impl_->snap.screen_hold = held;
    ++impl_->snap.revision;
  }
  if (changed)
    impl_->on_event(held ? "autonomy held: the screen cannot show the state"
                         : "the screen shows the state: autonomy may continue");
}
void Session::jog(const Eigen::Vector3d& dpos_m, const Eigen::Vector3d& drot_rad) {
  impl_->keyboard.jog(dpos_m, drot_rad);
}
void Session::inject_fault(const std::string& fault, double value) {
  if (!impl_->be.sim) throw HardwareError("this backend cannot inject faults");
  impl_->be.sim->inject(fault, value);
  impl_->on_event("fault injected: " + fault);
}

std::string Session::write_state_json(const std::string& path) const {
  SessionSnapshot s = snapshot();
  json j = {{"time_s", s.now_s},
            {"state", to_string(s.state)},
            {"reason", s.state_reason},
            {"state_since_s", s.state_since_s},
            {"step", s.step},
            {"frame_age_s", s.frame_age_s},
            {"decision_latency_ms", s.decision_latency_ms},
            {"var_p_mm2", s.var_position_mm2},
            {"var_r_rad", s.var_rotation_rad},
            {"u_p_mm2", s.slope_position_mm2},
            {"u_r_rad", s.slope_rotation_rad},
            {"thresholds",
             {{"position_mm2", s.meta.position_threshold_mm2},
              {"rotation_rad", s.meta.rotation_threshold_rad},
              {"mode", to_string(s.meta.mode)}}},
            {"events", s.events},
            {"backend", s.backend},
            {"scenario", s.scenario},
            {"policy", s.policy},
            {"record", s.record_path}};
  io::write_file(path, j.dump(2) + "\n");
  return path;
}

io::EpisodeSummary Session::summary() const { return impl_->summary(); }
SupervisorState Session::state() const { return impl_->state(); }
int Session::step() const { return impl_->cycle->step(); }
bool Session::finished() const { return impl_->finished; }
const std::string& Session::record_path() const { return impl_->recorder->path(); }
double Session::now_s() const { return impl_->now(); }

void SurgeonDriver::before_tick(Session& session) {
  const double now = session.now_s();
  const SupervisorState st = session.state();
  if (st == SupervisorState::kRequested) {
    if (requested_at_ < 0) requested_at_ = now;
    if (steps_at_first_request_ < 0) steps_at_first_request_ = session.step();
    if (o_.answers && now - requested_at_ >= o_.acknowledge_after_s) session.acknowledge();
  } else {
    requested_at_ = -1;
  }
  if (st == SupervisorState::kTeleop) {
    if (teleop_at_ < 0) teleop_at_ = now;
    if (o_.hand_back && now - teleop_at_ >= o_.teleop_for_s) session.hand_back();
  } else {
    teleop_at_ = -1;
  }
}

}  // namespace tissueguard::loop

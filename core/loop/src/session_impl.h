#pragma once
// Session::Impl, shared by the session's files (session.cpp: composition, the tick, the
// snapshot, the public API; session_inputs.cpp: the surgeon's inputs). Private to tg_loop.
#include <atomic>
#include <cstdio>
#include <deque>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tissueguard/cloud/preprocess.h"
#include "tissueguard/core/pedal.h"
#include "tissueguard/loop/control_cycle.h"
#include "tissueguard/loop/episode_observer.h"
#include "tissueguard/loop/session.h"

namespace tissueguard::loop {

namespace session_detail {

/// Keyboard jogging in TELEOP: each jog moves the goal once by the given delta.
class KeyboardTeleop : public hw::Teleop {
 public:
  std::optional<Pose> next_goal(const Pose& measured, double) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pending_pos_.isZero() && pending_rot_.isZero()) return std::nullopt;
    Pose goal = measured;
    goal.position_m += pending_pos_;
    if (!pending_rot_.isZero()) {
      Eigen::AngleAxisd aa(pending_rot_.norm(), pending_rot_.normalized());
      goal.orientation = Eigen::Quaterniond(aa * measured.orientation).normalized();
    }
    pending_pos_.setZero();
    pending_rot_.setZero();
    return goal;
  }
  bool finished() const override { return false; }
  std::string describe() const override { return "keyboard"; }
  void jog(const Eigen::Vector3d& dp, const Eigen::Vector3d& dr) {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_pos_ += dp;
    pending_rot_ += dr;
  }

 private:
  std::mutex mutex_;
  Eigen::Vector3d pending_pos_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d pending_rot_{Eigen::Vector3d::Zero()};
};

enum class Input { kAcknowledge, kHandBack, kEstop, kResume, kDelegate };

// Where a surgeon input came from, for the record: console (a key or a headless script),
// pedal, or topic (an acting topic, ros.acting_topics), with the ROS topic and the node that
// published it (empty when not over ROS).
struct InputOrigin {
  std::string source{"console"};
  std::string topic{};
  std::string publisher{};
};

// An input waiting for the next tick, with where it came from; `retry`: a hand-back the
// backend asked to retry, whose gates were passed already.
struct QueuedInput {
  Input input;
  InputOrigin origin{};
  bool retry{false};
};

struct PedalSample {
  PedalAction action;
  bool pressed;
  double stamp_s{-1};  // on the session clock; < 0: when applied
  InputOrigin origin{"pedal"};
};

}  // namespace session_detail

using namespace session_detail;

// Session::Impl is the session's own observer of the cycle (the screen's snapshot and the
// pedals' gestures), ahead of which it tells the episode's bookkeeping.
struct Session::Impl : CycleObserver {
  using json = nlohmann::json;
  using S = SupervisorState;
  using E = SupervisorEvent;

  ServoSettings servo;
  Backend be;
  std::unique_ptr<Policy> policy;
  SessionOptions opt;
  cloud::PreprocessOptions pre;
  Eigen::Matrix3Xf goal_full;  // pre-processed goal [m], every kept point (success test)
  KeyboardTeleop keyboard;
  std::unique_ptr<EpisodeRecorder> recorder;
  std::unique_ptr<EpisodeObserver> episode;
  std::unique_ptr<ControlCycle> cycle;

  // Guards snap and the inputs below; the rest belongs to the thread that ticks.
  mutable std::mutex mutex;
  SessionSnapshot snap;
  std::deque<QueuedInput> inputs;
  std::deque<PedalSample> pedal_samples;
  std::deque<bool> presence_samples;  // operator-present samples not yet applied, oldest first
  bool paused{false};
  bool screen_hold{false};  // the console cannot show the state: no autonomous command

  std::optional<bool> operator_present;             // unknown until the first sample
  PedalGesture acknowledge_pedal, hand_back_pedal;  // set from servo.surgeon in the constructor
  InputOrigin acknowledge_press{"pedal"}, hand_back_press{"pedal"};  // each gesture's last press
  std::thread thread;
  std::atomic<bool> running{false};
  bool finished{false};

  double now() const { return be.now_s(); }
  S state() const { return cycle->supervisor().state(); }
  bool transition(E ev, const std::string& reason) { return cycle->transition(ev, reason); }
  void write_record(const json& line) {
    if (auto failure = recorder->write(line))
      transition(E::kFault, "episode record failed: " + *failure);
  }

  // CycleObserver
  void on_event(const std::string& text) override {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%8.2f s  step %2d  ", now(), cycle ? cycle->step() : 0);
    std::lock_guard<std::mutex> lock(mutex);
    snap.events.push_back(buf + text);
    if (snap.events.size() > 200) snap.events.erase(snap.events.begin());
    ++snap.revision;
  }
  void on_transition(const CycleTransition& t) override {
    episode->on_transition(t);
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (t.to == S::kRequested) snap.request_steps.push_back(t.step);
      if (t.to == S::kTeleop || (t.from == S::kTeleop && t.to == S::kAutonomous))
        snap.handover_steps.push_back(t.step);
    }
    arm_pedals(t.to);
  }
  /// The screen's copy of a decision: the frame's age, the latency, Var and u(t) so far, and
  /// the segment's first-step progress once judged.
  void on_decision(const StepOutcome& o, const SlopeTracker& slopes, double age_s,
                   double latency_ms) override {
    episode->on_decision(o, slopes, age_s, latency_ms);
    std::lock_guard<std::mutex> lock(mutex);
    if (o.t == 0) snap.progress1 = std::nan("");
    if (o.progress) snap.progress1 = o.progress->ratio();
    snap.frame_age_s = age_s;
    snap.decision_latency_ms = latency_ms;
    snap.var_position_mm2 = slopes.var_position_mm2();
    snap.var_rotation_rad = slopes.var_rotation_rad();
    snap.slope_position_mm2.clear();
    snap.slope_rotation_rad.clear();
    for (const auto& u : slopes.slopes()) {
      snap.slope_position_mm2.push_back(u.position_mm2);
      snap.slope_rotation_rad.push_back(u.rotation_rad);
    }
    snap.current_cloud_m = cycle->last_sample();
    ++snap.revision;
  }
  void on_world_advanced() override { episode->on_world_advanced(); }

  // The pedals answer the question the state asks, and only a press after it was asked.
  void arm_pedals(S s) {
    if (s == S::kRequested || s == S::kHold)
      acknowledge_pedal.arm(now());
    else
      acknowledge_pedal.disarm();
    if (s == S::kTeleop)
      hand_back_pedal.arm(now());
    else
      hand_back_pedal.disarm();
  }

  void record_input(const InputOrigin& from, const std::string& action, bool accepted,
                    const std::string& reason) {
    json line = {{"kind", "surgeon_input"}, {"time_s", now()},  {"step", cycle->step()},
                 {"source", from.source},   {"action", action}, {"accepted", accepted},
                 {"reason", reason}};
    // Over ROS any node can publish: the record says which one acted.
    if (!from.topic.empty()) line["topic"] = from.topic;
    if (!from.publisher.empty()) line["publisher"] = from.publisher;
    write_record(line);
  }

  // Why an acting input must not count now (presence_required and the operator not seen at
  // the console), or nothing.
  std::optional<std::string> operator_absent() const {
    if (!servo.surgeon.presence_required || operator_present == true) return std::nullopt;
    return std::string(operator_present ? "the operator is not at the console (head sensor)"
                                        : "no operator-present signal yet (head sensor)");
  }

  void drain_console_inputs(std::deque<PedalSample>& samples, std::deque<bool>& presence);
  void apply_presence(const std::deque<bool>& presence);
  void apply_pedals_and_presence();
  void apply_inputs();
  void apply_input(const QueuedInput& q);
  void apply_hand_back(const QueuedInput& q, const std::string& by);
  bool tick();
  void update_snapshot(const hw::ArmState& a);
  void finish_episode(const std::string& why);
  io::EpisodeSummary summary() const {
    return episode->summary(opt.scenario_name, recorder->path());
  }
  io::EpisodeHeader header() const;
};

}  // namespace tissueguard::loop

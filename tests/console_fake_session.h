#pragma once
// A scripted stand-in for the session, for console tests only: autonomous steps on a
// timer whose positional slope rises over its threshold at a chosen step (an intervention
// request), then reacts to the surgeon's commands like the supervisor does.
#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <mutex>

#include "tissueguard/ui/console_port.h"

namespace tissueguard::ui::testing {

class FakeSession final : public ConsolePort {
 public:
  explicit FakeSession(int request_at_step = 3, double step_period_s = 0.25)
      : request_at_(request_at_step),
        period_s_(step_period_s),
        t0_(std::chrono::steady_clock::now()) {
    // A 32 x 32 slab 8 cm square at z = 2 cm; the goal is the same slab lifted on its +x side.
    slab_.resize(3, 1024);
    goal_.resize(3, 1024);
    for (int i = 0; i < 32; ++i)
      for (int j = 0; j < 32; ++j) {
        const float x = -0.04f + 0.08f * i / 31, y = -0.04f + 0.08f * j / 31;
        slab_.col(i * 32 + j) << x, y, 0.02f;
        goal_.col(i * 32 + j) << x, y, 0.02f + 0.3f * std::max(0.0f, x);
      }
    grasp_ = Eigen::Vector3d(0.04, 0.0, 0.02);
    s_.backend = "sim";
    s_.scenario = "fake";
    s_.policy = "scripted";
    s_.simulated_backend = true;
    s_.state_reason = "start";
    s_.meta.position_threshold_mm2 = -0.310;
    s_.meta.rotation_threshold_rad = -0.487;
    s_.var_position_mm2 = {4.0};
    s_.var_rotation_rad = {0.60};
    push_event("start: AUTONOMOUS");
  }

  loop::SessionSnapshot snapshot() const override {
    std::lock_guard<std::mutex> lock(mu_);
    const_cast<FakeSession*>(this)->advance();
    loop::SessionSnapshot out = s_;
    const float lift = static_cast<float>(std::min(1.0, progress_));
    out.current_cloud_m = slab_ + lift * (goal_ - slab_);
    out.current_cloud_m.colwise() += offset_.cast<float>();
    out.goal_cloud_m = goal_;
    out.grasp_point_m = grasp_ + offset_;
    out.tool_tips_m = {grasp_ + offset_};
    return out;
  }
  void acknowledge() override {
    transition_if({SupervisorState::kRequested, SupervisorState::kHold}, SupervisorState::kTeleop,
                  "surgeon acknowledged");
  }
  void hand_back() override {
    std::lock_guard<std::mutex> lock(mu_);
    if (s_.state != SupervisorState::kTeleop) return;
    set_state(SupervisorState::kAutonomous, "surgeon handed back");
    s_.handover_steps.push_back(s_.step);
    rearmed_ = true;
  }
  void estop() override {
    transition_if(
        {SupervisorState::kAutonomous, SupervisorState::kRequested, SupervisorState::kTeleop},
        SupervisorState::kHold, "e-stop (surgeon)");
  }
  void resume() override {
    transition_if({SupervisorState::kHold}, SupervisorState::kAutonomous, "surgeon resumed");
  }
  void set_screen_hold(bool h) override {
    std::lock_guard<std::mutex> lock(mu_);
    s_.screen_hold = h;
    ++s_.revision;
  }
  void set_paused(bool p) override {
    std::lock_guard<std::mutex> lock(mu_);
    s_.paused = p;
    ++s_.revision;
  }
  void jog(const Eigen::Vector3d& dp, const Eigen::Vector3d&) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (s_.state != SupervisorState::kTeleop) return;
    offset_ += dp;
    ++jogs_;
    ++s_.revision;
    push_event("jog " + std::to_string(dp.x() * 1000) + " " + std::to_string(dp.y() * 1000) + " " +
               std::to_string(dp.z() * 1000) + " mm");
  }
  void delegate_to_simulated_surgeon() override {
    std::lock_guard<std::mutex> lock(mu_);
    if (s_.state != SupervisorState::kTeleop) return;
    progress_ = 1.0;
    offset_.setZero();
    s_.finished = true;
    s_.success = true;
    s_.final_distance_mm = 0.8;
    set_state(SupervisorState::kDone, "simulated surgeon finished the task");
  }
  void stop() override {
    std::lock_guard<std::mutex> lock(mu_);
    stopped_ = true;
  }
  std::string write_state_json(const std::string& path) const override {
    std::lock_guard<std::mutex> lock(mu_);
    std::ofstream f(path);
    f << "{\"state\": \"" << to_string(s_.state) << "\", \"step\": " << s_.step << "}\n";
    return path;
  }
  int jogs() const {
    std::lock_guard<std::mutex> lock(mu_);
    return jogs_;
  }
  bool stopped() const {
    std::lock_guard<std::mutex> lock(mu_);
    return stopped_;
  }

 private:
  double now() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }
  void push_event(const std::string& e) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f s  step %d  ", now(), s_.step);
    s_.events.push_back(buf + e);
  }
  void set_state(SupervisorState to, const std::string& why) {
    push_event(std::string(to_string(s_.state)) + " -> " + to_string(to) + ": " + why);
    s_.state = to;
    s_.state_reason = why;
    s_.state_since_s = now();
    s_.arm_moving = false;
    ++s_.revision;
  }
  void transition_if(std::initializer_list<SupervisorState> from, SupervisorState to,
                     const std::string& why) {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto f : from)
      if (s_.state == f) {
        set_state(to, why);
        return;
      }
  }
  // Autonomous steps on the clock.
  void advance() {
    s_.now_s = now();
    s_.frame_age_s = 0.03;
    if (s_.state != SupervisorState::kAutonomous || s_.paused || s_.screen_hold) return;
    s_.arm_moving = true;
    while (s_.now_s >= next_step_s_) {
      next_step_s_ += period_s_;
      ++s_.step;
      progress_ = std::min(1.0, progress_ + 0.08);
      // Healthy: the variance falls by 0.6 mm^2 a step; at the request step it rises by 0.2.
      const bool fail = !rearmed_ && s_.step == request_at_;
      const double dp = fail ? 0.2 : -0.6, dr = fail ? 0.05 : -0.55;
      s_.var_position_mm2.push_back(std::max(0.05, s_.var_position_mm2.back() + dp));
      s_.var_rotation_rad.push_back(std::max(0.01, s_.var_rotation_rad.back() + dr * 0.1));
      s_.slope_position_mm2.push_back(dp);
      s_.slope_rotation_rad.push_back(dr);
      s_.decision_latency_ms = 42.0;
      ++s_.revision;
      if (fail) {
        s_.request_steps.push_back(s_.step);
        set_state(SupervisorState::kRequested,
                  "u_p +0.200 > threshold -0.310 at step " + std::to_string(s_.step));
        return;
      }
      if (progress_ >= 1.0) {
        s_.finished = true;
        s_.success = true;
        set_state(SupervisorState::kDone, "converged");
        return;
      }
    }
  }

  int request_at_;
  double period_s_;
  std::chrono::steady_clock::time_point t0_;
  mutable std::mutex mu_;
  loop::SessionSnapshot s_;
  Eigen::Matrix3Xf slab_, goal_;
  Eigen::Vector3d grasp_;
  Eigen::Vector3d offset_{0, 0, 0};
  double progress_{0};
  double next_step_s_{0.5};
  bool rearmed_{false};
  bool stopped_{false};
  int jogs_{0};
};

}  // namespace tissueguard::ui::testing

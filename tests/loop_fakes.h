#pragma once
// The loop's test seam: an in-memory world (clock and simulation probe), arm and camera, and
// a scripted policy. The session's and the control cycle's tests drive the real loop with
// them.
#include <doctest/doctest.h>

#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "grid_frame.h"
#include "tissueguard/core/arm.h"
#include "tissueguard/core/depth_camera.h"
#include "tissueguard/core/policy.h"
#include "tissueguard/core/sim_probe.h"
#include "tissueguard/core/world_clock.h"

namespace tg_loop_fakes {

using namespace tissueguard;

// The fake world: the session's clock, and (when a test wires it as the backend's probe)
// what a simulator's probe would say.
struct Clock : hw::WorldClock, hw::SimProbe {
  double t{1.0};
  int settles{0};
  int tear_at{-1};                     ///< torn from this many settles on; < 0: never
  std::function<CameraFrame()> again;  ///< the goal's second capture
  double node_mm{std::nan("")};        ///< the ground truth's node distance [mm]
  double now_s() const override { return t; }
  void advance(double dt) override { t += dt; }
  bool settle(double) override {
    t += 0.2;
    ++settles;
    return true;
  }
  void inject(const std::string&, double) override {}
  bool tissue_torn() const override { return tear_at >= 0 && settles >= tear_at; }
  double node_distance_mm() const override { return node_mm; }
  CameraFrame goal_frame_again() override {
    return again ? again() : tg_test_support::grid_frame(0.5, 0);
  }
  std::vector<Eigen::Isometry3d> goal_waypoints() const override { return {}; }
};

class FakeArm : public hw::Arm {
 public:
  explicit FakeArm(Clock& c) : clock_(c) {
    state_.measured.position_m = {0, 0, 0.05};
    state_.operating = hw::OperatingState::kEnabled;
    state_.homed = true;
    state_.connected = true;
  }
  void configure() override {}
  void activate() override {}
  void read() override {
    if (!frozen) state_.stamp_s = clock_.t;
    if (fault) state_.operating = hw::OperatingState::kFault;
    if (orientation_xyzw) state_.measured.orientation.coeffs() = *orientation_xyzw;
    state_.busy = busy;
    state_.at_rest_since_s = rest_since_s;
  }
  hw::CommandResult write_command() override {
    const hw::ArmCommand c = pending_;
    pending_ = {};
    if (c.kind == hw::CommandKind::kServo || c.kind == hw::CommandKind::kMove) {
      if (!refuse.empty()) return hw::CommandResult::refused(refuse);
      motions.push_back(c);
      state_.measured = c.goal;
    } else if (c.kind == hw::CommandKind::kHold) {
      ++holds;
    }
    return hw::CommandResult::sent();
  }
  void deactivate() override {}
  std::string name() const override { return "FAKE"; }
  hw::ArmState state() const override { return state_; }
  hw::ArmLimits limits() const override { return {}; }
  void command(const hw::ArmCommand& c) override { pending_ = c; }
  bool set_teleop(bool enabled) override {
    teleop = enabled;
    return true;
  }
  std::vector<hw::ArmCommand> motions;
  int holds{0};
  std::string refuse;  ///< non-empty: every motion is refused with this reason (never sent)
  bool teleop{false};
  bool fault{false};
  bool busy{false};        ///< a move_cp trajectory runs
  double rest_since_s{0};  ///< at rest since [s]; 0: the fake cannot say
  bool frozen{false};
  /// Set to report this orientation (x, y, z, w) from the next read on.
  std::optional<Eigen::Vector4d> orientation_xyzw;

 private:
  Clock& clock_;
  hw::ArmState state_;
  hw::ArmCommand pending_;
};

class FakeCamera : public hw::DepthCamera {
 public:
  explicit FakeCamera(Clock& c) : clock_(c) {}
  void configure() override {}
  void activate() override {}
  void read() override {}
  void deactivate() override {}
  void trigger() override {
    if (silent) return;
    if (frozen && frame_) return;
    frame_ = tg_test_support::grid_frame(clock_.t - lag, ++seq_);
    frame_->points_m.row(2).array() += static_cast<float>(shift_z_m);
    if (nan_cloud) frame_->points_m.setConstant(NAN);
  }
  std::optional<CameraFrame> latest() const override { return frame_; }
  bool silent{false};
  bool frozen{false};
  bool nan_cloud{false};
  double lag{0.0};
  double shift_z_m{0.0};

 private:
  Clock& clock_;
  std::optional<CameraFrame> frame_;
  long seq_{0};
};

/// Members spread by `spread(call)` mm around a fixed action of `action_mm`.
class ScriptedPolicy : public Policy {
 public:
  std::function<double(int)> spread = [](int call) { return 4.0 / (1 + call); };
  Eigen::Vector3d action_mm{3, 0, 0};
  bool nan_member{false};
  int calls{0};
  int points() const override { return 256; }
  int current_channels() const override { return 4; }
  int members() const override { return 3; }
  PolicyOutput predict(const NetworkInput& in) override {
    REQUIRE(in.current.rows() == 4);
    REQUIRE(in.current.cols() == 256);
    const double s = spread(calls++);
    PolicyOutput out;
    for (int i = -1; i <= 1; ++i)
      out.members.push_back(
          {action_mm + Eigen::Vector3d(s * i, 0, 0), Eigen::Matrix3d::Identity()});
    if (nan_member) out.members[1].translation_mm.x() = NAN;
    return out;
  }
  std::string describe() const override { return "scripted"; }
};

}  // namespace tg_loop_fakes

#include "tissueguard/loop/goal_capture.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <thread>

#include "tissueguard/cloud/goal_file.h"
#include "tissueguard/cloud/preprocess.h"
#include "tissueguard/core/error.h"
#include "tissueguard/core/utc_time.h"
#include "tissueguard/loop/session.h"

namespace tissueguard::loop {

const char* to_string(SetupPhase p) {
  switch (p) {
    case SetupPhase::kStarting:
      return "STARTING";
    case SetupPhase::kSurgeon:
      return "SURGEON";
    case SetupPhase::kReleasing:
      return "RELEASING";
    case SetupPhase::kReturning:
      return "RETURNING";
    case SetupPhase::kAtStart:
      return "AT START";
    case SetupPhase::kHeld:
      return "HELD";
  }
  return "?";
}

namespace {

std::string mm(double m) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f mm", m * 1000.0);
  return buf;
}

// A move_cp that ended short of its goal: a hold sent just before it (the last episode's, on
// another topic, so it may arrive after the move) cancelled it. Due again once the arm has
// been idle for half a second, twice at most.
bool move_resend_due(bool busy, double t_s, int& resent, double& idle_since_s) {
  if (busy) {
    idle_since_s = -1;
    return false;
  }
  if (idle_since_s < 0) {
    idle_since_s = t_s;
    return false;
  }
  if (t_s - idle_since_s <= 0.5 || resent >= 2) return false;
  ++resent;
  idle_since_s = -1;
  return true;
}

}  // namespace

GoalCapture::GoalCapture(const ServoSettings& settings, Backend& backend, std::string directory,
                         std::string camera_name)
    : servo_(settings), be_(backend), dir_(std::move(directory)), camera_(std::move(camera_name)) {
  if (!be_.arm || !be_.camera)
    throw HardwareError("goal capture: the backend has no arm or no camera");
}

double GoalCapture::now() const { return be_.now_s(); }

void GoalCapture::note(const std::string& m, bool warning) {
  message_ = m;
  warning_ = warning;
}

bool GoalCapture::hand_over_to_surgeon() {
  const double t0 = now();
  const auto wall0 = std::chrono::steady_clock::now();
  while (!be_.arm->set_teleop(true)) {
    const double waited =
        be_.fast ? now() - t0
                 : std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    if (waited > servo_.handover_timeout_s) return false;
    if (be_.fast && be_.clock)
      be_.clock->advance(0.01);
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    be_.arm->read();
  }
  return true;
}

void GoalCapture::begin() {
  be_.arm->configure();
  be_.camera->configure();
  be_.arm->activate();
  be_.camera->activate();
  be_.arm->read();
  const hw::ArmState st = be_.arm->state();
  if (st.stamp_s <= 0 || !st.measured.valid())
    throw HardwareError("goal capture: " + be_.arm->name() +
                        " reports no valid pose: no start pose to record");
  start_ = st.measured;
  // The surgeon shapes the tissue: the same hand-over to teleoperation as in TELEOP.
  if (!hand_over_to_surgeon())
    throw HardwareError("goal capture: the console did not take " + be_.arm->name() + " within " +
                        std::to_string(servo_.handover_timeout_s) +
                        " s (servo.handover_timeout_s)");
  phase_ = SetupPhase::kSurgeon;
  phase_since_s_ = now();
  note("start pose recorded; the arm is the surgeon's: shape the tissue, then capture", false);
}

void GoalCapture::poll(double dt_s) {
  if (be_.fast) {
    // Fast mode: the world runs (one servo period by default), then the camera captures it.
    if (be_.clock) be_.clock->advance(dt_s > 0 ? dt_s : 1.0 / servo_.rate_hz);
    be_.camera->trigger();
  }
  be_.arm->read();
  be_.camera->read();
  const hw::ArmState st = be_.arm->state();
  if (phase_ == SetupPhase::kSurgeon && be_.surgeon) {
    // Simulation: the surgeon's commands reach the arm through us (the dVRK console drives
    // its PSM itself and gives none).
    if (auto goal = be_.surgeon->next_goal(st.measured, now())) {
      if (const hw::CommandResult r = be_.arm->send({hw::CommandKind::kServo, *goal});
          !r.was_sent())
        note("the surgeon's command was refused: " + r.reason, true);
    }
  }
  if (phase_ == SetupPhase::kReleasing) {
    if (be_.arm->set_teleop(false)) {
      const hw::CommandResult r = be_.arm->send({hw::CommandKind::kMove, start_});
      be_.arm->read();
      if (!r.was_sent()) {
        be_.arm->command({hw::CommandKind::kHold, st.measured});
        be_.arm->write();
        phase_ = SetupPhase::kHeld;
        note("return refused by the arm: " + r.reason, true);
      } else {
        phase_ = SetupPhase::kReturning;
        move_resends_ = 0;
        move_idle_since_s_ = -1;
        note("returning to the start pose on move_cp", false);
      }
      phase_since_s_ = now();
    } else if (now() - phase_since_s_ > servo_.handover_timeout_s) {
      phase_ = SetupPhase::kHeld;
      note("the console kept the arm: no return (servo.handover_timeout_s)", true);
    }
  } else if (phase_ == SetupPhase::kReturning) {
    const double d = (st.measured.position_m - start_.position_m).norm();
    if (!st.busy && d <= servo_.capture.return_tolerance_m) {
      phase_ = SetupPhase::kAtStart;
      note("at the start pose (" + mm(d) + "): autonomy may start", false);
    } else if (now() - phase_since_s_ > servo_.capture.return_timeout_s) {
      be_.arm->command({hw::CommandKind::kHold, st.measured});
      be_.arm->write();
      phase_ = SetupPhase::kHeld;
      note("the return did not arrive within servo.capture.return_timeout_s (" + mm(d) +
               " from the start): held",
           true);
    } else if (move_resend_due(st.busy, now(), move_resends_, move_idle_since_s_)) {
      be_.arm->command({hw::CommandKind::kMove, start_});
      be_.arm->write();
    }
  }
  if (auto f = be_.camera->latest()) {
    if (f->sequence != processed_sequence_) {
      processed_sequence_ = f->sequence;
      last_frame_ = *f;
      try {
        view_ = cloud::filter_frame(*f, preprocess_options(servo_.cloud));
        view_problem_.clear();
      } catch (const Error& e) {
        view_.resize(3, 0);
        view_problem_ = e.what();
      }
    }
  }
}

std::string GoalCapture::capture() {
  if (phase_ == SetupPhase::kStarting) throw HardwareError("goal capture: begin() first");
  const hw::ArmState st = be_.arm->state();
  const double t = now();
  if (!last_frame_ || last_frame_->stamp_s <= 0)
    throw HardwareError("goal capture: no camera frame yet");
  if (t - last_frame_->stamp_s > servo_.max_frame_age_s)
    throw HardwareError("goal capture: the newest camera frame is " +
                        std::to_string(t - last_frame_->stamp_s) +
                        " s old (servo.max_frame_age_s): nothing captured");
  if (st.stamp_s <= 0 || t - st.stamp_s > servo_.arm_heartbeat_s || !st.measured.valid())
    throw HardwareError("goal capture: the arm's pose is stale: nothing captured");
  if (!view_problem_.empty())
    throw CloudError("goal capture: the view cannot be used: " + view_problem_);
  cloud::GoalFile g;
  g.points_m = view_;
  g.grasps_m = {st.measured.position_m};
  g.start_pose = start_;
  g.frame = be_.arm->name() + "_base";
  g.captured_at = utc_now_iso8601();
  g.camera = camera_;
  g.camera_stamp_s = last_frame_->stamp_s;
  g.preprocessed = true;
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw FormatError(dir_ + ": cannot create (" + ec.message() + ")");
  std::string path;
  for (int n = 1; n < 100000; ++n) {
    char name[32];
    std::snprintf(name, sizeof name, "goal-%03d.pcd", n);
    path = (fs::path(dir_) / name).string();
    if (!fs::exists(path)) break;
  }
  cloud::save_goal_file(path, g);
  captured_.push_back(path);
  note("captured " + path + " (" + std::to_string(view_.cols()) + " points, grasp at the tool)",
       false);
  return path;
}

bool GoalCapture::request_return() {
  if (phase_ == SetupPhase::kAtStart) return true;
  if (phase_ != SetupPhase::kSurgeon && phase_ != SetupPhase::kHeld) {
    note("a return is already under way", true);
    return false;
  }
  const hw::ArmState st = be_.arm->state();
  const double d = (st.measured.position_m - start_.position_m).norm();
  if (d > servo_.capture.max_return_m) {
    note("the tool is " + mm(d) + " from the start, beyond servo.capture.max_return_m (" +
             mm(servo_.capture.max_return_m) + "): bring it back by teleoperation",
         true);
    return false;
  }
  for (int i = 0; i < 3; ++i) {
    const auto& l = servo_.limits;
    if (start_.position_m[i] < l.workspace_min_m[i] ||
        start_.position_m[i] > l.workspace_max_m[i]) {
      note("the start pose is outside servo.limits' workspace: bring it back by teleoperation",
           true);
      return false;
    }
  }
  phase_ = SetupPhase::kReleasing;
  phase_since_s_ = now();
  note("taking the arm back from teleoperation for the return", false);
  return true;
}

void GoalCapture::give_to_surgeon() {
  if (phase_ == SetupPhase::kSurgeon) return;
  if (phase_ == SetupPhase::kReleasing || phase_ == SetupPhase::kReturning) {
    be_.arm->command({hw::CommandKind::kHold, be_.arm->state().measured});
    be_.arm->write();
  }
  if (!hand_over_to_surgeon()) {
    phase_ = SetupPhase::kHeld;
    note("the console did not take the arm (servo.handover_timeout_s)", true);
    return;
  }
  phase_ = SetupPhase::kSurgeon;
  phase_since_s_ = now();
  note("the arm is the surgeon's again", false);
}

SetupSnapshot GoalCapture::snapshot() const {
  SetupSnapshot s;
  s.phase = phase_;
  s.message = message_;
  s.message_is_warning = warning_;
  s.start = start_;
  const hw::ArmState st = be_.arm->state();
  s.measured = st.measured;
  s.distance_to_start_m = (st.measured.position_m - start_.position_m).norm();
  s.teleop_following = st.teleop_following;
  s.frame_age_s = last_frame_ ? now() - last_frame_->stamp_s : -1.0;
  s.view_points = static_cast<int>(view_.cols());
  s.view_problem = view_problem_;
  s.view_m = view_;
  s.captured = captured_;
  return s;
}

void apply_goal_file(Backend& be, const std::string& path,
                     const std::vector<Eigen::Vector3d>& grasps_m) {
  const cloud::GoalFile g = cloud::load_goal_file(path);
  CameraFrame f;
  f.points_m = g.points_m;
  f.stamp_s = g.camera_stamp_s;
  f.frame_id = g.frame.empty() ? "base" : g.frame;
  be.goal = f;
  be.goal_preprocessed = g.preprocessed;
  be.goal_file = path;
  be.goal_captured_at = g.captured_at;
  // The grasp point where the episode starts: given, else the captured one. A captured
  // goal's grasp is the tool in the goal shape; the jaw holds the same tissue point at the
  // start pose, so the episode starts with the grasp at the start pose's tool position.
  be.grasps_m = grasps_m;
  if (be.grasps_m.empty() && g.start_pose && !g.grasps_m.empty())
    be.grasps_m = {g.start_pose->position_m};
  if (be.grasps_m.empty()) be.grasps_m = g.grasps_m;
  if (be.grasps_m.empty())
    throw ConfigError(path +
                      ": the goal names no grasp point: give --grasp X,Y,Z (metres, base frame)");
  // The scenario's ground truth belongs to its own goal, not to this one.
  be.probe_knows_goal = false;
  if (be.kind == "dvrk") be.live_grasps_m = grasps_following_tool(be.arm, be.grasps_m);
}

void move_arm_to(const ServoSettings& servo, Backend& be, const Pose& pose,
                 const std::string& why) {
  be.arm->configure();
  be.arm->activate();
  be.camera->configure();
  be.camera->activate();
  const auto wall0 = std::chrono::steady_clock::now();
  const double t0 = be.now_s();
  auto waited = [&] {
    return be.fast
               ? be.now_s() - t0
               : std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  };
  auto pause = [&] {
    if (be.fast && be.clock)
      be.clock->advance(0.05);
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    be.arm->read();
  };
  while (!be.arm->set_teleop(false)) {
    if (waited() > servo.handover_timeout_s)
      throw HardwareError(why + ": the console kept " + be.arm->name() +
                          " (servo.handover_timeout_s)");
    pause();
  }
  be.arm->read();
  const double d = (be.arm->state().measured.position_m - pose.position_m).norm();
  if (d > servo.capture.max_return_m)
    throw HardwareError(why + ": the tool is " + mm(d) +
                        " from the start pose, beyond servo.capture.max_return_m (" +
                        mm(servo.capture.max_return_m) + "): bring it there by teleoperation");
  const auto& l = servo.limits;
  for (int i = 0; i < 3; ++i)
    if (pose.position_m[i] < l.workspace_min_m[i] || pose.position_m[i] > l.workspace_max_m[i])
      throw HardwareError(why + ": the start pose is outside servo.limits' workspace");
  if (const hw::CommandResult r = be.arm->send({hw::CommandKind::kMove, pose}); !r.was_sent())
    throw HardwareError(why + ": the move to the start pose was refused: " + r.reason);
  const double tol = servo.capture.return_tolerance_m;
  int resent = 0;
  double idle_since_s = -1;
  for (;;) {
    pause();
    const hw::ArmState st = be.arm->state();
    if (!st.error.empty()) throw HardwareError(why + ": " + st.error);
    const double left = (st.measured.position_m - pose.position_m).norm();
    if (!st.busy && left <= tol) return;
    if (move_resend_due(st.busy, waited(), resent, idle_since_s)) {
      be.arm->command({hw::CommandKind::kMove, pose});
      be.arm->write();
    }
    if (waited() > servo.capture.return_timeout_s) {
      be.arm->command({hw::CommandKind::kHold, st.measured});
      be.arm->write();
      throw HardwareError(why + ": not at the start pose after servo.capture.return_timeout_s (" +
                          mm(left) + " away): held");
    }
  }
}

std::function<std::vector<Eigen::Vector3d>()> grasps_following_tool(
    hw::Arm* arm, std::vector<Eigen::Vector3d> grasps_m) {
  // The jaw holds the tissue: the grasped point moves with the tool. Its offset from the
  // tool is fixed at the first call (the episode's start), from the given grasp point.
  auto offset = std::make_shared<std::optional<Eigen::Vector3d>>();
  return [arm, grasps_m, offset] {
    const Eigen::Vector3d tool = arm->state().measured.position_m;
    if (!*offset && !grasps_m.empty()) *offset = grasps_m.front() - tool;
    std::vector<Eigen::Vector3d> out = grasps_m;
    if (!out.empty()) out.front() = tool + offset->value_or(Eigen::Vector3d::Zero());
    return out;
  };
}

}  // namespace tissueguard::loop

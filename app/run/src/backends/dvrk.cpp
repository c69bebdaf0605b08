// The dVRK backend: the PSM(s), the RealSense cloud and the console over ROS1 (hw/ros1).
#include "tissueguard/core/error.h"
#include "tissueguard/hw/ros1/ros1_backend.h"
#include "tissueguard/loop/goal_capture.h"
#include "tissueguard/run/backend_registry.h"

namespace tissueguard::run {
namespace {

// The dVRK's limits against the servo loop's: ros.max_step_m (the largest servo_cp step) a
// margin below the PSM's tracking limit, the loop's larger steps (servo.limits) going on
// move_cp; and the loop's workspace inside the backend's, or every goal near its edge would
// be planned and then refused.
void check_dvrk_limits(const config::AppConfig& cfg) {
  const std::string f = cfg.source_file + ": ";
  if (auto why = hw::ros1::step_settings_problem(cfg.ros)) throw ConfigError(f + *why);
  const auto& l = cfg.servo.limits;
  for (int i = 0; i < 3; ++i) {
    if (l.workspace_min_m[i] < cfg.ros.workspace_min_m[i] - 1e-12 ||
        l.workspace_max_m[i] > cfg.ros.workspace_max_m[i] + 1e-12)
      throw ConfigError(
          f +
          "servo.limits.workspace_min_m/max_m must lie inside ros.workspace_min_m/max_m "
          "(the dvrk backend refuses goals outside its box; see config/dvrk.yaml)");
  }
}

loop::Backend make_dvrk(const config::AppConfig& cfg, const loop::BackendOptions& o) {
  if (o.goal_file.empty() && !o.capture_goal)
    throw ConfigError(
        "the dvrk backend needs a goal cloud (--goal F.pcd, base frame) or --capture-goal");
  check_dvrk_limits(cfg);
  std::shared_ptr<hw::ros1::Ros1Backend> ros = hw::ros1::make_ros1_backend(cfg.ros);
  loop::Backend b;
  b.kind = "dvrk";
  b.steps_as_moves = cfg.ros.command_topic == "move_cp";
  b.description = "dVRK " + cfg.ros.arm + " over ROS1, camera " + cfg.ros.camera_topic;
  b.arm = &ros->arm();
  b.second_arm = ros->second_arm();
  b.camera = &ros->camera();
  b.surgeon = &ros->teleop();
  b.console_inputs = &ros->console_inputs();
  b.supervision = ros->supervision();
  b.clock = ros.get();
  b.owner = ros;
  if (!o.goal_file.empty())
    loop::apply_goal_file(b, o.goal_file, o.grasps_m);  // already in the base frame
  return b;
}

const BackendRegistration reg{"dvrk", make_dvrk};

}  // namespace
}  // namespace tissueguard::run

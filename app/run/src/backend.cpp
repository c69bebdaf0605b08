#include <sstream>

#include "tissueguard/core/error.h"
#include "tissueguard/loop/goal_capture.h"
#include "tissueguard/loop/session.h"
#include "tissueguard/run/open_session.h"
#ifdef HAVE_TG_CLOUD
#include "tissueguard/cloud/cloud_file.h"
#endif
#if defined(HAVE_TG_HW_SIM) && __has_include("tissueguard/hw/sim/sim_backend.h")
#define TG_SIM_BACKEND 1
#include "tissueguard/config/scenario.h"
#include "tissueguard/hw/sim/sim_backend.h"
#endif
#if defined(HAVE_TG_HW_ROS1)
#include "tissueguard/hw/ros1/ros1_backend.h"
#endif
#if defined(HAVE_TG_HW_REPLAY) && __has_include("tissueguard/hw/replay/replay_backend.h")
#define TG_REPLAY_BACKEND 1
#include "tissueguard/hw/replay/replay_backend.h"
#endif

namespace tissueguard::run {

using loop::Backend;
using loop::BackendOptions;

namespace {

#ifdef TG_SIM_BACKEND
Backend make_sim(const config::AppConfig& cfg, const BackendOptions& o) {
  if (cfg.scenario.empty())
    throw ConfigError(cfg.source_file + ": scenario: the sim backend needs a scenario file");
  auto scenario = config::load_scenario(resolve_path(cfg.scenario));
  // The simulated arm refuses a servo step beyond its limits (the scenario's arm:), as the
  // dVRK refuses one beyond its tracking limit: a loop allowed larger steps would fault at
  // its first long step in every trial.
  const auto& l = cfg.servo.limits;
  const auto too_large = [&](const char* key, double loop, const char* arm_key, double arm) {
    if (loop <= arm + 1e-12) return;
    std::ostringstream m;
    m << cfg.source_file << ": servo.limits." << key << ": " << loop
      << " exceeds the simulated arm's servo step limit " << arm << " (arm." << arm_key << " in "
      << scenario.source_file << "): such a step would be refused";
    throw ConfigError(m.str());
  };
  too_large("max_translation_m", l.max_translation_m, "max_step_translation_m",
            scenario.arm.max_step_translation_m);
  too_large("max_rotation_rad", l.max_rotation_rad, "max_step_rotation_rad",
            scenario.arm.max_step_rotation_rad);
  config::SimSettings settings = cfg.sim;
  settings.real_time = settings.real_time || cfg.servo.real_time;  // one clock for camera and loop
  std::shared_ptr<hw::sim::SimBackend> sim =
      hw::sim::make_sim_backend(scenario, settings, o.trial_seed);
  Backend b;
  b.kind = "sim";
  b.description = "simulated PSM + depth camera, Bullet FEM (" + cfg.scenario + ", trial " +
                  std::to_string(o.trial_seed) + ")";
  b.simulated = true;
  b.fast = !cfg.servo.real_time;
  b.arm = &sim->arm();
  b.second_arm = sim->second_arm();
  b.camera = &sim->camera();
  b.surgeon = &sim->surgeon();
  b.left_surgeon = sim->left_surgeon();
  hw::sim::SimBackend* raw = sim.get();
  b.now_s = [raw] { return raw->time_s(); };
  b.advance = [raw](double dt) { raw->advance(dt); };
  b.settle = [raw](double max_s) { raw->settle(max_s); };
  b.inject = [raw](const std::string& f, double v) { raw->inject(f, v); };
  b.goal = sim->goal_frame();
  b.grasps_m = sim->grasp_points_m();
  b.live_grasps_m = [raw] { return raw->grasp_points_m(); };
  b.tissue_torn = [raw] { return raw->tissue().torn(); };
  b.node_distance_mm = [raw] { return raw->surface_node_distance_to_goal_mm(); };
  b.goal_frame_again = [raw] { return raw->goal_frame_again(); };
  b.goal_waypoints = sim->right_goal_waypoints();
  b.owner = sim;
  return b;
}
#endif

#ifdef HAVE_TG_HW_ROS1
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

Backend make_dvrk(const config::AppConfig& cfg, const BackendOptions& o) {
  if (o.goal_file.empty() && !o.capture_goal)
    throw ConfigError(
        "the dvrk backend needs a goal cloud (--goal F.pcd, base frame) or --capture-goal");
  check_dvrk_limits(cfg);
  std::shared_ptr<hw::ros1::Ros1Backend> ros = hw::ros1::make_ros1_backend(cfg.ros);
  Backend b;
  b.kind = "dvrk";
  b.steps_as_moves = cfg.ros.command_topic == "move_cp";
  b.description = "dVRK " + cfg.ros.arm + " over ROS1, camera " + cfg.ros.camera_topic;
  b.arm = &ros->arm();
  b.second_arm = ros->second_arm();
  b.camera = &ros->camera();
  b.surgeon = &ros->teleop();
  b.console_inputs = &ros->console_inputs();
  b.supervision = ros->supervision();
  hw::ros1::Ros1Backend* raw = ros.get();
  b.now_s = [raw] { return raw->now_s(); };
  b.owner = ros;
  if (!o.goal_file.empty())
    apply_goal_file(b, o.goal_file, o.grasps_m);  // already in the base frame
  return b;
}
#endif

#ifdef TG_REPLAY_BACKEND
Backend make_replay(const config::AppConfig& cfg, const BackendOptions& o) {
  if (o.replay_file.empty())
    throw ConfigError("the replay backend needs a recorded episode (--replay DIR/episode.jsonl)");
  (void)cfg;
  std::shared_ptr<hw::replay::ReplayBackend> rp =
      std::make_shared<hw::replay::ReplayBackend>(o.replay_file);
  Backend b;
  b.kind = "replay";
  b.description = "replay of " + o.replay_file;
  b.fast = true;
  b.arm = &rp->arm();
  b.camera = &rp->camera();
  hw::replay::ReplayBackend* raw = rp.get();
  b.now_s = [raw] { return raw->now_s(); };
  b.advance = [raw](double dt) { raw->advance(dt); };
  b.goal = rp->goal_frame();
  b.grasps_m = rp->steps().front().grasps_m;
  b.live_grasps_m = [raw] { return raw->grasps_m(); };
  b.replay_divergences = [raw] { return raw->divergences(); };
  b.replay_torn_frame_bytes = rp->torn_frame_bytes();
  b.owner = rp;
  return b;
}
#endif

}  // namespace

Backend make_backend(const config::AppConfig& cfg, const BackendOptions& o) {
  if (cfg.backend == "sim") {
#ifdef TG_SIM_BACKEND
    return make_sim(cfg, o);
#else
    throw HardwareError("this build has no simulated backend (Bullet was not found)");
#endif
  }
  if (cfg.backend == "dvrk") {
#ifdef HAVE_TG_HW_ROS1
    return make_dvrk(cfg, o);
#else
    throw HardwareError("this build has no dVRK backend (ROS1 was not found at build time)");
#endif
  }
  if (cfg.backend == "replay") {
#ifdef TG_REPLAY_BACKEND
    return make_replay(cfg, o);
#else
    throw HardwareError("this build has no replay backend");
#endif
  }
  throw ConfigError(cfg.source_file + ": backend: unknown backend '" + cfg.backend + "'");
}

}  // namespace tissueguard::run

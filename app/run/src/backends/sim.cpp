// The simulated backend: the Bullet FEM tissue, the simulated PSM(s), depth camera and
// surgeon(s) of one trial of the configured scenario. The only backend with a SimProbe.
#include <sstream>

#include "tissueguard/config/scenario.h"
#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/sim_backend.h"
#include "tissueguard/run/backend_registry.h"
#include "tissueguard/run/open_session.h"

namespace tissueguard::run {
namespace {

// The simulated arm refuses a servo step beyond its limits (the scenario's arm:), as the
// dVRK refuses one beyond its tracking limit: a loop allowed larger steps would fault at its
// first long step in every trial.
void check_sim_limits(const config::AppConfig& cfg, const hw::Scenario& scenario) {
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
}

loop::Backend make_sim(const config::AppConfig& cfg, const loop::BackendOptions& o) {
  if (cfg.scenario.empty())
    throw ConfigError(cfg.source_file + ": scenario: the sim backend needs a scenario file");
  auto scenario = config::load_scenario(resolve_path(cfg.scenario));
  check_sim_limits(cfg, scenario);
  hw::SimSettings settings = cfg.sim;
  settings.real_time = settings.real_time || cfg.servo.real_time;  // one clock for camera and loop
  std::shared_ptr<hw::sim::SimBackend> sim =
      hw::sim::make_sim_backend(scenario, settings, o.trial_seed);
  loop::Backend b;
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
  b.clock = sim.get();
  b.sim = sim.get();
  b.goal = sim->goal_frame();
  b.grasps_m = sim->grasp_points_m();
  hw::sim::SimBackend* raw = sim.get();
  b.live_grasps_m = [raw] { return raw->grasp_points_m(); };
  b.owner = sim;
  return b;
}

const BackendRegistration reg{"sim", make_sim};

}  // namespace
}  // namespace tissueguard::run

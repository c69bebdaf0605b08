// tissueguard-sim-dvrk: the simulated world of a scenario served as a dVRK PSM, its console
// and a RealSense camera on ROS1 (hw/sim_dvrk/sim_dvrk_node.h), for the dvrk backend
// (config/sim_dvrk.yaml). Exit status: 0 after a clean shutdown (SIGINT, SIGTERM), 1 when the
// world cannot be built, 2 for bad flags or files (the message names the flag or file).
#include <ros/ros.h>

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "tissueguard/config/app_config.h"
#include "tissueguard/config/scenario.h"
#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim_dvrk/sim_dvrk_node.h"

namespace {

using tissueguard::ConfigError;
using tissueguard::hw::sim_dvrk::SimDvrkOptions;

constexpr const char* kUsage =
    "usage: tissueguard-sim-dvrk [--config F] [--scenario F] [--seeds S1,S2,...] [--ns PREFIX]\n"
    "                            [--arm PSM1] [--pair MTMR_PSM1] [--rate HZ] [--tracking-limit M]\n"
    "                            [--answer-after S] [--ready-file F] [--start-enabled]\n"
    "\n"
    "Serves the simulated world (Bullet FEM tissue, simulated PSM, depth camera, simulated\n"
    "surgeon) on the ROS1 topics of a dVRK and a RealSense, for tissueguard's dvrk backend\n"
    "with config/sim_dvrk.yaml. Needs a ROS master ($ROS_MASTER_URI).\n"
    "\n"
    "  --config F          config whose sim: section is used (default config/default.yaml)\n"
    "  --scenario F        scenario file or name (default config/scenarios/default.yaml)\n"
    "  --seeds S1,S2,...   trial seeds; the first is laid out at start, seeds[N-1] on a\n"
    "                      /tissueguard/protocol/reset to goal-N (default 1)\n"
    "  --ns PREFIX         prefix of the dVRK's topics, e.g. dvrk (default none)\n"
    "  --arm NAME          PSM namespace (default PSM1)\n"
    "  --pair MTM_PSM      console teleop pair (default MTMR_PSM1)\n"
    "  --rate HZ           arm and console loop rate (default 100)\n"
    "  --tracking-limit M  servo_cp farther than this from measured_cp faults the arm [m]\n"
    "                      (default 0.005)\n"
    "  --answer-after S    the simulated surgeon acknowledges a request after this long [s]\n"
    "                      (default 1.0; negative: never)\n"
    "  --ready-file F      written once every topic is advertised\n"
    "  --start-enabled     start ENABLED and homed (default DISABLED, not homed)\n";

[[noreturn]] void usage_error(const std::string& message) {
  std::cerr << "tissueguard-sim-dvrk: " << message << "\n" << kUsage;
  std::exit(2);
}

double number(const std::string& flag, const std::string& v) {
  std::size_t used = 0;
  double d = 0;
  try {
    d = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || v.empty() || !std::isfinite(d))
    usage_error(flag + ": '" + v + "' is not a number");
  return d;
}

std::vector<std::uint64_t> seed_list(const std::string& v) {
  std::vector<std::uint64_t> out;
  std::stringstream ss(v);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty() || item.find_first_not_of("0123456789") != std::string::npos ||
        item.size() > 19)
      usage_error("--seeds: '" + item + "' is not a trial seed (a non-negative integer)");
    out.push_back(std::stoull(item));
  }
  if (out.empty()) usage_error("--seeds: needs at least one trial seed");
  return out;
}

std::string nonempty(const std::string& flag, const std::string& v) {
  if (v.empty()) usage_error(flag + ": needs a non-empty value");
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  // ros::init takes its own name:=value remappings out of argv; the rest are ours.
  ros::init(argc, argv, "tissueguard_sim_dvrk",
            ros::init_options::NoRosout | ros::init_options::NoSigintHandler);
  // SIGINT and SIGTERM (how tests stop it) unregister from the master before exit.
  std::signal(SIGINT, [](int) { ros::requestShutdown(); });
  std::signal(SIGTERM, [](int) { ros::requestShutdown(); });

  SimDvrkOptions o;
  std::string config_file = "config/default.yaml";
  std::string scenario_file = "config/scenarios/default.yaml";
  std::string ready_file;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) usage_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--config") {
      config_file = nonempty(a, next());
    } else if (a == "--scenario") {
      scenario_file = nonempty(a, next());
    } else if (a == "--seeds") {
      o.seeds = seed_list(next());
    } else if (a == "--ns") {
      o.ros_namespace = next();
    } else if (a == "--arm") {
      o.arm = nonempty(a, next());
    } else if (a == "--pair") {
      o.teleop_pair = nonempty(a, next());
      if (o.teleop_pair.find('_') == std::string::npos)
        usage_error("--pair: '" + o.teleop_pair + "' is not MTM_PSM (e.g. MTMR_PSM1)");
    } else if (a == "--rate") {
      o.rate_hz = number(a, next());
      if (o.rate_hz <= 0 || o.rate_hz > 2000) usage_error("--rate: must be in (0, 2000] Hz");
    } else if (a == "--tracking-limit") {
      o.tracking_limit_m = number(a, next());
      if (o.tracking_limit_m <= 0) usage_error("--tracking-limit: must be > 0 m");
    } else if (a == "--answer-after") {
      o.answer_after_s = number(a, next());
    } else if (a == "--ready-file") {
      ready_file = nonempty(a, next());
    } else if (a == "--start-enabled") {
      o.start_enabled = true;
    } else {
      usage_error("unknown argument " + a);
    }
  }

  namespace config = tissueguard::config;
  tissueguard::hw::Scenario scenario;
  tissueguard::hw::SimSettings sim;
  try {
    const std::string cfg_path = config::resolve_flag_path(config_file);
    if (!std::ifstream(cfg_path)) usage_error("--config: cannot read " + config_file);
    sim = config::load_app_config(cfg_path).sim;
    std::string sc_path = config::resolve_flag_path(scenario_file);
    if (!std::ifstream(sc_path)) sc_path = config::resolve_scenario_path(scenario_file);
    if (!std::ifstream(sc_path)) usage_error("--scenario: cannot read " + scenario_file);
    scenario = config::load_scenario(sc_path);
  } catch (const ConfigError& e) {
    std::cerr << "tissueguard-sim-dvrk: " << e.what() << "\n";
    return 2;
  }

  try {
    tissueguard::hw::sim_dvrk::SimDvrkNode node(o, scenario, sim);
    std::cerr << "tissueguard-sim-dvrk: ready (" << o.arm << ", scenario " << scenario.name
              << ", trial seed " << o.seeds.front() << ", camera " << o.camera_topic << ")\n";
    if (!ready_file.empty()) std::ofstream(ready_file) << "ready\n";
    node.run();
    const auto st = node.stats();
    std::cerr << "tissueguard-sim-dvrk: stopped: " << st.sim_s << " s of sim time in " << st.wall_s
              << " s (real-time ratio " << st.ratio() << "; the world took " << 100.0 * st.load()
              << " % of one core, longest step " << 1000.0 * st.longest_world_s << " ms), "
              << st.frames << " clouds\n";
  } catch (const ConfigError& e) {
    std::cerr << "tissueguard-sim-dvrk: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "tissueguard-sim-dvrk: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

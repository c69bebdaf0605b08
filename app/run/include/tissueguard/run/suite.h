#pragma once
// Evaluation suites: many simulated trials, each run with the policy alone (to know whether
// an intervention was needed) and, when the meta-policy requests, again with the simulated
// surgeon (the system outcome), on a pool of worker threads; the run is written by write_run
// (evaluation.h). See docs/evaluation.md.
#include <yaml-cpp/yaml.h>

#include <functional>
#include <string>
#include <vector>

#include "tissueguard/loop/servo_settings.h"
#include "tissueguard/run/trial.h"

namespace tissueguard::run {

struct SuiteGroup {
  std::string name;      ///< e.g. "in-distribution", "chicken"
  std::string scenario;  ///< scenario file
  int trials{1};
  long first_seed{1};
  bool calibration{false};  ///< part of the calibration set
  /// ensemble: the shipped networks (the detection study); oracle: the exact motion to the
  /// goal waypoints with optional action noise (the world's upper bound, sim only).
  std::string policy{"ensemble"};
  double oracle_noise_translation_mm{0};  ///< oracle: per-axis action noise sigma [mm]
  double oracle_noise_rotation_deg{0};    ///< oracle: per-axis rotation noise sigma [deg]
  bool oracle_translation_only{false};    ///< oracle: never rotate
  /// The detector's noise floor: each trial also runs noise_draws - 1 more times alone, the
  /// same world under other camera-noise and sampling draws (sim.seed, policy.seed), as
  /// `repeat` rows outside the detection study (summary.json detector_noise).
  int noise_draws{1};
};

/// What a suite's held-out results are held to (the report shows them beside the paper's
/// goals); a negative value: no target.
struct SuiteTargets {
  double system_success{-1};  ///< measured system success, with the simulated surgeon [-]
  double autonomy{-1};        ///< TN / (TN + FP) [-]
  double auroc_u1{-1};        ///< AUROC of u(1), position [-]
  std::string alone_group;    ///< the group whose policy-alone success is held to alone_success
  double alone_success{-1};   ///< [-]
};

struct Suite {
  std::string file;
  std::string name;
  std::string config;      ///< config file (default config when empty)
  std::string thresholds;  ///< thresholds YAML written by calibrate (optional)
  /// `servo:` settings laid over the config's, in the config file's own layout and schema
  /// (a lever such as servo.limits.max_translation_m compared on the same worlds without a
  /// second config file); null: none. The meta-policy is the thresholds file's, not this.
  YAML::Node servo;
  std::vector<SuiteGroup> groups;
  /// requested: the surgeon run only for requested trials; all: for every trial, so that
  /// `rescore` can evaluate other thresholds exactly without simulating again.
  std::string system_runs{"requested"};
  std::vector<double> mc_dropout_rates;  ///< MC-dropout comparison on groups marked mc
  /// One model directory per rate, trained with that dropout rate (tissueguard train
  /// --dropout); empty: member 0 of the ensemble with dropout switched on at test time only.
  std::vector<std::string> mc_dropout_models;
  std::vector<std::string> mc_groups;
  int workers{0};  ///< parallel trials, 0 = all cores
  SuiteTargets targets;
};

/// Reads and checks a suite; throws ConfigError naming the file, line and key.
Suite load_suite(const std::string& path);

/// Lays the suite's `servo:` settings over `servo` (the config's); throws ConfigError naming
/// the suite file, line and key.
void apply_servo_overrides(const Suite& suite, loop::ServoSettings& servo);

struct EvalOptions {
  std::string out_dir;
  std::function<void(int done, int total, const std::string& what)> progress;
};

/// Runs the suite; returns the results (also written under out_dir).
std::vector<TrialResult> run_suite(const Suite& suite, const EvalOptions& options);

}  // namespace tissueguard::run

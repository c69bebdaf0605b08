#pragma once
// The whole configuration of one run, read from config/default.yaml (or --config F).
// Each area owns its settings struct and its bind function (schema.h); this file only
// gathers them.
#include <map>
#include <string>

#include "tissueguard/config/console_settings.h"
#include "tissueguard/config/policy_settings.h"
#include "tissueguard/config/ros_settings.h"
#include "tissueguard/config/sim_settings.h"
#include "tissueguard/loop/servo_settings.h"

namespace tissueguard::config {

struct AppConfig {
  std::string source_file;                                ///< where it was read from
  std::string backend{"sim"};                             ///< sim | dvrk | replay
  std::string scenario{"config/scenarios/default.yaml"};  ///< scenario file for the sim backend
  loop::ServoSettings servo;
  PolicySettings policy;
  SimSettings sim;
  ConsoleSettings console;
  RosSettings ros;
};

/// Reads and validates a config file; throws ConfigError (file:line: key.path: message).
AppConfig load_app_config(const std::string& path);

struct SettingValue;  // section.h
/// The same, recording every setting (key path -> value after the load, whether the file gave
/// it) into `settings`: loading `{}` records the built-in defaults.
AppConfig load_app_config(const std::string& path, std::map<std::string, SettingValue>* settings);

/// Applies a thresholds file written by `tissueguard calibrate` (meta_policy: mode and the
/// two thresholds; calibration: provenance) to `meta`; throws ConfigError naming the file,
/// line and key.
void apply_thresholds_file(const std::string& path, MetaPolicyConfig& meta);

/// A relative path as given, else under the source tree the binary was built from.
std::string resolve_in_source_tree(const std::string& path);

/// The default config path: $TG_CONFIG, else config/default.yaml under the source tree
/// the binary was built from, else ./config/default.yaml.
std::string default_config_path();

}  // namespace tissueguard::config

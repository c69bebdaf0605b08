#pragma once
// The whole configuration of one run, read from config/default.yaml (or --config F).
// Each area owns its settings struct and its bind function (schema.h); this file only
// gathers them.
#include <map>
#include <string>

#include "tissueguard/config/console_settings.h"
#include "tissueguard/config/policy_settings.h"
#include "tissueguard/hw/ros_settings.h"
#include "tissueguard/hw/sim_settings.h"
#include "tissueguard/loop/servo_settings.h"

namespace tissueguard::config {

struct AppConfig {
  std::string source_file;                                ///< where it was read from
  std::string backend{"sim"};                             ///< sim | dvrk | replay
  std::string scenario{"config/scenarios/default.yaml"};  ///< scenario file for the sim backend
  loop::ServoSettings servo;
  PolicySettings policy;
  hw::SimSettings sim;
  ConsoleSettings console;
  hw::RosSettings ros;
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

/// The tree the program's own data (config/, assets/, bench/) belong to: $TG_SOURCE_DIR,
/// else the source tree the binary was built from.
std::string source_tree();

/// A path named inside a file (a configuration, a script, a suite, a trial list): absolute
/// as given; relative, beside `naming_file` when it exists there, else in source_tree().
/// Never the current folder: a folder holding another assets/ensemble or thresholds file
/// must not change what runs. Where neither exists the path beside the file is returned,
/// for the caller's "not found" to name. An empty `naming_file` looks in source_tree()
/// only (and returns `path` as given where it is not there).
std::string resolve_named_path(const std::string& naming_file, const std::string& path);

/// A path typed on the command line: as given when it exists from the current folder (the
/// user named it), else in source_tree() (`--config config/dvrk.yaml` from anywhere).
std::string resolve_flag_path(const std::string& path);

/// What is wrong with a path's text before any system call sees it (a component longer
/// than NAME_MAX, the whole longer than PATH_MAX, a NUL), or "".
std::string path_text_problem(const std::string& path);

/// The default config path: $TG_CONFIG, else config/default.yaml under source_tree().
std::string default_config_path();

}  // namespace tissueguard::config

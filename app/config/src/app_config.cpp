#include <cstdlib>
#include <fstream>

#include "tissueguard/config/schema.h"

#ifndef TG_SOURCE_DIR_DEFAULT
#define TG_SOURCE_DIR_DEFAULT "."
#endif

namespace tissueguard::config {

AppConfig load_app_config(const std::string& path) { return load_app_config(path, nullptr); }

AppConfig load_app_config(const std::string& path, SettingsRecord* settings) {
  YAML::Node root = load_yaml_file(path);
  Section top(root, path, "");
  top.record_into(settings);
  AppConfig c;
  c.source_file = path;
  top.choice("backend", c.backend, {"sim", "dvrk", "replay"});
  top.field("scenario", c.scenario);
  auto servo = top.child("servo");
  bind(servo, c.servo);
  auto policy = top.child("policy");
  bind(policy, c.policy);
  auto sim = top.child("sim");
  bind(sim, c.sim);
  auto console = top.child("console");
  bind(console, c.console);
  auto ros = top.child("ros");
  bind(ros, c.ros);
  top.finish();
  if (!c.servo.thresholds_file.empty()) {
    const std::string th = resolve_in_source_tree(c.servo.thresholds_file);
    if (!std::ifstream(th))
      servo.child("meta_policy").fail("thresholds_file", "file not found: " + c.servo.thresholds_file);
    apply_thresholds_file(th, c.servo.meta);
    c.servo.thresholds_file = th;
  }
  return c;
}

void apply_thresholds_file(const std::string& path, MetaPolicyConfig& meta) {
  YAML::Node root = load_yaml_file(path);
  Section s(root, path, "");
  s.require("meta_policy");
  auto m = s.child("meta_policy");
  std::string mode = to_string(meta.mode);
  m.require("mode");
  m.require("position_threshold_mm2");
  m.require("rotation_threshold_rad");
  m.choice("mode", mode, {"position", "rotation", "both", "either"});
  meta.mode = threshold_mode_from_string(mode);
  m.field("position_threshold_mm2", meta.position_threshold_mm2, {-1e6, 1e6});
  m.field("rotation_threshold_rad", meta.rotation_threshold_rad, {-10, 10});
  // Optional: files from before the completion check leave the configuration's as it is.
  m.field("completion_check", meta.completion_check);
  m.field("completion_threshold_mm2", meta.completion_threshold_mm2, {0, 1e6});
  m.field("progress_check", meta.progress_check);  // optional as well
  m.field("progress_min_ratio", meta.progress_min_ratio, {-10, 10});
  // Optional too: which steps the slope check is made at (files without it leave the
  // configuration's).
  if (m.has("steps")) {
    std::string steps = to_string(meta.steps);
    m.choice("steps", steps, {"first", "every"});
    meta.steps = check_steps_from_string(steps);
  }
  m.finish();
  if (s.has("calibration")) s.child("calibration");  // provenance, not read back
  s.finish();
}

std::string resolve_in_source_tree(const std::string& path) {
  if (path.empty() || path.front() == '/' || std::ifstream(path)) return path;
  const std::string in_tree = std::string(TG_SOURCE_DIR_DEFAULT) + "/" + path;
  if (std::ifstream(in_tree)) return in_tree;
  return path;
}

std::string default_config_path() {
  if (const char* env = std::getenv("TG_CONFIG")) return env;
  std::string built = std::string(TG_SOURCE_DIR_DEFAULT) + "/config/default.yaml";
  if (std::ifstream(built)) return built;
  return "config/default.yaml";
}

}  // namespace tissueguard::config

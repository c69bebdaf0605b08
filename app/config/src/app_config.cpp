#include <climits>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "tissueguard/config/schema.h"
#include "tissueguard/io/yaml_file.h"

#ifndef TG_SOURCE_DIR_DEFAULT
#define TG_SOURCE_DIR_DEFAULT "."
#endif

namespace tissueguard::config {

AppConfig load_app_config(const std::string& path) { return load_app_config(path, nullptr); }

AppConfig load_app_config(const std::string& path, SettingsRecord* settings) {
  YAML::Node root = io::load_yaml_file(path);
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
  // Paths the file names resolve beside it or in the source tree, checked here, where the
  // key and its line are known; the record then carries them absolute.
  auto named = [&](Section& s, const std::string& key, std::string& value) {
    if (value.empty()) return;
    if (const std::string why = path_text_problem(value); !why.empty()) s.fail(key, why);
    value = resolve_named_path(path, value);
  };
  named(top, "scenario", c.scenario);
  named(policy, "ensemble_dir", c.policy.ensemble_dir);
  if (!c.servo.thresholds_file.empty()) {
    Section meta = servo.child("meta_policy");
    const std::string given = c.servo.thresholds_file;
    named(meta, "thresholds_file", c.servo.thresholds_file);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(c.servo.thresholds_file, ec))
      meta.fail("thresholds_file", "file not found: " + given);
    apply_thresholds_file(c.servo.thresholds_file, c.servo.meta);
  }
  return c;
}

void apply_thresholds_file(const std::string& path, MetaPolicyConfig& meta) {
  YAML::Node root = io::load_yaml_file(path);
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
  m.field("view_check", meta.view_check);  // optional as well
  m.field("view_min_ratio", meta.view_min_ratio, {-10, 10});
  m.field("view_min_distance_mm", meta.view_min_distance_mm, {0, 1000});
  m.field("view_last_step", meta.view_last_step, {1, 100});
  // Optional too: which steps the slope check is made at (files without it leave the
  // configuration's).
  if (m.has("steps")) {
    std::string steps = to_string(meta.steps);
    m.choice("steps", steps, {"first", "every", "none"});
    meta.steps = check_steps_from_string(steps);
  }
  m.finish();
  if (s.has("calibration")) s.child("calibration");  // provenance, not read back
  s.finish();
}

std::string source_tree() {
  if (const char* env = std::getenv("TG_SOURCE_DIR"); env && *env) return env;
  return TG_SOURCE_DIR_DEFAULT;
}

std::string resolve_named_path(const std::string& naming_file, const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty()) return path;
  std::error_code ec;
  if (fs::path(path).is_absolute()) return path;
  const fs::path in_tree = fs::absolute(fs::path(source_tree()) / path, ec).lexically_normal();
  // No naming file: the source tree alone (beside "" would be the current folder).
  if (naming_file.empty()) return fs::exists(in_tree, ec) ? in_tree.string() : path;
  const fs::path beside =
      fs::absolute(fs::path(naming_file).parent_path() / path, ec).lexically_normal();
  if (fs::exists(beside, ec)) return beside.string();
  if (fs::exists(in_tree, ec)) return in_tree.string();
  return beside.string();
}

std::string resolve_flag_path(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty() || fs::path(path).is_absolute() || fs::exists(path, ec)) return path;
  const fs::path in_tree = fs::path(source_tree()) / path;
  if (fs::exists(in_tree, ec)) return in_tree.string();
  return path;
}

std::string path_text_problem(const std::string& path) {
  if (path.find('\0') != std::string::npos) return "the path holds a NUL byte";
  if (path.size() >= PATH_MAX)
    return "the path is " + std::to_string(path.size()) + " characters long (the limit is " +
           std::to_string(PATH_MAX - 1) + ")";
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    if (end - start > NAME_MAX)
      return "a name in the path is " + std::to_string(end - start) +
             " characters long (the limit is " + std::to_string(NAME_MAX) + ")";
    start = end + 1;
  }
  return "";
}

std::string default_config_path() {
  if (const char* env = std::getenv("TG_CONFIG")) return env;
  return source_tree() + "/config/default.yaml";
}

}  // namespace tissueguard::config

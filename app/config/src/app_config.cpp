#include <cstdlib>
#include <fstream>

#include "tissueguard/config/schema.h"

#ifndef TG_SOURCE_DIR_DEFAULT
#define TG_SOURCE_DIR_DEFAULT "."
#endif

namespace tissueguard::config {

AppConfig load_app_config(const std::string& path) {
  YAML::Node root = load_yaml_file(path);
  Section top(root, path, "");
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
  return c;
}

std::string default_config_path() {
  if (const char* env = std::getenv("TG_CONFIG")) return env;
  std::string built = std::string(TG_SOURCE_DIR_DEFAULT) + "/config/default.yaml";
  if (std::ifstream(built)) return built;
  return "config/default.yaml";
}

}  // namespace tissueguard::config

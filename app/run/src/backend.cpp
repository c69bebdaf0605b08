#include "tissueguard/core/error.h"
#include "tissueguard/run/backend_registry.h"
#include "tissueguard/run/open_session.h"

namespace tissueguard::run {

std::map<std::string, BackendFactory>& backend_registry() {
  static std::map<std::string, BackendFactory> backends;
  return backends;
}

BackendRegistration::BackendRegistration(const std::string& name, BackendFactory make) {
  backend_registry()[name] = std::move(make);
}

namespace {

// What each of the project's backends needs at build time, for the error that names one
// this build left out.
const char* needs(const std::string& name) {
  if (name == "sim") return "the simulator needs Bullet, not found at build time";
  if (name == "dvrk") return "the dVRK backend needs ROS1, not found at build time";
  if (name == "replay") return "hw/replay was left out (TG_DISABLE)";
  return nullptr;
}

}  // namespace

loop::Backend make_backend(const config::AppConfig& cfg, const loop::BackendOptions& o) {
  const auto& backends = backend_registry();
  if (auto it = backends.find(cfg.backend); it != backends.end()) return it->second(cfg, o);
  if (const char* why = needs(cfg.backend))
    throw HardwareError(cfg.source_file + ": backend: this build has no " + cfg.backend +
                        " backend (" + why + ")");
  throw ConfigError(cfg.source_file + ": backend: unknown backend '" + cfg.backend + "'");
}

}  // namespace tissueguard::run

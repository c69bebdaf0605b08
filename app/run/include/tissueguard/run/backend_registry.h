#pragma once
// The backends, registered by name as the subcommands are (app/cli/command.h). A backend is
// one file in app/run/src/backends/ that defines
//   static const tissueguard::run::BackendRegistration reg{"name", make};
// CMake builds that file only when the backend's hardware library is built, so a build
// without ROS1 has no "dvrk" entry; run::make_backend() then says so by name.
#include <functional>
#include <map>
#include <string>

#include "tissueguard/config/app_config.h"
#include "tissueguard/loop/backend.h"

namespace tissueguard::run {

/// Makes the backend from the configuration. @throw ConfigError, HardwareError
using BackendFactory =
    std::function<loop::Backend(const config::AppConfig&, const loop::BackendOptions&)>;

/// Every backend of this build, by name.
std::map<std::string, BackendFactory>& backend_registry();

struct BackendRegistration {
  BackendRegistration(const std::string& name, BackendFactory make);
};

}  // namespace tissueguard::run

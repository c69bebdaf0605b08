#pragma once
// Scenario files (config/scenarios/*.yaml): the structs are the simulated backend's own
// (hw/scenario.h); reading and resolving the files is config's.
#include <string>

#include "tissueguard/hw/scenario.h"

namespace tissueguard::config {

/// Reads and validates a scenario file; throws ConfigError (file:line: key.path: message).
hw::Scenario load_scenario(const std::string& path);

/// Resolves a scenario name or path: an existing path as is, else
/// <source>/config/scenarios/<name>.yaml.
std::string resolve_scenario_path(const std::string& name_or_path);

}  // namespace tissueguard::config

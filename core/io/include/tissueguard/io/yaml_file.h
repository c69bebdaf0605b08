#pragma once
// The strict YAML file loader (a tier below the configuration, so that the file formats can
// use it): duplicate keys, second documents and empty files are refused.
#include <yaml-cpp/yaml.h>

#include <string>

namespace tissueguard::io {

/// Loads a YAML file; a syntax error, a duplicate key or a second document becomes a
/// ConfigError with file and line; a missing file names the path.
YAML::Node load_yaml_file(const std::string& path);

}  // namespace tissueguard::io

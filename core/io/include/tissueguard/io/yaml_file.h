#pragma once
// The strict YAML file loader (a tier below the configuration, so that the file formats can
// use it): duplicate keys, second documents and empty files are refused.
#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <string>

namespace tissueguard::io {

/// The largest YAML file read [bytes]: configurations, scripts and suites are kilobytes.
inline constexpr std::size_t kMaxYamlBytes = std::size_t{16} << 20;

/// Reads a file once into memory (pipes included). Throws ConfigError naming the path.
std::string read_yaml_text(const std::string& path);
/// Parses one text strictly: a syntax error, a duplicate key (also one made through an
/// alias), a merge key, a second document or no content becomes a ConfigError naming
/// `path` and the line.
YAML::Node parse_yaml_text(const std::string& text, const std::string& path);
/// read_yaml_text, then parse_yaml_text: the file is read once.
YAML::Node load_yaml_file(const std::string& path);

}  // namespace tissueguard::io

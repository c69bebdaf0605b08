#pragma once
// Strict YAML reading: every field of a section is read through Section, which remembers
// what was read, checks type and range, and reports the file, line and key path of any
// problem. finish() rejects keys nobody asked for. One place per section (a bind function)
// declares its keys; see schema.h.
#include <yaml-cpp/yaml.h>

#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "tissueguard/core/error.h"
#include "tissueguard/io/yaml_file.h"

namespace tissueguard::config {

struct Range {
  double min{-std::numeric_limits<double>::infinity()};
  double max{std::numeric_limits<double>::infinity()};
};

/// Every setting a load read, by key path: its value after the load (as text) and whether
/// the file gave it. Lets a test hold the built-in defaults against config/default.yaml.
struct SettingValue {
  std::string value;
  bool given{false};
};
using SettingsRecord = std::map<std::string, SettingValue>;

class Section {
 public:
  /// `node` must be a map or null (an absent section: every field keeps its default).
  Section(YAML::Node node, std::string file, std::string path);

  /// Optional scalar fields: the target keeps its default when the key is absent.
  void field(const std::string& key, double& target, Range range = {});
  void field(const std::string& key, float& target, Range range = {});
  void field(const std::string& key, int& target, Range range = {});
  void field(const std::string& key, long& target, Range range = {});
  void field(const std::string& key, bool& target);
  void field(const std::string& key, std::string& target);
  /// A string that names a file or folder: its text must be a possible path (no NUL, no
  /// name over NAME_MAX, not over PATH_MAX), else file:line:key and why.
  void path_field(const std::string& key, std::string& target);
  /// One of `allowed` (error lists them).
  void choice(const std::string& key, std::string& target, const std::vector<std::string>& allowed);
  /// Fixed-size numeric list, e.g. a 3-vector [x, y, z].
  void vector(const std::string& key, std::vector<double>& target, std::size_t size,
              Range range = {});
  /// Numeric list of any length (min_size..max_size).
  void list(const std::string& key, std::vector<double>& target, std::size_t min_size = 0,
            std::size_t max_size = std::numeric_limits<std::size_t>::max(), Range range = {});
  void string_list(const std::string& key, std::vector<std::string>& target);
  /// A required field: absent is an error.
  void require(const std::string& key);

  bool has(const std::string& key) const;
  /// A nested map section (absent -> empty section). Marks the key as used.
  Section child(const std::string& key);
  /// Items of a sequence of maps (absent -> empty).
  std::vector<Section> children(const std::string& key);

  /// Throws ConfigError for every key present but never read.
  void finish() const;

  /// Records every field read from now on (and in children made from now on) into `r`.
  void record_into(SettingsRecord* r) { record_ = r; }

  /// "file:line: path.key" for messages.
  std::string where(const std::string& key) const;
  [[noreturn]] void fail(const std::string& key, const std::string& message) const;
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  YAML::Node node() const { return node_; }

 private:
  YAML::Node get(const std::string& key);
  double number(const std::string& key, const YAML::Node& n, Range range) const;
  void note(const std::string& key, const std::string& value);
  YAML::Node node_;
  std::string file_;
  std::string path_;
  std::set<std::string> used_;
  SettingsRecord* record_{nullptr};
};

}  // namespace tissueguard::config

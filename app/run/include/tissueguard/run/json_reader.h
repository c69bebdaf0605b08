#pragma once
// A typed reader of the objects in an eval run's files (summary.json, the rows of
// trials.jsonl): a key that is missing or holds another type is a FormatError naming the file
// and the key's path, never a default, so that a renamed key fails where it is read. Keys the
// writer leaves out on purpose are asked for as optional (has, optional_object).
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace tissueguard::run {

/// A 95 % interval as written: [lo, hi], or null where it is undefined.
using Interval95 = std::optional<std::pair<double, double>>;

class JsonReader {
 public:
  /// `where` names the file (and, for a row, which one); `path` is this object's key path.
  JsonReader(const nlohmann::json& j, std::string where, std::string path = "");

  bool has(const std::string& key) const;
  const nlohmann::json& raw() const { return *j_; }

  std::string string(const std::string& key) const;
  bool boolean(const std::string& key) const;
  long integer(const std::string& key) const;
  double number(const std::string& key) const;
  /// A number, or null (not measured).
  std::optional<double> number_or_null(const std::string& key) const;
  std::optional<long> integer_or_null(const std::string& key) const;
  std::optional<bool> boolean_or_null(const std::string& key) const;
  Interval95 interval(const std::string& key) const;
  std::vector<double> numbers(const std::string& key) const;
  std::vector<std::string> strings(const std::string& key) const;

  JsonReader object(const std::string& key) const;
  /// An object, or nullopt where the key is absent or null.
  std::optional<JsonReader> optional_object(const std::string& key) const;
  /// An object, or nullopt where it is null (the key is required).
  std::optional<JsonReader> object_or_null(const std::string& key) const;
  /// The elements of an array of objects.
  std::vector<JsonReader> objects(const std::string& key) const;
  /// This object's members, in the file's order, each an object.
  std::vector<std::pair<std::string, JsonReader>> members() const;

  /// "FILE: path.key".
  std::string where(const std::string& key) const;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

 private:
  const nlohmann::json& at(const std::string& key) const;
  const nlohmann::json* j_;
  std::string where_;
  std::string path_;
};

/// The JSON document in `path`; a missing file or a parse error is a FormatError naming it.
nlohmann::json read_json_file(const std::string& path);

}  // namespace tissueguard::run

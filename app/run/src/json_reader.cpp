#include "tissueguard/run/json_reader.h"

#include <fstream>

#include "tissueguard/core/error.h"

namespace tissueguard::run {

using nlohmann::json;

JsonReader::JsonReader(const json& j, std::string where, std::string path)
    : j_(&j), where_(std::move(where)), path_(std::move(path)) {
  if (!j.is_object())
    throw FormatError(where_ + ": " + (path_.empty() ? std::string("the document") : path_) +
                      ": not an object");
}

std::string JsonReader::where(const std::string& key) const {
  return where_ + ": " + (path_.empty() ? key : path_ + "." + key);
}

void JsonReader::fail(const std::string& key, const std::string& what) const {
  throw FormatError(where(key) + ": " + what);
}

bool JsonReader::has(const std::string& key) const { return j_->contains(key); }

const json& JsonReader::at(const std::string& key) const {
  const auto it = j_->find(key);
  if (it == j_->end()) fail(key, "missing");
  return *it;
}

std::string JsonReader::string(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_string()) fail(key, "not a string");
  return v.get<std::string>();
}

bool JsonReader::boolean(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_boolean()) fail(key, "not true or false");
  return v.get<bool>();
}

long JsonReader::integer(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_number_integer()) fail(key, "not an integer");
  return v.get<long>();
}

double JsonReader::number(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_number()) fail(key, "not a number");
  return v.get<double>();
}

std::optional<double> JsonReader::number_or_null(const std::string& key) const {
  const json& v = at(key);
  if (v.is_null()) return std::nullopt;
  if (!v.is_number()) fail(key, "not a number or null");
  return v.get<double>();
}

std::optional<long> JsonReader::integer_or_null(const std::string& key) const {
  const json& v = at(key);
  if (v.is_null()) return std::nullopt;
  if (!v.is_number_integer()) fail(key, "not an integer or null");
  return v.get<long>();
}

std::optional<bool> JsonReader::boolean_or_null(const std::string& key) const {
  const json& v = at(key);
  if (v.is_null()) return std::nullopt;
  if (!v.is_boolean()) fail(key, "not true, false or null");
  return v.get<bool>();
}

Interval95 JsonReader::interval(const std::string& key) const {
  const json& v = at(key);
  if (v.is_null()) return std::nullopt;
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number())
    fail(key, "not an interval [lo, hi] or null");
  return std::make_pair(v[0].get<double>(), v[1].get<double>());
}

std::vector<double> JsonReader::numbers(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_array()) fail(key, "not a list of numbers");
  std::vector<double> out;
  for (const auto& x : v) {
    if (!x.is_number()) fail(key, "not a list of numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

std::vector<std::string> JsonReader::strings(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_array()) fail(key, "not a list of strings");
  std::vector<std::string> out;
  for (const auto& x : v) {
    if (!x.is_string()) fail(key, "not a list of strings");
    out.push_back(x.get<std::string>());
  }
  return out;
}

JsonReader JsonReader::object(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_object()) fail(key, "not an object");
  return JsonReader(v, where_, path_.empty() ? key : path_ + "." + key);
}

std::optional<JsonReader> JsonReader::optional_object(const std::string& key) const {
  if (!has(key) || (*j_)[key].is_null()) return std::nullopt;
  return object(key);
}

std::optional<JsonReader> JsonReader::object_or_null(const std::string& key) const {
  if (at(key).is_null()) return std::nullopt;
  return object(key);
}

std::vector<JsonReader> JsonReader::objects(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_array()) fail(key, "not a list");
  std::vector<JsonReader> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string p = (path_.empty() ? key : path_ + "." + key) + "[" + std::to_string(i) + "]";
    if (!v[i].is_object()) throw FormatError(where_ + ": " + p + ": not an object");
    out.emplace_back(v[i], where_, p);
  }
  return out;
}

std::vector<std::pair<std::string, JsonReader>> JsonReader::members() const {
  std::vector<std::pair<std::string, JsonReader>> out;
  for (const auto& [k, v] : j_->items()) {
    const std::string p = path_.empty() ? k : path_ + "." + k;
    if (!v.is_object()) throw FormatError(where_ + ": " + p + ": not an object");
    out.emplace_back(k, JsonReader(v, where_, p));
  }
  return out;
}

json read_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(path + ": cannot be read");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw FormatError(path + ": not JSON: " + e.what());
  }
}

}  // namespace tissueguard::run

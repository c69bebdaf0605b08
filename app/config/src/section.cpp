#include "tissueguard/config/section.h"

#include "tissueguard/config/app_config.h"

#include <yaml-cpp/anchor.h>
#include <yaml-cpp/eventhandler.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace tissueguard::config {

namespace {
std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
std::string list_text(const std::vector<double>& v) {
  std::string out;
  for (double x : v) out += (out.empty() ? "" : ", ") + fmt(x);
  return "[" + out + "]";
}
}  // namespace

Section::Section(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) {
    std::ostringstream m;
    m << file_ << ":" << node_.Mark().line + 1 << ": " << (path_.empty() ? "<top>" : path_)
      << ": expected a map of settings";
    throw ConfigError(m.str());
  }
}

std::string Section::where(const std::string& key) const {
  int line = node_ ? node_.Mark().line + 1 : 0;
  // The key's own line: a null value's mark is where the parser found it missing, which
  // may be the next key's line.
  if (node_ && node_.IsMap())
    for (auto it = node_.begin(); it != node_.end(); ++it)
      if (it->first.IsScalar() && it->first.Scalar() == key) line = it->first.Mark().line + 1;
  std::ostringstream m;
  m << file_ << ":" << std::max(line, 1) << ": " << join(path_, key);
  return m.str();
}

void Section::fail(const std::string& key, const std::string& message) const {
  throw ConfigError(where(key) + ": " + message);
}

bool Section::has(const std::string& key) const {
  return node_ && node_.IsMap() && node_[key].IsDefined();
}

YAML::Node Section::get(const std::string& key) {
  used_.insert(key);
  if (!has(key)) return YAML::Node(YAML::NodeType::Undefined);
  return node_[key];
}

double Section::number(const std::string& key, const YAML::Node& n, Range range) const {
  if (!n.IsScalar()) fail(key, "expected a number");
  double v = 0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(key, "expected a number, got '" + n.Scalar() + "'");
  }
  if (!std::isfinite(v)) fail(key, "value must be finite");
  if (v < range.min || v > range.max)
    fail(key, "value " + fmt(v) + " is out of range [" + fmt(range.min) + ", " + fmt(range.max) +
                  "]");
  return v;
}

void Section::note(const std::string& key, const std::string& value) {
  if (record_) (*record_)[join(path_, key)] = SettingValue{value, has(key)};
}

void Section::field(const std::string& key, double& target, Range range) {
  auto n = get(key);
  if (n.IsDefined()) target = number(key, n, range);
  note(key, fmt(target));
}
void Section::field(const std::string& key, float& target, Range range) {
  auto n = get(key);
  if (n.IsDefined()) target = static_cast<float>(number(key, n, range));
  note(key, fmt(target));
}
void Section::field(const std::string& key, int& target, Range range) {
  long v = target;
  field(key, v, range);
  target = static_cast<int>(v);
}
void Section::field(const std::string& key, long& target, Range range) {
  auto n = get(key);
  if (n.IsDefined()) {
    double v = number(key, n, range);
    if (std::floor(v) != v) fail(key, "expected an integer, got " + fmt(v));
    target = static_cast<long>(v);
  }
  note(key, std::to_string(target));
}
void Section::field(const std::string& key, bool& target) {
  auto n = get(key);
  note(key, target ? "true" : "false");
  if (!n.IsDefined()) return;
  if (!n.IsScalar()) fail(key, "expected true or false");
  const std::string& s = n.Scalar();
  if (s == "true" || s == "True" || s == "yes" || s == "on") {
    target = true;
  } else if (s == "false" || s == "False" || s == "no" || s == "off") {
    target = false;
  } else {
    fail(key, "expected true or false, got '" + s + "'");
  }
  note(key, target ? "true" : "false");
}
void Section::field(const std::string& key, std::string& target) {
  auto n = get(key);
  if (n.IsDefined()) {
    if (!n.IsScalar()) fail(key, "expected a string");
    target = n.Scalar();
  }
  note(key, target);
}
void Section::path_field(const std::string& key, std::string& target) {
  field(key, target);
  if (const std::string why = path_text_problem(target); !why.empty()) fail(key, why);
}
void Section::choice(const std::string& key, std::string& target,
                     const std::vector<std::string>& allowed) {
  std::string v = target;
  field(key, v);
  bool ok = false;
  for (const auto& a : allowed) ok = ok || a == v;
  if (!ok) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    fail(key, "'" + v + "' is not one of: " + list);
  }
  target = v;
}
void Section::vector(const std::string& key, std::vector<double>& target, std::size_t size,
                     Range range) {
  list(key, target, size, size, range);
}
void Section::list(const std::string& key, std::vector<double>& target, std::size_t min_size,
                   std::size_t max_size, Range range) {
  auto n = get(key);
  if (!n.IsDefined()) {
    note(key, list_text(target));
    return;
  }
  if (!n.IsSequence()) fail(key, "expected a list of numbers");
  if (n.size() < min_size || n.size() > max_size) {
    if (min_size == max_size)
      fail(key, "expected " + std::to_string(min_size) + " numbers, got " +
                    std::to_string(n.size()));
    fail(key, "expected between " + std::to_string(min_size) + " and " +
                  std::to_string(max_size) + " numbers, got " + std::to_string(n.size()));
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < n.size(); ++i)
    out.push_back(number(key + "[" + std::to_string(i) + "]", n[i], range));
  target = out;
  note(key, list_text(target));
}
void Section::string_list(const std::string& key, std::vector<std::string>& target) {
  auto n = get(key);
  if (n.IsDefined()) {
    if (!n.IsSequence()) fail(key, "expected a list of strings");
    std::vector<std::string> out;
    for (std::size_t i = 0; i < n.size(); ++i) {
      if (!n[i].IsScalar()) fail(key + "[" + std::to_string(i) + "]", "expected a string");
      out.push_back(n[i].Scalar());
    }
    target = out;
  }
  std::string text;
  for (const auto& v : target) text += (text.empty() ? "" : ", ") + v;
  note(key, "[" + text + "]");
}
void Section::require(const std::string& key) {
  if (!has(key)) fail(key, "required setting is missing");
}

Section Section::child(const std::string& key) {
  auto n = get(key);
  // A section given with no keys (all commented out, or ~) would silently mean every
  // default; that is seldom what the file's author meant, so it is said, not assumed.
  if (n.IsDefined() && n.IsNull())
    fail(key, "the section is empty (every key commented out, or ~): give its keys, write {} "
              "for its defaults, or remove it");
  if (!n.IsDefined() || n.IsMap()) {
    Section out(n.IsDefined() ? n : YAML::Node(), file_, join(path_, key));
    out.record_ = record_;
    return out;
  }
  fail(key, "expected a map of settings");
}

std::vector<Section> Section::children(const std::string& key) {
  auto n = get(key);
  std::vector<Section> out;
  if (!n.IsDefined()) return out;
  if (n.IsNull())
    fail(key, "the list is empty (every entry commented out, or ~): give its entries, write [] "
              "for none, or remove it");
  if (!n.IsSequence()) fail(key, "expected a list");
  for (std::size_t i = 0; i < n.size(); ++i) {
    out.emplace_back(n[i], file_, join(path_, key) + "[" + std::to_string(i) + "]");
    out.back().record_ = record_;
  }
  return out;
}

void Section::finish() const {
  if (!node_ || !node_.IsMap()) return;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    std::string key = it->first.Scalar();
    if (!used_.count(key)) {
      std::ostringstream m;
      m << file_ << ":" << it->first.Mark().line + 1 << ": " << join(path_, key)
        << ": unknown setting";
      throw ConfigError(m.str());
    }
  }
}

}  // namespace tissueguard::config

#include "command.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace tissueguard::cli {

std::map<std::string, Command>& registry() {
  static std::map<std::string, Command> commands;
  return commands;
}

Registration::Registration(const std::string& name, const std::string& summary,
                           const std::string& usage, Runner run) {
  registry()[name] = Command{name, summary, usage, std::move(run)};
}

Args::Args(std::vector<std::string> argv, std::string command) : command_(std::move(command)) {
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a == "--help" || a == "-h") {
      help_ = true;
      continue;
    }
    if (a.rfind("--", 0) == 0) {
      std::string key = a.substr(2);
      std::string value;
      auto eq = key.find('=');
      if (eq != std::string::npos) {
        value = key.substr(eq + 1);
        key = key.substr(0, eq);
      } else if (i + 1 < argv.size() && argv[i + 1].rfind("--", 0) != 0) {
        value = argv[++i];
      } else {
        value = "\x01";  // a bare switch
      }
      if (values_.count(key)) throw UsageError("flag --" + key + " given twice");
      values_[key] = value;
    } else {
      positional_.push_back(a);
    }
  }
}

std::optional<std::string> Args::get(const std::string& flag) {
  auto it = values_.find(flag);
  if (it == values_.end()) return std::nullopt;
  used_[flag] = true;
  if (it->second == "\x01") throw UsageError("flag --" + flag + " needs a value");
  return it->second;
}

std::string Args::require(const std::string& flag) {
  auto v = get(flag);
  if (!v) throw UsageError(command_ + ": missing required flag --" + flag);
  return *v;
}

std::string Args::get_or(const std::string& flag, const std::string& fallback) {
  auto v = get(flag);
  return v ? *v : fallback;
}

namespace {

std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string range_text(IntRange r) {
  return std::to_string(r.min) + " .. " + std::to_string(r.max);
}

std::string range_text(RealRange r) {
  return std::string(r.open_min ? "(" : "[") + number_text(r.min) + ", " + number_text(r.max) +
         (r.open_max ? ")" : "]");
}

}  // namespace

long parse_int(const std::string& flag, const std::string& text, IntRange range) {
  const std::string what = "flag --" + flag + ": '" + text + "'";
  if (text.empty() || std::isspace(static_cast<unsigned char>(text.front())))
    throw UsageError(what + " is not an integer");
  errno = 0;
  char* end = nullptr;
  const long x = std::strtol(text.c_str(), &end, 10);
  if (end == text.c_str() || *end != '\0') throw UsageError(what + " is not an integer");
  if (errno == ERANGE || x < range.min || x > range.max)
    throw UsageError(what + " is out of range (" + range_text(range) + ")");
  return x;
}

double parse_real(const std::string& flag, const std::string& text, RealRange range) {
  const std::string what = "flag --" + flag + ": '" + text + "'";
  if (text.empty() || std::isspace(static_cast<unsigned char>(text.front())))
    throw UsageError(what + " is not a number");
  errno = 0;
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') throw UsageError(what + " is not a number");
  if (errno == ERANGE || !std::isfinite(x)) throw UsageError(what + " is not a finite number");
  const bool below = range.open_min ? !(x > range.min) : !(x >= range.min);
  const bool above = range.open_max ? !(x < range.max) : !(x <= range.max);
  if (below || above) throw UsageError(what + " is out of range " + range_text(range));
  return x;
}

std::vector<std::array<double, 3>> parse_points(const std::string& flag, const std::string& text,
                                                RealRange range, bool several) {
  std::vector<std::array<double, 3>> out;
  std::stringstream all(text);
  std::string one;
  while (std::getline(all, one, ';')) {
    std::stringstream ss(one);
    std::string part;
    std::vector<double> v;
    while (std::getline(ss, part, ',')) v.push_back(parse_real(flag, part, range));
    if (v.size() != 3)
      throw UsageError("flag --" + flag + ": '" + text + "' needs three numbers x,y,z");
    out.push_back({v[0], v[1], v[2]});
  }
  if (out.empty() || (!several && out.size() != 1))
    throw UsageError("flag --" + flag + ": '" + text + "' is not " +
                     (several ? "x,y,z[;x,y,z]" : "x,y,z"));
  return out;
}

long Args::get_int(const std::string& flag, long fallback, IntRange range) {
  return get_int_opt(flag, range).value_or(fallback);
}

std::optional<long> Args::get_int_opt(const std::string& flag, IntRange range) {
  auto v = get(flag);
  if (!v) return std::nullopt;
  return parse_int(flag, *v, range);
}

std::optional<double> Args::get_double_opt(const std::string& flag, RealRange range) {
  auto v = get(flag);
  if (!v) return std::nullopt;
  return parse_real(flag, *v, range);
}

double Args::get_double(const std::string& flag, double fallback, RealRange range) {
  return get_double_opt(flag, range).value_or(fallback);
}

bool Args::flag(const std::string& name) {
  auto it = values_.find(name);
  if (it == values_.end()) return false;
  used_[name] = true;
  if (it->second != "\x01")
    throw UsageError("flag --" + name + " takes no value (got '" + it->second + "')");
  return true;
}

void Args::finish() {
  std::string unknown;
  for (const auto& [k, v] : values_)
    if (!used_.count(k)) unknown += (unknown.empty() ? "--" : ", --") + k;
  if (!unknown.empty()) throw UsageError(command_ + ": unknown flag(s) " + unknown);
  if (!positional_.empty())
    throw UsageError(command_ + ": unexpected argument '" + positional_.front() + "'");
}

}  // namespace tissueguard::cli

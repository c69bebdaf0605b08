#include "command.h"

#include <cmath>
#include <cstdlib>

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

long Args::get_int(const std::string& flag, long fallback) {
  auto v = get(flag);
  if (!v) return fallback;
  char* end = nullptr;
  long x = std::strtol(v->c_str(), &end, 10);
  if (end == v->c_str() || *end != '\0')
    throw UsageError("flag --" + flag + ": '" + *v + "' is not an integer");
  return x;
}

std::optional<double> Args::get_double_opt(const std::string& flag) {
  auto v = get(flag);
  if (!v) return std::nullopt;
  char* end = nullptr;
  double x = std::strtod(v->c_str(), &end);
  if (end == v->c_str() || *end != '\0' || !std::isfinite(x))
    throw UsageError("flag --" + flag + ": '" + *v + "' is not a finite number");
  return x;
}

double Args::get_double(const std::string& flag, double fallback) {
  auto v = get_double_opt(flag);
  return v ? *v : fallback;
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

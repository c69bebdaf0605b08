#pragma once
// Subcommand registry and a strict flag parser shared by all subcommands.
// A subcommand is one file in commands/ that defines
//   static const tissueguard::cli::Registration reg{"name", "one-line summary", usage, run};
// Exit status: 0 success, 1 a failed expectation or run, 2 bad usage or bad input.
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace tissueguard::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitBadInput = 2;

/// Thrown for bad usage (unknown flag, missing value, malformed number).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parsed `--flag value` / `--switch` arguments. Unknown flags are an error: each command
/// declares what it takes, and finish() rejects the rest.
class Args {
 public:
  Args(std::vector<std::string> argv, std::string command);
  bool help() const { return help_; }
  std::optional<std::string> get(const std::string& flag);
  std::string require(const std::string& flag);
  std::string get_or(const std::string& flag, const std::string& fallback);
  long get_int(const std::string& flag, long fallback);
  double get_double(const std::string& flag, double fallback);
  std::optional<double> get_double_opt(const std::string& flag);
  bool flag(const std::string& name);  ///< a switch without value
  /// Throws UsageError naming every flag that was given but not asked for.
  void finish();
  const std::string& command() const { return command_; }

 private:
  std::string command_;
  std::map<std::string, std::string> values_;
  std::map<std::string, bool> used_;
  std::vector<std::string> positional_;
  bool help_{false};
};

using Runner = std::function<int(Args&)>;

struct Command {
  std::string name;
  std::string summary;
  std::string usage;  ///< full --help text: every flag with its meaning
  Runner run;
};

std::map<std::string, Command>& registry();

struct Registration {
  Registration(const std::string& name, const std::string& summary, const std::string& usage,
               Runner run);
};

}  // namespace tissueguard::cli

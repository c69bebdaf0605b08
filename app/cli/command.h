#pragma once
// Subcommand registry and a strict flag parser shared by all subcommands.
// A subcommand is one file in commands/ that defines
//   static const tissueguard::cli::Registration reg{"name", "one-line summary", usage, run};
// Exit status: 0 success, 1 a failed expectation or run, 2 bad usage or bad input.
#include <array>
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

/// Inclusive bounds of an integer flag.
struct IntRange {
  long min;
  long max;
};

/// Bounds of a real flag; an open end excludes its bound ((0, 1] is {0, 1, true, false}).
struct RealRange {
  double min;
  double max;
  bool open_min{false};
  bool open_max{false};
};

/// Strict number parsing shared by every flag (and list-valued flags such as --grasp): the
/// whole text must be the number, and overflow or a value outside `range` is a UsageError
/// that names the flag and the allowed range.
long parse_int(const std::string& flag, const std::string& text, IntRange range);
double parse_real(const std::string& flag, const std::string& text, RealRange range);
/// "x,y,z" (several separated by ';' when `several`) of finite numbers in `range`.
std::vector<std::array<double, 3>> parse_points(const std::string& flag, const std::string& text,
                                                RealRange range, bool several);

/// Parsed `--flag value` / `--switch` arguments. Unknown flags are an error: each command
/// declares what it takes, and finish() rejects the rest. Every numeric flag is read with
/// its range: there is no unchecked number.
class Args {
 public:
  Args(std::vector<std::string> argv, std::string command);
  bool help() const { return help_; }
  std::optional<std::string> get(const std::string& flag);
  std::string require(const std::string& flag);
  std::string get_or(const std::string& flag, const std::string& fallback);
  long get_int(const std::string& flag, long fallback, IntRange range);
  std::optional<long> get_int_opt(const std::string& flag, IntRange range);
  double get_double(const std::string& flag, double fallback, RealRange range);
  std::optional<double> get_double_opt(const std::string& flag, RealRange range);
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

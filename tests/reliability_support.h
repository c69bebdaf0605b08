#pragma once
// Shared by the reliability tests (bad input, injected faults, crash safety): run the real
// binary, make temporary directories, write a small random ensemble and a config that points
// at it, read an episode record back.
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tissueguard/policy/architecture.h"
#include "tissueguard/policy/ensemble.h"

namespace tg_rel {

namespace fs = std::filesystem;

inline std::string source_dir() {
  const char* env = std::getenv("TG_SOURCE_DIR");
  return env ? env : TG_SOURCE_DIR;
}

inline std::string binary() {
  const char* bin = std::getenv("TG_BIN");
  REQUIRE_MESSAGE(bin != nullptr, "TG_BIN must name the tissueguard binary");
  return bin;
}

/// A directory under /tmp removed at scope exit.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag) {
    std::string tmpl = (fs::temp_directory_path() / ("tg-" + tag + "-XXXXXX")).string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string str() const { return path.string(); }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

inline void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  REQUIRE_MESSAGE(out.good(), path);
  out << text;
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Result {
  int status{-1};       ///< exit status, or 128 + signal
  std::string output;   ///< stdout and stderr together
};

/// Runs `tissueguard ARGS` through the shell (ARGS may hold redirections or a prefix such as
/// `ulimit -f N;` via `prefix`).
inline Result run_tg(const std::string& args, const std::string& prefix = "") {
  const std::string cmd = prefix + " " + binary() + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  Result r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int rc = pclose(p);
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
  return r;
}

/// A small random ensemble of the lite network (256 points), written once per process: the
/// tests need a policy that loads and runs, not a trained one.
inline std::string random_ensemble_dir() {
  static const std::string dir = [] {
    const fs::path d = fs::temp_directory_path() / ("tg-rel-ensemble-" + std::to_string(getpid()));
    tissueguard::policy::write_random_ensemble(d.string(), tissueguard::policy::lite_architecture(), 3, 7);
    return d.string();
  }();
  return dir;
}

struct EnsembleCleanup {
  ~EnsembleCleanup() {
    std::error_code ec;
    fs::remove_all(fs::temp_directory_path() / ("tg-rel-ensemble-" + std::to_string(getpid())), ec);
  }
};

/// A config for short simulated episodes on the random ensemble. `extra_servo` is added to
/// the servo section (indented two spaces per line by the caller).
inline std::string write_config(const TempDir& dir, const std::string& ensemble_dir, int max_steps,
                                const std::string& extra_servo = "") {
  std::ostringstream c;
  c << "backend: sim\n"
    << "scenario: " << source_dir() << "/config/scenarios/default.yaml\n"
    << "servo:\n"
    << "  max_steps: " << max_steps << "\n"
    << "  meta_policy:\n"
    << "    position_threshold_mm2: 1.0e6\n"  // never request: faults alone must stop the arm
    << "    rotation_threshold_rad: 10.0\n"
    << extra_servo << "policy:\n"
    << "  ensemble_dir: " << ensemble_dir << "\n"
    << "  threads: 1\n";
  const std::string path = dir / "config.yaml";
  write_file(path, c.str());
  return path;
}

/// Parses every complete line of a JSONL file; a torn last line is returned in `torn`.
inline std::vector<nlohmann::json> parse_jsonl(const std::string& path, std::string* torn = nullptr) {
  std::vector<nlohmann::json> lines;
  const std::string text = read_file(path);
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t nl = text.find('\n', start);
    if (nl == std::string::npos) {
      if (torn) *torn = text.substr(start);
      break;
    }
    lines.push_back(nlohmann::json::parse(text.substr(start, nl - start)));
    start = nl + 1;
  }
  return lines;
}

}  // namespace tg_rel

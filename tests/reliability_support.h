#pragma once
// Shared by the reliability tests (bad input, injected faults, crash safety): run the real
// binary (binary_support.h), write a small random ensemble and a config that points at it,
// read an episode record back.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "binary_support.h"
#include "tissueguard/policy/architecture.h"
#include "tissueguard/policy/ensemble.h"

namespace tg_rel {

namespace fs = std::filesystem;

using tg_test_support::binary;
using tg_test_support::read_file;
using tg_test_support::Result;
using tg_test_support::run_tg;
using tg_test_support::source_dir;
using tg_test_support::TempDir;
using tg_test_support::write_file;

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

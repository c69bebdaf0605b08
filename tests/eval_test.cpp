// The evaluation harness end to end on a tiny suite: every output is produced and
// well-formed, and calibrate reads it back. Random-weight ensemble: outputs, not numbers.
#include <doctest/doctest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "random_ensemble_config.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
const std::string kRoot = "/tmp/tg_eval_test";

int sh(const std::string& cmd, std::string* out = nullptr) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  std::array<char, 4096> buf{};
  std::string text;
  while (std::fgets(buf.data(), buf.size(), p)) text += buf.data();
  if (out) *out = text;
  return WEXITSTATUS(pclose(p));
}
}  // namespace

TEST_CASE("a small suite writes trials, summary, Table I and figures, and calibrate reads them") {
  fs::remove_all(kRoot);
  fs::create_directories(kRoot);
  const std::string config =
      tg_test_support::random_ensemble_config(
          kRoot, 3, 11, {{"max_steps: 12", "max_steps: 3"}, {"termination_mm: 1.0", "termination_mm: 0.0"}});
  const std::string src = TG_SOURCE_DIR;
  std::ofstream(kRoot + "/suite.yaml")
      << "name: tiny\nconfig: " << config << "\nworkers: 2\nmc_dropout_rates: [0.5]\n"
      << "mc_groups: [in-distribution]\ngroups:\n"
      << "  - {name: calibration-in, scenario: " << src << "/config/scenarios/default.yaml, trials: 2, first_seed: 11, calibration: true}\n"
      << "  - {name: in-distribution, scenario: " << src << "/config/scenarios/default.yaml, trials: 1, first_seed: 21}\n"
      << "  - {name: ood-grasp, scenario: " << src << "/config/scenarios/suboptimal_grasp.yaml, trials: 1, first_seed: 31}\n";
  const std::string bin = std::getenv("TG_BIN");
  std::string out;
  const int rc = sh(bin + " eval --suite " + kRoot + "/suite.yaml --out " + kRoot + "/run", &out);
  INFO(out);
  REQUIRE(rc == 0);
  const json s = json::parse(std::ifstream(kRoot + "/run/summary.json"));
  CHECK(s["trials"] == 4);
  CHECK(s["episodes"].size() == 4);
  for (const auto& e : s["episodes"]) {
    CHECK(e.contains("scenario"));
    CHECK(e.contains("success"));
    CHECK(e.contains("requested_at_step"));
    CHECK(e.contains("final_distance_mm"));
  }
  for (const char* f : {"accuracy", "fpr", "fnr", "system_success", "autonomy", "baseline_success"})
    CHECK(s["confusion"].contains(f));
  CHECK(s["tables"].contains("in-distribution"));
  CHECK(s["alone_success_by_group"].contains("in-distribution (MC dropout 50%)"));
  std::ifstream table(kRoot + "/run/table.md");
  std::string md((std::istreambuf_iterator<char>(table)), {});
  CHECK(md.find("| in-distribution | Positional |") != std::string::npos);
  CHECK(fs::exists(kRoot + "/run/roc_position.png"));
  CHECK(fs::exists(kRoot + "/run/threshold_sweep_position.png"));
  const int crc = sh(bin + " calibrate --trials " + kRoot + "/run --out " + kRoot + "/th.yaml --p-fail-fp 0.5", &out);
  INFO(out);
  CHECK(crc == 0);
  std::ifstream th(kRoot + "/th.yaml");
  std::string y((std::istreambuf_iterator<char>(th)), {});
  CHECK(y.find("position_threshold_mm2:") != std::string::npos);
  // The results page is generated from the run, figures copied beside it.
  const int rrc = sh(bin + " eval --report " + kRoot + "/run --docs " + kRoot + "/docs", &out);
  INFO(out);
  CHECK(rrc == 0);
  std::ifstream page(kRoot + "/docs/RESULTS.md");
  std::string results((std::istreambuf_iterator<char>(page)), {});
  CHECK(results.find("## Table I") != std::string::npos);
  CHECK(results.find("| in-distribution | Positional |") != std::string::npos);
  CHECK(fs::exists(kRoot + "/docs/results/summary.json"));
  CHECK(fs::exists(kRoot + "/docs/results/roc_position.png"));
}

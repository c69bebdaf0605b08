// tissueguard soak through the real binary: the flags that shape the run (--first-seed,
// --tick-bound) change what runs, and a stuck episode is named with exit status 1.
#include <nlohmann/json.hpp>

#include "reliability_support.h"

using namespace tg_rel;

namespace {
EnsembleCleanup cleanup_ensemble;
}  // namespace

TEST_CASE(
    "soak runs trial seeds from --first-seed on, and --tick-bound makes a long episode stuck") {
  TempDir d("soak");
  // Never converged (termination 0 mm), never requested: an episode runs to its step limit.
  const std::string config = write_config(d, random_ensemble_dir(), 20, "  termination_mm: 0.0\n");
  for (long first : {40L, 7L}) {
    const std::string out = d / ("seeds-" + std::to_string(first));
    const Result r = run_tg("soak --episodes 2 --quiet --config " + config + " --first-seed " +
                            std::to_string(first) + " --out " + out);
    INFO(r.output);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(read_file(out + "/soak.json"));
    REQUIRE(j["runs"].size() == 2);
    CHECK(j["runs"][0]["trial_seed"] == first);
    CHECK(j["runs"][1]["trial_seed"] == first + 1);
  }
  for (int bound : {1, 3}) {
    const std::string out = d / ("bound-" + std::to_string(bound));
    const Result r = run_tg("soak --episodes 1 --quiet --config " + config + " --tick-bound " +
                            std::to_string(bound) + " --out " + out);
    INFO(r.output);
    CHECK(r.status == 1);
    CHECK(r.output.find("stuck") != std::string::npos);
    const auto j = nlohmann::json::parse(read_file(out + "/soak.json"));
    CHECK(j["runs"][0]["ticks"] == bound);
    CHECK(j["runs"][0]["stuck"] == true);
  }
}

// tissueguard bench (app/cli/commands/bench.cpp) through the binary: what a run reports about
// the host it ran on. Speeds are measured by the command, never asserted here.
#include <doctest/doctest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>

#include "binary_support.h"

using tg_test_support::run_tg;

namespace {

// The smallest run: lite, one member, one timed repeat, no training.
const char* kShortRun =
    "bench --arch lite --members 1 --repeat 1 --samples 2 --train-samples 0 --gemm 256";

}  // namespace

TEST_CASE("a bench run samples both peaks at its start and after each configuration") {
  const auto r = run_tg(kShortRun);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.output);
  const auto& samples = j["peaks"]["samples"];
  REQUIRE(samples.size() == 2);
  CHECK(samples[0]["at"] == "start");
  CHECK(samples[1]["at"] == "after lite");
  double lo_gemm = 1e300, hi_gemm = 0, lo_fma = 1e300, hi_fma = 0;
  for (const auto& s : samples) {
    CHECK(s["gemm_gflops"].get<double>() > 0);
    CHECK(s["fma_gflops"].get<double>() > 0);
    lo_gemm = std::min(lo_gemm, s["gemm_gflops"].get<double>());
    hi_gemm = std::max(hi_gemm, s["gemm_gflops"].get<double>());
    lo_fma = std::min(lo_fma, s["fma_gflops"].get<double>());
    hi_fma = std::max(hi_fma, s["fma_gflops"].get<double>());
  }
  // The rates of the run are judged against the first sample.
  CHECK(j["gemm_peak_gflops"].get<double>() == samples[0]["gemm_gflops"].get<double>());
  CHECK(j["fma_peak_gflops"].get<double>() == samples[0]["fma_gflops"].get<double>());
  const double gemm_spread = j["peaks"]["gemm_spread"].get<double>();
  const double fma_spread = j["peaks"]["fma_spread"].get<double>();
  CHECK(gemm_spread == doctest::Approx((hi_gemm - lo_gemm) / hi_gemm));
  CHECK(fma_spread == doctest::Approx((hi_fma - lo_fma) / hi_fma));
  CHECK(j["peaks"]["steady"].get<bool>() == (std::max(gemm_spread, fma_spread) <= 0.05));
}

TEST_CASE("the bench's table says how far the host's peaks moved and what that means") {
  const auto r = run_tg(std::string(kShortRun) + " --table");
  REQUIRE(r.status == 0);
  CHECK(r.output.find("## The host during the run") != std::string::npos);
  CHECK(r.output.find("| after lite |") != std::string::npos);
  const bool steady = r.output.find("a steady host") != std::string::npos;
  const bool unsteady = r.output.find("an unsteady host") != std::string::npos;
  CHECK(steady != unsteady);
}

TEST_CASE("a bench run judges the training rate against the rate its step's arithmetic allows") {
  const auto r = run_tg(
      "bench --arch lite --members 1 --repeat 1 --samples 2 --gemm 256 --train-samples 8 "
      "--train-batch 2 --train-members 1");
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.output);
  const auto& c = j["configurations"]["lite"];
  const auto& roof = c["training"]["roofline"];
  const double flop = 1e9 * roof["gflop_per_member_sample"].get<double>();
  // A step is a forward pass and two gradients of (nearly) every product: a little under
  // three times one member's forward count without the geometry.
  double forward = 0;
  for (const auto& s : c["roofline"]["single"]["stages"])
    if (s["stage"] != "geometry") forward += 1e9 * s["gflop"].get<double>();
  CHECK(flop > 2.8 * forward);
  CHECK(flop < 3.0 * forward);
  const double peak = j["gemm_peak_gflops"].get<double>();
  const double bound = roof["bound_member_samples_per_s"].get<double>();
  CHECK(bound == doctest::Approx(peak * 1e9 / flop));
  const double rate = c["training"]["member_samples_per_s"].get<double>();
  CHECK(roof["of_peak"].get<double>() == doctest::Approx(rate / bound));
  CHECK(roof["of_fma_peak"].get<double>() ==
        doctest::Approx(rate * flop / 1e9 / j["fma_peak_gflops"].get<double>()));
  // And against the same run's batched encoders (the levels of inference).
  double level_flop = 0, level_s = 0;
  for (const auto& s : c["roofline"]["batched"]["stages"])
    if (s["stage"] != "geometry" && s["stage"] != "head") {
      level_flop += 1e9 * s["gflop"].get<double>();
      level_s += s["ms"].get<double>() / 1e3;
    }
  REQUIRE(level_s > 0);
  CHECK(roof["over_batched_encoders"].get<double>() ==
        doctest::Approx(rate * flop / (level_flop / level_s)));
}

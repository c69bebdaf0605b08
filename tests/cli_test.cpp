#include <doctest/doctest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "binary_support.h"

using tg_test_support::run_tg;

TEST_CASE("metrics on the paper's positional counts prints its figures as JSON") {
  auto r = run_tg("metrics --tp 19 --fp 4 --fn 2 --tn 15");
  CHECK(r.status == 0);
  CHECK(r.output.find("\"accuracy\": 0.85") != std::string::npos);
  CHECK(r.output.find("\"system_success\": 0.95") != std::string::npos);
  CHECK(r.output.find("\"baseline_success\": 0.475") != std::string::npos);
  CHECK(r.output.find("\"fpr\": 0.2105") != std::string::npos);
  CHECK(r.output.find("\"fnr\": 0.0952") != std::string::npos);
  CHECK(r.output.find("\"autonomy\": 0.789") != std::string::npos);
  // 15 of 19 left autonomous: Wilson's 95 % interval is about [0.567, 0.915].
  const auto j = nlohmann::json::parse(r.output);
  REQUIRE(j["autonomy_ci95"].is_array());
  CHECK(j["autonomy_ci95"][0].get<double>() == doctest::Approx(0.5667).epsilon(1e-3));
  CHECK(j["autonomy_ci95"][1].get<double>() == doctest::Approx(0.9149).epsilon(1e-3));
  CHECK(nlohmann::json::parse(run_tg("metrics --tp 0 --fp 0 --fn 0 --tn 0").output)["autonomy_ci95"]
            .is_null());
}

TEST_CASE("a missing or unknown flag exits with status 2 and says why") {
  auto missing = run_tg("metrics --tp 1 --fp 1 --fn 1");
  CHECK(missing.status == 2);
  CHECK(missing.output.find("--tn") != std::string::npos);
  auto unknown = run_tg("metrics --tp 1 --fp 1 --fn 1 --tn 1 --tx 3");
  CHECK(unknown.status == 2);
  CHECK(unknown.output.find("unknown flag(s) --tx") != std::string::npos);
  auto sub = run_tg("frobnicate");
  CHECK(sub.status == 2);
}

TEST_CASE("every subcommand answers --help") {
  auto top = run_tg("--help");
  CHECK(top.status == 0);
  CHECK(top.output.find("metrics") != std::string::npos);
  CHECK(run_tg("metrics --help").status == 0);
}

#include <doctest/doctest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

namespace {
struct Result {
  int status;
  std::string out;
};
Result run(const std::string& args) {
  const char* bin = std::getenv("TG_BIN");
  REQUIRE(bin != nullptr);
  std::string cmd = std::string(bin) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p)) out += buf.data();
  int rc = pclose(p);
  return {WEXITSTATUS(rc), out};
}
}  // namespace

TEST_CASE("metrics on the paper's positional counts prints its figures as JSON") {
  auto r = run("metrics --tp 19 --fp 4 --fn 2 --tn 15");
  CHECK(r.status == 0);
  CHECK(r.out.find("\"accuracy\": 0.85") != std::string::npos);
  CHECK(r.out.find("\"system_success\": 0.95") != std::string::npos);
  CHECK(r.out.find("\"baseline_success\": 0.475") != std::string::npos);
  CHECK(r.out.find("\"fpr\": 0.2105") != std::string::npos);
  CHECK(r.out.find("\"fnr\": 0.0952") != std::string::npos);
  CHECK(r.out.find("\"autonomy\": 0.789") != std::string::npos);
  // 15 of 19 left autonomous: Wilson's 95 % interval is about [0.567, 0.915].
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["autonomy_ci95"].is_array());
  CHECK(j["autonomy_ci95"][0].get<double>() == doctest::Approx(0.5667).epsilon(1e-3));
  CHECK(j["autonomy_ci95"][1].get<double>() == doctest::Approx(0.9149).epsilon(1e-3));
  CHECK(nlohmann::json::parse(run("metrics --tp 0 --fp 0 --fn 0 --tn 0").out)["autonomy_ci95"]
            .is_null());
}

TEST_CASE("a missing or unknown flag exits with status 2 and says why") {
  auto missing = run("metrics --tp 1 --fp 1 --fn 1");
  CHECK(missing.status == 2);
  CHECK(missing.out.find("--tn") != std::string::npos);
  auto unknown = run("metrics --tp 1 --fp 1 --fn 1 --tn 1 --tx 3");
  CHECK(unknown.status == 2);
  CHECK(unknown.out.find("unknown flag(s) --tx") != std::string::npos);
  auto sub = run("frobnicate");
  CHECK(sub.status == 2);
}

TEST_CASE("every subcommand answers --help") {
  auto top = run("--help");
  CHECK(top.status == 0);
  CHECK(top.out.find("metrics") != std::string::npos);
  CHECK(run("metrics --help").status == 0);
}

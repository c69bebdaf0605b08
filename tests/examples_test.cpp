// The documented examples (docs/examples/*.yaml, docs/headless.md) as a newcomer runs them:
// `tissueguard headless --script F --out D` with the default config and the shipped
// ensemble, nothing else. Each must exit 0, which means its own `expect` block held.
#include <algorithm>
#include <nlohmann/json.hpp>
#include <vector>

#include "binary_support.h"

using namespace tg_test_support;
using nlohmann::json;

namespace {

std::vector<fs::path> examples() {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(fs::path(source_dir()) / "docs/examples"))
    if (e.path().extension() == ".yaml") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST_CASE("every shipped example states what it expects") {
  const auto files = examples();
  REQUIRE(files.size() >= 5);
  for (const auto& f : files) {
    CAPTURE(f.string());
    const std::string text = read_file(f.string());
    CHECK(text.rfind("# ", 0) == 0);  // opens with the comment that says what it shows
    CHECK(text.find("\nexpect:") != std::string::npos);
  }
}

TEST_CASE("every shipped example passes with the default config") {
  for (const auto& f : examples()) {
    SUBCASE(f.filename().string().c_str()) {
      TempDir d("example");
      // The default config is config/default.yaml unless TG_CONFIG names another.
      const Result r =
          run_tg("headless --script " + f.string() + " --out " + (d / "out"), "env -u TG_CONFIG");
      INFO(r.output);
      CHECK(r.status == 0);
      REQUIRE(fs::exists(d / "out/summary.json"));
      const json summary = json::parse(read_file(d / "out/summary.json"));
      CHECK(summary["expectations_met"] == true);
      CHECK(summary["expectation_failures"].empty());
      CHECK(fs::exists(d / "out/episode.jsonl"));
    }
  }
}

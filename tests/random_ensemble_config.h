#pragma once
// Tests that run the real loop need an ensemble; these use random weights (the loop's
// mechanics are under test, not the policy's skill): a random `lite` ensemble under `root`
// and a copy of config/default.yaml that points at it, with optional textual edits.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "tissueguard/policy/architecture.h"
#include "tissueguard/policy/ensemble.h"

namespace tg_test_support {

inline std::string random_ensemble_config(
    const std::filesystem::path& root, int members = 3, long seed = 7,
    const std::vector<std::pair<std::string, std::string>>& edits = {}) {
  std::filesystem::create_directories(root);
  const std::string ens = (root / "ensemble").string();
  std::filesystem::remove_all(ens);
  tissueguard::policy::write_random_ensemble(ens, tissueguard::policy::lite_architecture(), members, seed);
  std::ifstream in(std::string(TG_SOURCE_DIR) + "/config/default.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  auto replace = [&](const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    REQUIRE_MESSAGE(at != std::string::npos, "config/default.yaml has no '" << from << "'");
    text.replace(at, from.size(), to);
  };
  replace("ensemble_dir: assets/ensemble", "ensemble_dir: " + ens);
  // The shipped calibration is the shipped ensemble's; random members keep the listed values.
  replace("thresholds_file: config/thresholds.yaml", "thresholds_file: \"\"");
  for (const auto& [from, to] : edits) replace(from, to);
  const std::string cfg = (root / "config.yaml").string();
  std::ofstream(cfg) << text;
  return cfg;
}

}  // namespace tg_test_support

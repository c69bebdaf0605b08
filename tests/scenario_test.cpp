// Scenario files: the shipped ones load, bad ones fail with file:line:key, trials are drawn
// reproducibly within the ranges.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <unistd.h>

#include "tissueguard/config/scenario.h"
#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/trial.h"

namespace fs = std::filesystem;
using tissueguard::ConfigError;
using tissueguard::config::load_scenario;

namespace {
std::string scenario_dir() { return std::string(TG_SOURCE_DIR) + "/config/scenarios"; }

// Writes `text` to a temporary scenario file and returns the error message of loading it.
std::string error_of(const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("tg_scenario_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(p) << text;
  std::string msg;
  try {
    load_scenario(p.string());
  } catch (const ConfigError& e) {
    msg = e.what();
  }
  fs::remove(p);
  return msg;
}
}  // namespace

TEST_CASE("every shipped scenario file loads, and the required ones exist") {
  int n = 0;
  for (const auto& e : fs::directory_iterator(scenario_dir())) {
    if (e.path().extension() != ".yaml") continue;
    CAPTURE(e.path().string());
    const auto sc = load_scenario(e.path().string());
    CHECK_FALSE(sc.name.empty());
    CHECK(sc.name == e.path().stem().string());  // name matches the file
    ++n;
  }
  for (const char* f : {"default", "suboptimal_grasp", "fold", "thick_slab", "hemisphere",
                        "chicken", "bovine", "bimanual"})
    CHECK(fs::exists(scenario_dir() + "/" + f + ".yaml"));
  CHECK(n >= 8);
}

TEST_CASE("scenario ids are unique across the shipped files") {
  std::set<long> ids;
  for (const auto& e : fs::directory_iterator(scenario_dir()))
    if (e.path().extension() == ".yaml") CHECK(ids.insert(load_scenario(e.path().string()).id).second);
}

TEST_CASE("an unknown key is an error naming the file, the line and the key path") {
  const std::string m = error_of("name: x\ntissue:\n  shape: box\n  lenght_m: 0.1\n");
  CHECK(m.find("tg_scenario_") != std::string::npos);
  CHECK(m.find(":4:") != std::string::npos);  // line 4
  CHECK(m.find("tissue.lenght_m") != std::string::npos);
  CHECK(m.find("unknown setting") != std::string::npos);
}

TEST_CASE("bad values are errors with their key: range, order, choice, type") {
  CHECK(error_of("name: x\ntissue:\n  length_m: [0.2, 0.1]\n").find("tissue.length_m") !=
        std::string::npos);
  CHECK(error_of("name: x\ntissue:\n  length_m: [0.2, 0.1]\n").find("min > max") !=
        std::string::npos);
  CHECK(error_of("name: x\ntissue:\n  thickness_m: 0.5\n").find("out of range") != std::string::npos);
  CHECK(error_of("name: x\ntissue:\n  attachment: glued\n").find("tissue.attachment") !=
        std::string::npos);
  CHECK(error_of("name: x\nmaterial:\n  preset: jelly\n").find("material.preset") !=
        std::string::npos);
  CHECK(error_of("name: x\ncamera:\n  width_px: wide\n").find("camera.width_px") !=
        std::string::npos);
  CHECK(error_of("name: x\ntissue:\n  grid: [12, 8]\n").find("expected 3 numbers") !=
        std::string::npos);
  CHECK(error_of("id: 3\n").find("name") != std::string::npos);  // name is required
}

TEST_CASE("cross-field rules: custom material, left arm only when bimanual, camera target") {
  CHECK(error_of("name: x\nmaterial:\n  preset: custom\n").find("youngs_modulus_pa") !=
        std::string::npos);
  CHECK(error_of("name: x\ngoal:\n  kind: bimanual\n").find("goal.left_grasp") != std::string::npos);
  CHECK(error_of("name: x\ngoal:\n  kind: transform\n  left_grasp:\n    region_x: 0.5\n")
            .find("only a bimanual goal") != std::string::npos);
  CHECK(error_of("name: x\ncamera:\n  position_m: [0, 0, 0.3]\n  target_m: [0, 0, 0.3]\n")
            .find("camera.target_m") != std::string::npos);
  CHECK(error_of("name: x\ngoal:\n  kind: fold\n  made_with_grasp:\n    mode: top_region\n")
            .find("only a transform goal can be made by another grasp") != std::string::npos);
  CHECK(error_of("name: x\ngoal:\n  made_with_grasp:\n    mode: nowhere\n")
            .find("goal.made_with_grasp.mode") != std::string::npos);
  CHECK(error_of("name: x\n").empty());  // the minimal file is valid
}

TEST_CASE("a trial seed draws the same instance every time, within the ranges") {
  const auto sc = load_scenario(scenario_dir() + "/default.yaml");
  const auto a = tissueguard::hw::sim::draw_tissue(sc, 7);
  const auto b = tissueguard::hw::sim::draw_tissue(sc, 7);
  const auto c = tissueguard::hw::sim::draw_tissue(sc, 8);
  CHECK(a.shape.length_m == b.shape.length_m);
  CHECK(a.shape.width_m == b.shape.width_m);
  CHECK(a.material.youngs_modulus_pa == b.material.youngs_modulus_pa);
  CHECK(a.shape.length_m != c.shape.length_m);
  for (std::uint64_t s = 0; s < 50; ++s) {
    const auto t = tissueguard::hw::sim::draw_tissue(sc, s);
    CHECK(t.shape.length_m >= 0.10);
    CHECK(t.shape.length_m <= 0.20);
    CHECK(t.shape.thickness_m >= 0.02);
    CHECK(t.shape.thickness_m <= 0.03);
    CHECK(t.material.youngs_modulus_pa == 5000);  // the 5 kPa preset
  }
}

TEST_CASE("presets: the out-of-distribution tissues bracket the training families") {
  using tissueguard::hw::sim::material_preset;
  CHECK(material_preset("1kpa").youngs_modulus_pa.min == 1000);
  CHECK(material_preset("10kpa").youngs_modulus_pa.max == 10000);
  CHECK(material_preset("chicken").youngs_modulus_pa.max < 1000);   // softer than all
  CHECK(material_preset("bovine").youngs_modulus_pa.min > 10000);   // stiffer than all
  CHECK(material_preset("bovine").heterogeneity.min > material_preset("chicken").heterogeneity.max);
  CHECK_THROWS_AS(material_preset("tofu"), ConfigError);
}

#include <doctest/doctest.h>

#include "tissueguard/ui/console_header.h"

using namespace tissueguard::ui;

namespace {

HeaderFields sim_fields() {
  HeaderFields f;
  f.state = "AUTONOMOUS";
  f.step = 4;
  f.time_s = 3.14;
  f.simulated_time = true;
  f.frame_age_s = 0.04;
  f.decision_ms = 38;
  f.policy = "ensemble of 5 lite members (assets/ensemble)";
  f.render_ms = 2;
  f.convert_ms = 7;
  f.draw_ms = 1;
  f.title = "tissueguard";
  f.source = source_description(
      "simulated PSM + depth camera, Bullet FEM (config/scenarios/default.yaml, trial 1)",
      "config/scenarios/default.yaml", true);
  return f;
}

}  // namespace

TEST_CASE("at 80 columns the header starts with the state, step, time and frame age") {
  const std::string h = header_text(sim_fields(), 80);
  CHECK(h.size() <= 80);
  CHECK(h.rfind(" AUTONOMOUS  step 4  sim t 3.1 s  frame age 0.04 s", 0) == 0);
}

TEST_CASE("items that do not fit whole are left out, and the descriptions are cut with an ellipsis") {
  const HeaderFields f = sim_fields();
  const std::string wide = header_text(f, 400);
  CHECK(wide.find("decision 38 ms") != std::string::npos);
  CHECK(wide.find("view 2+7 ms  draw 1 ms") != std::string::npos);
  CHECK(wide.find("tissueguard: simulated PSM") != std::string::npos);
  CHECK(wide.find("...") == std::string::npos);
  // The descriptions come last.
  CHECK(wide.find("tissueguard:") > wide.find("draw 1 ms"));
  for (int width = 40; width < static_cast<int>(wide.size()); ++width) {
    CAPTURE(width);
    const std::string h = header_text(f, width);
    CHECK(static_cast<int>(h.size()) <= width);
    // Never half an item: a number is shown with its unit or not at all.
    CHECK((h.find("decision") == std::string::npos || h.find("decision 38 ms") != std::string::npos));
    CHECK((h.find("view") == std::string::npos || h.find("draw 1 ms") != std::string::npos));
    if (h.find("tissueguard") != std::string::npos && h.find("trial 1)") == std::string::npos)
      CHECK(h.substr(h.size() - 3) == "...");
  }
}

TEST_CASE("the paused mark stays beside the state") {
  HeaderFields f = sim_fields();
  f.paused = true;
  CHECK(header_text(f, 80).rfind(" AUTONOMOUS [PAUSED]  step 4", 0) == 0);
}

TEST_CASE("the session time is labelled as simulated only on the simulator") {
  HeaderFields f = sim_fields();
  CHECK(header_text(f, 80).find("sim t 3.1 s") != std::string::npos);
  f.simulated_time = false;
  const std::string h = header_text(f, 80);
  CHECK(h.find("sim t") == std::string::npos);
  CHECK(h.find("  t 3.1 s") != std::string::npos);
}

TEST_CASE("the scenario is named once, and only on the simulator") {
  // The simulator's description already holds the scenario path: not repeated.
  const std::string sim = source_description(
      "simulated PSM + depth camera, Bullet FEM (config/scenarios/default.yaml, trial 1)",
      "config/scenarios/default.yaml", true);
  CHECK(sim == "simulated PSM + depth camera, Bullet FEM (config/scenarios/default.yaml, trial 1)");
  CHECK(source_description("sim", "fake", true) == "sim, scenario fake");
  // On the dVRK the configured scenario means nothing.
  CHECK(source_description("dVRK PSM1 over ROS1, camera /camera/depth/color/points",
                           "config/scenarios/default.yaml", false) ==
        "dVRK PSM1 over ROS1, camera /camera/depth/color/points");
}

TEST_CASE("cutting with an ellipsis keeps short text and marks cut text") {
  CHECK(cut_with_ellipsis("abc", 5) == "abc");
  CHECK(cut_with_ellipsis("abcdefgh", 6) == "abc...");
  CHECK(cut_with_ellipsis("abcdefgh", 2) == "ab");
  CHECK(cut_with_ellipsis("abcdefgh", 0).empty());
}

TEST_CASE("the ensemble's identity shows at 80 columns as its folder's name and manifest CRC") {
  CHECK(short_identity("/work/x/assets/ensemble (manifest crc32 71d21055)") ==
        "ensemble 71d21055");
  CHECK(short_identity("/data/lab-ens/ (manifest crc32 0000abcd)") ==
        "ensemble lab-ens 0000abcd");
  CHECK(short_identity("").empty());
  CHECK(short_identity("oracle") == "oracle");
  HeaderFields f;
  f.state = "AUTONOMOUS";
  f.policy_identity = "/work/x/assets/ensemble (manifest crc32 71d21055)";
  const std::string line = header_text(f, 80);
  CHECK(line.size() <= 80);
  CHECK(line.find("ensemble 71d21055") != std::string::npos);
}

#include "tissueguard/ui/console_state_line.h"

#include <doctest/doctest.h>

#include <cmath>

using namespace tissueguard;
using tissueguard::ui::state_line_text;

TEST_CASE(
    "in autonomy the line names the meta-policy's mode, its steps and whether the arm moves") {
  loop::SessionSnapshot s;
  s.arm_moving = true;
  const std::string line = state_line_text(s, 1.0, 2.0);
  CHECK(line.find("arm moving") == 0);  // first: a narrow panel cuts from the right
  CHECK(line.find(std::string("meta-policy: ") + to_string(s.meta.mode) + " at t = 1") !=
        std::string::npos);
  CHECK(line.find("progress") == std::string::npos);
  s.meta.steps = CheckSteps::kEvery;
  CHECK(state_line_text(s, 1.0, 2.0).find(" at every step") != std::string::npos);
  s.meta.steps = CheckSteps::kList;
  s.meta.step_list = {1, 3};
  CHECK(state_line_text(s, 1.0, 2.0).find(" at t = 1, 3") != std::string::npos);
}

TEST_CASE("with the progress check on, autonomy shows the first step's ratio against its bound") {
  loop::SessionSnapshot s;
  s.meta.progress_check = true;
  s.meta.progress_min_ratio = 0.37;
  CHECK(state_line_text(s, 1.0, 2.0).find("progress - (request below 0.37)") != std::string::npos);
  s.progress1 = 0.8149;
  CHECK(state_line_text(s, 1.0, 2.0).find("progress 0.81 (request below 0.37)") !=
        std::string::npos);
  s.progress1 = -0.1;
  CHECK(state_line_text(s, 1.0, 2.0).find("progress -0.10") != std::string::npos);
}

TEST_CASE("a request and a hold say which keys take over, resume or stop") {
  loop::SessionSnapshot s;
  s.meta.progress_check = true;
  s.state = SupervisorState::kRequested;
  CHECK(state_line_text(s, 1.0, 2.0) == "SPACE take over   e e-stop");
  s.state = SupervisorState::kHold;
  CHECK(state_line_text(s, 1.0, 2.0) == "SPACE take over   r resume autonomy");
}

TEST_CASE(
    "in teleop the line says how the surgeon drives: jog keys in sim, the master on a robot") {
  loop::SessionSnapshot s;
  s.state = SupervisorState::kTeleop;
  s.simulated_backend = true;
  CHECK(state_line_text(s, 1.5, 3.0) == "keyboard jog: step 1.5 mm / 3.0 deg  (g: sim surgeon)");
  s.simulated_backend = false;
  CHECK(state_line_text(s, 1.5, 3.0) == "master console teleop: not following yet");
  s.teleop_following = true;
  CHECK(state_line_text(s, 1.5, 3.0) == "master console teleop: FOLLOWING");
}

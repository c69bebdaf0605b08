// The setup screen's keys and reactions, without a terminal.
#include "tissueguard/ui/setup_screen.h"

#include <doctest/doctest.h>

using namespace tissueguard;
using loop::SetupPhase;
using ui::SetupAction;

namespace {
loop::SetupSnapshot surgeon_with_goal(double from_start_m) {
  loop::SetupSnapshot s;
  s.phase = SetupPhase::kSurgeon;
  s.captured = {"goals/goal-001.pcd"};
  s.distance_to_start_m = from_start_m;
  return s;
}
}  // namespace

TEST_CASE("every setup key is in one table and the key line is made from it") {
  CHECK(ui::setup_action_for_key('c') == SetupAction::kCapture);
  CHECK(ui::setup_action_for_key('r') == SetupAction::kReturn);
  CHECK(ui::setup_action_for_key('\r') == SetupAction::kStart);
  CHECK(ui::setup_action_for_key('q') == SetupAction::kQuit);
  CHECK_FALSE(ui::setup_action_for_key('x').has_value());
  const std::string line = ui::setup_key_line(200);
  for (const auto& b : ui::setup_key_table())
    if (*b.help) CHECK(line.find(b.help) != std::string::npos);
  CHECK(ui::setup_key_line(20).size() <= 20);
}

TEST_CASE("autonomy starts only on a captured goal with the tool back at the start") {
  loop::SetupSnapshot none;
  none.phase = SetupPhase::kSurgeon;
  auto r = ui::setup_reaction(SetupAction::kStart, none, 0.002);
  CHECK_FALSE(r.run);
  CHECK(r.refusal.find("no goal captured") != std::string::npos);
  r = ui::setup_reaction(SetupAction::kStart, surgeon_with_goal(0.010), 0.002);
  CHECK_FALSE(r.run);
  CHECK(r.refusal.find("10.0 mm from the start") != std::string::npos);
  // Brought back by the surgeon or by the console: either way it may start.
  CHECK(ui::setup_reaction(SetupAction::kStart, surgeon_with_goal(0.001), 0.002).run);
  loop::SetupSnapshot returning = surgeon_with_goal(0.0);
  returning.phase = SetupPhase::kReturning;
  CHECK_FALSE(ui::setup_reaction(SetupAction::kStart, returning, 0.002).run);
  CHECK_FALSE(ui::setup_reaction(SetupAction::kCapture, returning, 0.002).run);
}

TEST_CASE("a return needs a capture first, and a view the pre-processing rejects is not captured") {
  loop::SetupSnapshot s;
  s.phase = SetupPhase::kSurgeon;
  CHECK_FALSE(ui::setup_reaction(SetupAction::kReturn, s, 0.002).run);
  CHECK(ui::setup_reaction(SetupAction::kReturn, surgeon_with_goal(0.02), 0.002).run);
  s.view_problem = "only 12 points after cropping";
  const auto r = ui::setup_reaction(SetupAction::kCapture, s, 0.002);
  CHECK_FALSE(r.run);
  CHECK(r.refusal.find("only 12 points") != std::string::npos);
  CHECK_FALSE(ui::setup_reaction(SetupAction::kTeleop, s, 0.002).run);  // already the surgeon's
}

// The hand-over state machine without ROS: what it publishes, when it is done, and the
// holds its timeouts enter.
#include "tissueguard/core/handover.h"

#include <doctest/doctest.h>

using namespace tissueguard::hw;

namespace {
HandoverSettings settings(bool unselect = false) {
  HandoverSettings s;
  s.release_by_unselect = unselect;
  s.timeout_s = 2.0;
  s.pair = "MTMR_PSM1";
  s.enabled_topic = "/console/teleop/enabled";
  s.enable_topic = "/console/teleop/enable";
  return s;
}
}  // namespace

TEST_CASE(
    "handing over holds the arm, selects the pair and enables teleop once, then waits for "
    "enabled") {
  HandoverMachine m(settings());
  HandoverActions a;
  CHECK_FALSE(m.poll(true, {false, false}, 0.0, a));
  CHECK(a.hold);
  CHECK(a.select);
  CHECK(a.enable_teleop);
  CHECK(m.phase() == Handover::kHanding);
  HandoverActions again;
  CHECK_FALSE(m.poll(true, {false, false}, 0.5, again));
  CHECK_FALSE(again.hold);  // a wait publishes nothing more
  CHECK_FALSE(again.enable_teleop);
  CHECK(m.poll(true, {true, false}, 0.6, again));
  CHECK(m.phase() == Handover::kTeleop);
}

TEST_CASE(
    "releasing waits until the pair stops following and teleop is off, or unselects instead") {
  HandoverMachine m(settings());
  m.assume_teleop();
  HandoverActions a;
  CHECK_FALSE(m.poll(false, {true, true}, 0.0, a));
  CHECK(a.disable_teleop);
  CHECK_FALSE(a.hold);  // never a hold into the surgeon's teleoperation
  CHECK_FALSE(m.poll(false, {false, true}, 0.5, a));  // still following
  CHECK(m.poll(false, {false, false}, 0.6, a));
  CHECK(m.phase() == Handover::kAutonomous);

  HandoverMachine u(settings(true));
  u.assume_teleop();
  HandoverActions b;
  CHECK_FALSE(u.poll(false, {true, true}, 0.0, b));
  CHECK(b.unselect);
  CHECK_FALSE(b.disable_teleop);
  CHECK(u.poll(false, {true, false}, 0.1, b));  // unselected: teleop may stay enabled
}

TEST_CASE("a wait past the timeout holds with the reason, refuses that direction until cleared") {
  HandoverMachine m(settings());
  HandoverActions a;
  m.poll(true, {false, false}, 0.0, a);
  CHECK_FALSE(m.poll(true, {false, false}, 2.5, a));
  CHECK(m.phase() == Handover::kHold);
  CHECK(m.hold_reason() ==
        "console did not confirm /console/teleop/enabled true within 2.0 s of selecting MTMR_PSM1");
  HandoverActions none;
  CHECK_FALSE(m.poll(true, {true, false}, 3.0, none));  // refused until the operator resolves it
  CHECK_FALSE(none.hold);
  m.clear_hold({false, false});
  CHECK(m.phase() == Handover::kAutonomous);
  CHECK(m.hold_reason().empty());

  HandoverMachine r(settings());
  r.assume_teleop();
  r.poll(false, {true, true}, 0.0, a);
  r.poll(false, {false, true}, 2.1, a);
  CHECK(r.hold_reason() ==
        "teleop MTMR_PSM1 still following 2.0 s after /console/teleop/enable false");
  r.clear_hold({true, true});
  CHECK(r.phase() == Handover::kTeleop);
}

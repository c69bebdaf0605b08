#include <doctest/doctest.h>

#include <random>

#include "tissueguard/core/supervisor.h"

using namespace tissueguard;
using S = SupervisorState;
using E = SupervisorEvent;

TEST_CASE("the transition table holds for every state and event") {
  struct Row {
    S from;
    E event;
    S to;
  };
  // Expected next state for each (state, event); derived from docs/supervision.md.
  const Row table[] = {
      {S::kAutonomous, E::kRequest, S::kRequested},   {S::kAutonomous, E::kAcknowledge, S::kAutonomous},
      {S::kAutonomous, E::kHandBack, S::kAutonomous}, {S::kAutonomous, E::kResume, S::kAutonomous},
      {S::kAutonomous, E::kEstop, S::kHold},          {S::kAutonomous, E::kFault, S::kHold},
      {S::kAutonomous, E::kConverged, S::kDone},      {S::kAutonomous, E::kStepLimit, S::kDone},
      {S::kAutonomous, E::kFinished, S::kAutonomous},
      {S::kRequested, E::kRequest, S::kRequested},    {S::kRequested, E::kAcknowledge, S::kTeleop},
      {S::kRequested, E::kHandBack, S::kRequested},   {S::kRequested, E::kResume, S::kRequested},
      {S::kRequested, E::kEstop, S::kHold},           {S::kRequested, E::kFault, S::kHold},
      {S::kRequested, E::kConverged, S::kRequested},  {S::kRequested, E::kStepLimit, S::kRequested},
      {S::kRequested, E::kFinished, S::kRequested},
      {S::kTeleop, E::kRequest, S::kTeleop},          {S::kTeleop, E::kAcknowledge, S::kTeleop},
      {S::kTeleop, E::kHandBack, S::kAutonomous},     {S::kTeleop, E::kResume, S::kTeleop},
      {S::kTeleop, E::kEstop, S::kHold},              {S::kTeleop, E::kFault, S::kHold},
      {S::kTeleop, E::kConverged, S::kTeleop},        {S::kTeleop, E::kStepLimit, S::kTeleop},
      {S::kTeleop, E::kFinished, S::kDone},
      {S::kHold, E::kRequest, S::kHold},              {S::kHold, E::kAcknowledge, S::kTeleop},
      {S::kHold, E::kHandBack, S::kHold},             {S::kHold, E::kResume, S::kAutonomous},
      {S::kHold, E::kEstop, S::kHold},                {S::kHold, E::kFault, S::kHold},
      {S::kHold, E::kConverged, S::kHold},            {S::kHold, E::kStepLimit, S::kHold},
      {S::kHold, E::kFinished, S::kHold},
  };
  for (const auto& row : table) {
    Supervisor s(row.from);
    const bool changed = s.handle(row.event, 1.0, 3, "test");
    CAPTURE(to_string(row.from));
    CAPTURE(to_string(row.event));
    CHECK(s.state() == row.to);
    CHECK(changed == (row.from != row.to));
  }
  for (int e = 0; e <= static_cast<int>(E::kFinished); ++e) {
    Supervisor done(S::kDone);
    CHECK_FALSE(done.handle(static_cast<E>(e), 0, 0, "x"));
    CHECK(done.state() == S::kDone);
  }
}

TEST_CASE("every transition is logged with time, step and reason") {
  Supervisor s;
  s.handle(E::kRequest, 2.5, 1, "u_p(1) above threshold");
  s.handle(E::kAcknowledge, 4.0, 1, "surgeon pressed a");
  REQUIRE(s.transitions().size() == 2);
  CHECK(s.transitions()[0].time_s == doctest::Approx(2.5));
  CHECK(s.transitions()[0].step == 1);
  CHECK(s.transitions()[0].reason == "u_p(1) above threshold");
  CHECK(s.transitions()[1].from == S::kRequested);
  CHECK(s.transitions()[1].to == S::kTeleop);
  CHECK(s.entered_at_s() == doctest::Approx(4.0));
}

TEST_CASE("a hand-back re-arms the meta-policy and blocks commands until re-armed") {
  Supervisor s(S::kTeleop);
  s.handle(E::kHandBack, 1.0, 5, "surgeon");
  CHECK(s.needs_rearm());
  CHECK_FALSE(s.may_command_autonomously(1.1, 1.05, 1.05, 0.5));
  s.rearmed();
  CHECK(s.may_command_autonomously(1.1, 1.05, 1.05, 0.5));
}

TEST_CASE("no autonomous command without a fresh frame and a decision on that frame") {
  Supervisor s;
  CHECK(s.may_command_autonomously(10.0, 9.8, 9.8, 0.5));
  CHECK_FALSE(s.may_command_autonomously(10.0, 9.4, 9.4, 0.5));  // stale
  CHECK_FALSE(s.may_command_autonomously(10.0, 9.8, 9.7, 0.5));  // decision on an older frame
  CHECK_FALSE(s.may_command_autonomously(10.0, 0.0, 0.0, 0.5));  // zero stamp = invalid
  CHECK_FALSE(s.may_command_autonomously(10.0, 10.5, 10.5, 0.5)); // frame from the future
  s.handle(E::kRequest, 10.0, 1, "x");
  CHECK_FALSE(s.may_command_autonomously(10.0, 9.9, 9.9, 0.5));
  CHECK(s.arm_must_hold());
}

TEST_CASE("random event sequences never break the invariants") {
  // Thousands of random sequences: TELEOP is only ever entered by an acknowledgement,
  // AUTONOMOUS only re-entered by hand-back or resume, REQUESTED/HOLD always hold the arm,
  // DONE is terminal, and no command is allowed outside AUTONOMOUS.
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(E::kFinished));
  for (int seq = 0; seq < 5000; ++seq) {
    Supervisor s;
    s.rearmed();
    for (int i = 0; i < 40; ++i) {
      const S before = s.state();
      const E e = static_cast<E>(pick(rng));
      const bool changed = s.handle(e, i, i, "random");
      const S after = s.state();
      if (changed && after == S::kTeleop) REQUIRE(e == E::kAcknowledge);
      if (changed && after == S::kAutonomous) REQUIRE((e == E::kHandBack || e == E::kResume));
      if (after == S::kRequested || after == S::kHold) REQUIRE(s.arm_must_hold());
      if (before == S::kDone) REQUIRE(after == S::kDone);
      if (after != S::kAutonomous) REQUIRE_FALSE(s.may_command_autonomously(1, 1, 1, 1));
      if (s.needs_rearm()) REQUIRE_FALSE(s.may_command_autonomously(1, 1, 1, 1));
      s.rearmed();
    }
  }
}

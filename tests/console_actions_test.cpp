// The console's supervision keys without a terminal: the supervisor's rules decide what is
// sent, and a key that does not apply says why.
#include "tissueguard/ui/console_actions.h"

#include <doctest/doctest.h>

using namespace tissueguard;
using ui::Action;
using ui::SessionCommand;

namespace {
loop::SessionSnapshot in(SupervisorState st, bool simulated = true) {
  loop::SessionSnapshot s;
  s.state = st;
  s.simulated_backend = simulated;
  return s;
}
}  // namespace

TEST_CASE("take over is sent in REQUESTED and HOLD only, as the supervisor would apply it") {
  CHECK(ui::supervision_reaction(Action::kAcknowledge, in(SupervisorState::kRequested))->command ==
        SessionCommand::kAcknowledge);
  CHECK(ui::supervision_reaction(Action::kAcknowledge, in(SupervisorState::kHold))->command ==
        SessionCommand::kAcknowledge);
  const auto r = ui::supervision_reaction(Action::kAcknowledge, in(SupervisorState::kAutonomous));
  CHECK(r->command == SessionCommand::kNone);
  CHECK(r->warning);
  CHECK(r->message == "nothing to acknowledge (no request pending)");
  for (auto st : {SupervisorState::kAutonomous, SupervisorState::kRequested,
                  SupervisorState::kTeleop, SupervisorState::kHold, SupervisorState::kDone})
    CHECK((ui::supervision_reaction(Action::kAcknowledge, in(st))->command ==
           SessionCommand::kAcknowledge) ==
          Supervisor::would_apply(st, SupervisorEvent::kAcknowledge));
}

TEST_CASE(
    "hand back, resume and the simulated surgeon apply in their states; e-stop is always sent") {
  CHECK(ui::supervision_reaction(Action::kHandBack, in(SupervisorState::kTeleop))->command ==
        SessionCommand::kHandBack);
  CHECK(ui::supervision_reaction(Action::kHandBack, in(SupervisorState::kHold))->command ==
        SessionCommand::kNone);
  CHECK(ui::supervision_reaction(Action::kResume, in(SupervisorState::kHold))->command ==
        SessionCommand::kResume);
  CHECK(ui::supervision_reaction(Action::kResume, in(SupervisorState::kTeleop))->command ==
        SessionCommand::kNone);
  CHECK(ui::supervision_reaction(Action::kDelegate, in(SupervisorState::kTeleop))->command ==
        SessionCommand::kDelegate);
  CHECK(ui::supervision_reaction(Action::kDelegate, in(SupervisorState::kTeleop, false))->command ==
        SessionCommand::kNone);  // the dVRK's surgeon is a person
  const auto done = ui::supervision_reaction(Action::kEstop, in(SupervisorState::kDone));
  CHECK(done->command == SessionCommand::kEstop);
  CHECK(done->message == "episode finished; nothing to stop");
  CHECK(ui::supervision_reaction(Action::kEstop, in(SupervisorState::kAutonomous))->message ==
        "E-STOP: arm held");
  CHECK_FALSE(
      ui::supervision_reaction(Action::kZoomIn, in(SupervisorState::kAutonomous)).has_value());
}

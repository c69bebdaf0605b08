#include "tissueguard/ui/console_actions.h"

#include "tissueguard/core/supervisor.h"

namespace tissueguard::ui {

std::optional<Reaction> supervision_reaction(Action a, const loop::SessionSnapshot& s) {
  using E = SupervisorEvent;
  auto applies = [&](E e) { return Supervisor::would_apply(s.state, e); };
  switch (a) {
    case Action::kAcknowledge:
      if (applies(E::kAcknowledge))
        return Reaction{SessionCommand::kAcknowledge, "take over: acknowledged", false};
      return Reaction{SessionCommand::kNone, "nothing to acknowledge (no request pending)", true};
    case Action::kHandBack:
      if (applies(E::kHandBack))
        return Reaction{SessionCommand::kHandBack, "handed back to autonomy", false};
      return Reaction{SessionCommand::kNone, "hand back works in TELEOP", true};
    case Action::kEstop:
      // Always passed on: the supervisor ignores it once the episode is over.
      return Reaction{SessionCommand::kEstop,
                      s.state == SupervisorState::kDone ? "episode finished; nothing to stop"
                                                        : "E-STOP: arm held",
                      false};
    case Action::kResume:
      if (applies(E::kResume)) return Reaction{SessionCommand::kResume, "resume autonomy", false};
      return Reaction{SessionCommand::kNone, "resume works in HOLD", true};
    case Action::kPause:
      return Reaction{SessionCommand::kTogglePause, s.paused ? "continue" : "paused", false};
    case Action::kDelegate:
      if (s.state == SupervisorState::kTeleop && s.simulated_backend)
        return Reaction{SessionCommand::kDelegate, "the simulated surgeon finishes the task",
                        false};
      return Reaction{SessionCommand::kNone,
                      "the simulated surgeon takes over in TELEOP on the simulated backend", true};
    default:
      return std::nullopt;
  }
}

}  // namespace tissueguard::ui

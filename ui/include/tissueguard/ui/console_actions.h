#pragma once
// What the console's supervision keys do, as a pure function of the action and the
// session's snapshot: the command to send (if any) and the message to show. The rules are
// the supervisor's own (Supervisor::would_apply); the screen only applies the reaction.
// Testable without a terminal.
#include <optional>
#include <string>

#include "tissueguard/loop/session.h"
#include "tissueguard/ui/keymap.h"

namespace tissueguard::ui {

enum class SessionCommand {
  kNone,
  kAcknowledge,
  kHandBack,
  kEstop,
  kResume,
  kTogglePause,
  kDelegate
};

struct Reaction {
  SessionCommand command{SessionCommand::kNone};
  std::string message;
  bool warning{false};
};

/// The reaction to a supervision action (acknowledge, hand back, e-stop, resume, pause,
/// delegate); nullopt for the screen's own keys (view, help, jog, quit, snapshot).
std::optional<Reaction> supervision_reaction(Action action, const loop::SessionSnapshot& snapshot);

}  // namespace tissueguard::ui

#pragma once
// The console's setup state on the dVRK (--capture-goal): a screen over GoalCapture
// before autonomy starts. Its keys are one table (setup_key_table) from which the key line
// and the dispatcher are made; what a key does is the pure setup_reaction(), testable
// without a terminal.
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/loop/goal_capture.h"

namespace tissueguard::ui {

enum class SetupAction { kCapture, kReturn, kTeleop, kStart, kQuit };

struct SetupKeyBinding {
  int key;
  const char* name;
  SetupAction action;
  const char* help;
};
const std::vector<SetupKeyBinding>& setup_key_table();
std::optional<SetupAction> setup_action_for_key(int key);
/// The key line: every binding, "name help", fitted to `width` columns.
std::string setup_key_line(int width);

/// What an action does in a situation: run it, or refuse it with the reason.
struct SetupReaction {
  bool run{false};
  std::string refusal;  ///< empty when run
};
/// kStart needs a captured goal and the tool back at the start (within `tolerance_m`),
/// whether the console returned it or the surgeon did.
SetupReaction setup_reaction(SetupAction action, const loop::SetupSnapshot& snapshot,
                             double tolerance_m);

struct SetupResult {
  bool start{false};      ///< start autonomy on `goal_file`
  std::string goal_file;  ///< the newest capture
  int signal{0};          ///< SIGINT/SIGTERM/SIGHUP that ended the screen, or 0
};

/// Runs the setup screen until the surgeon starts autonomy or quits. begin() must have
/// been called. @throw Error when stdin/stdout is not a terminal.
SetupResult run_setup_screen(loop::GoalCapture& capture, double tolerance_m,
                             const std::string& title);

}  // namespace tissueguard::ui

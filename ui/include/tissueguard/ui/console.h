#pragma once
// The operator console: an ncurses screen over a running session. One loop on the calling
// thread: read keys -> take a snapshot of the session -> draw; the 3D view is rendered and
// converted to cells on a worker thread (console_view.h), so neither the policy, the
// renderer nor the hardware can stall the screen. The terminal is restored on every exit
// path: normal return, exception, SIGINT/SIGTERM/SIGHUP, and fatal signals.
#include <optional>
#include <string>

#include "tissueguard/ui/console_image.h"
#include "tissueguard/ui/console_port.h"
#include "tissueguard/ui/console_settings.h"
#include "tissueguard/ui/keymap.h"

namespace tissueguard::ui {

struct ConsoleOptions {
  ConsoleSettings settings;
  std::optional<bool> unicode;         ///< default: from the locale's codeset
  std::optional<CellColours> colours;  ///< default: from the terminal (COLORS, COLOR_PAIRS)
  std::string title{"tissueguard"};
  PedalBindings pedals;  ///< dvrk: the foot pedals the help lists

  bool stop_session_on_exit{true};  ///< call port.stop() when the console ends
};

/// Runs until the surgeon quits or a termination signal arrives. Returns 0 after a quit,
/// 128 + signal after SIGINT/SIGTERM/SIGHUP. Throws tissueguard::Error when stdin/stdout is
/// not a terminal.
int run_console(ConsolePort& port, const ConsoleOptions& options);

}  // namespace tissueguard::ui

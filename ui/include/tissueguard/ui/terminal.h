#pragma once
// The terminal under an ncurses screen: set up in the constructor, restored on every way
// out (the destructor, an uncaught exception, a fatal signal). SIGINT, SIGTERM and SIGHUP
// do not kill the process while a screen runs: the screen's loop reads quit_signal() and
// ends cleanly. One Terminal at a time; not thread-safe.
#include <string>

namespace tissueguard::ui {

class Terminal {
 public:
  /// @throw Error when stdin/stdout is not a terminal or ncurses cannot start.
  Terminal();
  ~Terminal();
  Terminal(const Terminal&) = delete;
  Terminal& operator=(const Terminal&) = delete;
  /// The quit signal received since construction (SIGINT, SIGTERM, SIGHUP), or 0.
  static int quit_signal();
};

/// Writes `text` on screen line `y` from column 0, cut at the screen's width, the rest of the
/// line cleared; nothing below the screen. For the simple screens (setup, trial prompt).
void put_line(int y, const std::string& text, unsigned attrs = 0);

}  // namespace tissueguard::ui

#include "tissueguard/ui/terminal.h"

#include <ncurses.h>
#include <unistd.h>

#include <atomic>
#include <clocale>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "tissueguard/core/error.h"

namespace tissueguard::ui {

namespace {

std::atomic<bool> g_curses_active{false};
// While a screen runs, fd 2 goes to a temporary file: a library that writes to stderr
// (PCL's RANSAC warnings, for one) would scroll the screen and garble it. What was written
// is passed on to the real stderr when the screen ends.
int g_saved_stderr = -1;
std::FILE* g_stderr_capture = nullptr;

void release_stderr() {
  if (g_saved_stderr < 0) return;
  std::fflush(stderr);
  ::dup2(g_saved_stderr, STDERR_FILENO);
  ::close(g_saved_stderr);
  g_saved_stderr = -1;
}
volatile std::sig_atomic_t g_quit_signal = 0;
std::terminate_handler g_previous_terminate = nullptr;

// Best effort for a crashing process: leave the alternate screen, show the cursor, reset
// attributes, bring the tty back to cooked mode. endwin() does all of it; the raw sequence
// covers the case where endwin itself cannot run.
void emergency_restore() {
  if (!g_curses_active.exchange(false)) return;
  release_stderr();
  endwin();
  static const char reset[] = "\033[0m\033[?25h\033[?1049l\r\n";
  ssize_t ignored = ::write(STDOUT_FILENO, reset, sizeof reset - 1);
  (void)ignored;
}

void on_fatal_signal(int sig) {
  emergency_restore();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void on_quit_signal(int sig) { g_quit_signal = sig; }

void on_terminate() {
  emergency_restore();
  if (g_previous_terminate) g_previous_terminate();
  std::abort();
}

}  // namespace

Terminal::Terminal() {
  if (!::isatty(STDIN_FILENO) || !::isatty(STDOUT_FILENO))
    throw Error(
        "console: stdin and stdout must be a terminal (use `tissueguard headless` for scripts)");
  setlocale(LC_ALL, "");
  // ESC-prefixed keys are not used; keep the wait for them short.
  setenv("ESCDELAY", "25", 0);
  if (!initscr())
    throw Error("console: cannot initialise the terminal (TERM=" +
                std::string(getenv("TERM") ? getenv("TERM") : "") + ")");
  g_curses_active = true;
  g_quit_signal = 0;
  std::fflush(stderr);
  g_stderr_capture = std::tmpfile();
  if (g_stderr_capture) {
    g_saved_stderr = ::dup(STDERR_FILENO);
    if (g_saved_stderr >= 0) ::dup2(::fileno(g_stderr_capture), STDERR_FILENO);
  }
  g_previous_terminate = std::set_terminate(on_terminate);
  for (int s : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) std::signal(s, on_fatal_signal);
  for (int s : {SIGINT, SIGTERM, SIGHUP}) std::signal(s, on_quit_signal);
  cbreak();
  noecho();
  nonl();
  keypad(stdscr, TRUE);
  curs_set(0);
  if (has_colors()) {
    start_color();
    use_default_colors();
  }
}

Terminal::~Terminal() {
  for (int s : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGINT, SIGTERM, SIGHUP})
    std::signal(s, SIG_DFL);
  std::set_terminate(g_previous_terminate);
  if (g_curses_active.exchange(false)) endwin();
  release_stderr();
  if (g_stderr_capture) {
    // Pass on what libraries wrote meanwhile (the last 16 KiB of it).
    std::fflush(g_stderr_capture);
    const long size = static_cast<long>(::lseek(::fileno(g_stderr_capture), 0, SEEK_END));
    if (size > 0) {
      const long from = size > 16384 ? size - 16384 : 0;
      std::fseek(g_stderr_capture, from, SEEK_SET);
      char buf[4096];
      std::size_t n = 0;
      if (from > 0) std::fputs("[... earlier stderr output of the screen's run dropped]\n", stderr);
      while ((n = std::fread(buf, 1, sizeof buf, g_stderr_capture)) > 0)
        std::fwrite(buf, 1, n, stderr);
    }
    std::fclose(g_stderr_capture);
    g_stderr_capture = nullptr;
  }
}

int Terminal::quit_signal() { return static_cast<int>(g_quit_signal); }

void put_line(int y, const std::string& text, unsigned attrs) {
  if (y >= LINES) return;
  move(y, 0);
  clrtoeol();
  attron(static_cast<int>(attrs));
  addnstr(text.c_str(), COLS);
  attroff(static_cast<int>(attrs));
}

}  // namespace tissueguard::ui

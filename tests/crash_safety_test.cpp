// Crash safety. (1) `tissueguard headless` killed with SIGKILL in the middle of an episode
// leaves an episode record that is valid JSONL up to its last finished line, and every
// command on record was recorded before it was sent. (2) The console gives the terminal back
// (cooked mode, echo) after SIGINT and after a crash (SIGSEGV), as it does after SIGTERM
// (tested in console_tmux_test).
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <thread>

#include "binary_support.h"
#include "reliability_support.h"
#include "tissueguard/io/episode_record.h"

using namespace tg_rel;
using nlohmann::json;

namespace {

EnsembleCleanup cleanup_ensemble;

/// Counts newline-terminated lines of a file (what a reader sees as finished).
int finished_lines(const std::string& path) {
  const std::string t = read_file(path);
  return static_cast<int>(std::count(t.begin(), t.end(), '\n'));
}

/// Starts `tissueguard headless` as a child (no shell in between, so that the signal reaches
/// the binary itself).
pid_t spawn_headless(const std::string& script, const std::string& out, const std::string& config) {
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    setenv("TG_CONFIG", config.c_str(), 1);
    const std::string bin = binary();
    // Quiet child: its output would only interleave with the test's.
    std::freopen("/dev/null", "w", stdout);
    execl(bin.c_str(), bin.c_str(), "headless", "--script", script.c_str(), "--out", out.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

}  // namespace

TEST_CASE(
    "SIGKILL in the middle of an episode leaves a valid record up to the last finished line") {
  // Three kills after a different number of finished lines, so that the kill lands in
  // different places of the loop (policy, settle, the write itself).
  for (const int kill_after : {3, 5, 8}) {
    CAPTURE(kill_after);
    TempDir d("crash");
    const std::string config = write_config(d, random_ensemble_dir(), 200, "  termination_mm: 0\n");
    write_file(d / "long.yaml", "surgeon: none\nmax_ticks: 400\n");
    const std::string rec = d / "out/episode.jsonl";
    const pid_t pid = spawn_headless(d / "long.yaml", d / "out", config);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (std::chrono::steady_clock::now() < deadline &&
           (!fs::exists(rec) || finished_lines(rec) < kill_after))
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    REQUIRE(kill(pid, SIGKILL) == 0);
    int status = 0;
    REQUIRE(waitpid(pid, &status, 0) == pid);
    // Killed, not finished: the episode (200 steps) could not have ended by itself.
    REQUIRE(WIFSIGNALED(status));
    CHECK(WTERMSIG(status) == SIGKILL);

    // Every finished line parses on its own; a torn tail, if any, is what the reader drops.
    std::string torn;
    const auto lines = parse_jsonl(rec, &torn);
    CHECK(static_cast<int>(lines.size()) >= kill_after);
    const auto read_back = tissueguard::io::read_episode_record(rec);
    CHECK(read_back.size() == lines.size());
    REQUIRE(!lines.empty());
    CHECK(lines.front()["kind"] == "header");
    CHECK(lines.front()["format"] == "tissueguard-episode/1");
    // No summary: the episode never finished.
    for (const auto& l : lines) CHECK(l["kind"] != "summary");
    // Step lines are numbered 0, 1, 2, ... without gaps: nothing finished was lost.
    int expected_step = 0;
    for (const auto& l : lines)
      if (l["kind"] == "step") CHECK(l["step"].get<int>() == expected_step++);
    CHECK(expected_step >= 1);
  }
}

namespace {

std::string sh(const std::string& cmd) { return tg_test_support::run_shell(cmd).output; }

/// The scripted console (console_fake) in a private tmux server; after it ends the pane
/// prints its exit status and the tty's icanon/echo flags.
struct TmuxConsole {
  std::string socket;
  explicit TmuxConsole(const std::string& tag) {
    socket = "tg_rel_" + tag + "_" + std::to_string(getpid());
    const std::string inner =
        std::string("env LANG=C.UTF-8 TERM=tmux-256color ") + TG_CONSOLE_FAKE +
        " 1000; echo EXIT=$?; echo TTY=$(stty -a | tr ' ;' '\\n\\n' | grep -x -e icanon "
        "-e -icanon -e echo -e -echo); sleep 20";
    std::string quoted = "'";
    for (char c : inner) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
    quoted += "'";
    sh("tmux -L " + socket + " -f /dev/null new-session -d -s t -x 80 -y 24 " + quoted + " 2>&1");
  }
  ~TmuxConsole() { sh("tmux -L " + socket + " kill-server 2>/dev/null"); }
  std::string screen() const {
    return sh("tmux -L " + socket + " capture-pane -p -t t 2>/dev/null");
  }
  bool wait_for(const std::string& text, double seconds) const {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      if (screen().find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  void signal_console(const std::string& sig) const {
    std::string pid = sh("tmux -L " + socket + " display -p -t t '#{pane_pid}'");
    pid = pid.substr(0, pid.find('\n'));
    sh("kill -" + sig + " $(pgrep -P " + pid + ")");
  }
};

}  // namespace

TEST_CASE("the console restores the terminal after SIGINT and after a crash") {
  if (sh("command -v tmux").empty()) {
    MESSAGE("skipped: tmux is not installed");
    return;
  }
  // 128 + signal number: SIGINT ends the console as a quit (its handler, then exit 130);
  // SIGSEGV is re-raised after the restore, so the shell sees 139.
  for (const auto& [sig, exit_text] : {std::pair<std::string, std::string>{"INT", "EXIT=130"},
                                       std::pair<std::string, std::string>{"SEGV", "EXIT=139"}}) {
    CAPTURE(sig);
    TmuxConsole t(sig);
    REQUIRE(t.wait_for("arm moving", 10));
    t.signal_console(sig);
    REQUIRE_MESSAGE(t.wait_for(exit_text, 10), t.screen());
    CHECK_MESSAGE(t.wait_for("TTY=icanon echo", 10), t.screen());
  }
}

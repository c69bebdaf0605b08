// The console on a real terminal: run it in a private tmux server, send keys, read the
// screen back. Over the scripted FakeSession (the screen's own behaviour) and over the
// real `tissueguard console` on the simulated backend.
#include <doctest/doctest.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#ifdef TG_CONSOLE_HAVE_POLICY
#include "random_ensemble_config.h"
#ifdef TG_CONSOLE_HAVE_RUN
#include "binary_support.h"
#include "tissueguard/run/evaluation.h"
#endif
#endif

namespace fs = std::filesystem;

namespace {

std::string sh(const std::string& cmd) { return tg_test_support::run_shell(cmd).output; }

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// One tmux server per test (its own socket), so parallel tests and people do not meet.
class Tmux {
 public:
  Tmux(const std::string& command, int cols, int rows, const std::string& env = "") {
    static int counter = 0;
    socket_ = "tg_console_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
    // The pane outlives the program by a few seconds so its last words can be read.
    const std::string inner = "env " + env + " " + command +
                              "; echo EXIT=$?; echo TTY=$(stty -a | tr ' ;' '\\n\\n' | grep -x -e "
                              "icanon -e -icanon -e echo -e -echo); sleep 20";
    sh("tmux -L " + socket_ + " -f /dev/null new-session -d -s t -x " + std::to_string(cols) +
       " -y " + std::to_string(rows) + " " + quote(inner) + " 2>&1");
  }
  ~Tmux() { sh("tmux -L " + socket_ + " kill-server 2>/dev/null"); }
  std::string screen() const {
    return sh("tmux -L " + socket_ + " capture-pane -p -t t 2>/dev/null");
  }
  /// The screen with its colours as SGR escape sequences.
  std::string screen_with_colours() const {
    return sh("tmux -L " + socket_ + " capture-pane -p -e -t t 2>/dev/null");
  }
  void keys(const std::string& k) const { sh("tmux -L " + socket_ + " send-keys -t t " + k); }
  void resize(int cols, int rows) const {
    sh("tmux -L " + socket_ + " resize-window -t t -x " + std::to_string(cols) + " -y " +
       std::to_string(rows));
  }
  std::string pane_pid() const {
    return sh("tmux -L " + socket_ + " display -p -t t '#{pane_pid}'");
  }
  /// Quits with q (answering y when the arm is moving); true once the program has exited 0.
  bool quit() const {
    keys("q");
    if (wait_for("Quit and hold the arm?", 2)) keys("y");
    return wait_for("EXIT=0", 10);
  }
  /// Waits until the screen contains `text`; returns false after `timeout_s`.
  bool wait_for(const std::string& text, double timeout_s) const {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      if (screen().find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }

 private:
  std::string socket_;
};

fs::path fresh_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

int count_files(const fs::path& dir, const std::string& suffix) {
  int n = 0;
  if (!fs::exists(dir)) return 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() >= suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0 &&
        fs::file_size(e.path()) > 0)
      ++n;
  }
  return n;
}

bool ascii_only(const std::string& s) {
  for (unsigned char c : s)
    if (c > 0x7e) return false;
  return true;
}

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (std::size_t nl; (nl = s.find('\n', start)) != std::string::npos; start = nl + 1)
    out.push_back(s.substr(start, nl - start));
  if (start < s.size()) out.push_back(s.substr(start));
  return out;
}

// UTF-8 to code points (one per terminal cell for what the console draws).
std::u32string cells_of(const std::string& s) {
  std::u32string out;
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const int n = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : 4;
    char32_t cp = n == 1 ? c : c & (0x7f >> n);
    for (int k = 1; k < n && i + k < s.size(); ++k) cp = (cp << 6) | (s[i + k] & 0x3f);
    out.push_back(cp);
    i += static_cast<std::size_t>(n);
  }
  return out;
}

// The colours of the cells of a `capture-pane -e` screen: for each row, each cell's palette
// index of foreground and background (-1 for the default), read from the SGR sequences.
struct CellColour {
  int fg{-1}, bg{-1};
  char32_t ch{U' '};
};
std::vector<std::vector<CellColour>> colour_cells(const std::string& escaped) {
  std::vector<std::vector<CellColour>> rows;
  for (const std::string& line : lines_of(escaped)) {
    std::vector<CellColour> row;
    CellColour cur;
    const std::u32string cps = cells_of(line);
    for (std::size_t i = 0; i < cps.size(); ++i) {
      if (cps[i] == U'\x1b' && i + 1 < cps.size() && cps[i + 1] == U'[') {
        std::size_t j = i + 2;
        std::vector<int> ps{0};
        for (; j < cps.size() && cps[j] != U'm'; ++j) {
          if (cps[j] == U';')
            ps.push_back(0);
          else
            ps.back() = ps.back() * 10 + static_cast<int>(cps[j] - U'0');
        }
        for (std::size_t k = 0; k < ps.size(); ++k) {
          const int p = ps[k];
          if (p == 0)
            cur.fg = cur.bg = -1;
          else if (p >= 30 && p <= 37)
            cur.fg = p - 30;
          else if (p >= 40 && p <= 47)
            cur.bg = p - 40;
          else if (p >= 90 && p <= 97)
            cur.fg = p - 90 + 8;
          else if (p >= 100 && p <= 107)
            cur.bg = p - 100 + 8;
          else if (p == 39)
            cur.fg = -1;
          else if (p == 49)
            cur.bg = -1;
          else if ((p == 38 || p == 48) && k + 2 < ps.size() && ps[k + 1] == 5) {
            (p == 38 ? cur.fg : cur.bg) = ps[k + 2];
            k += 2;
          }
        }
        i = j;
        continue;
      }
      cur.ch = cps[i];
      row.push_back(cur);
    }
    rows.push_back(row);
  }
  return rows;
}

// How many cells of the 80x24 view area (columns 0-39, rows 2-17) show each colour: a
// background colour, or the foreground of a drawn block symbol.
std::map<int, int> view_colours(const std::string& escaped) {
  std::map<int, int> n;
  const auto rows = colour_cells(escaped);
  for (std::size_t r = 2; r < 18 && r < rows.size(); ++r)
    for (std::size_t c = 0; c < 40 && c < rows[r].size(); ++c) {
      const CellColour& cell = rows[r][c];
      if (cell.bg >= 0) ++n[cell.bg];
      if (cell.ch != U' ' && cell.fg >= 0) ++n[cell.fg];
    }
  return n;
}

}  // namespace

TEST_CASE(
    "the console shows the request, takes over on SPACE, writes a snapshot and exits cleanly") {
  const fs::path snaps = fresh_dir("tg_console_snap");
  Tmux t(TG_CONSOLE_FAKE " 3", 100, 30,
         "LANG=C.UTF-8 TERM=tmux-256color TG_SNAPSHOT_DIR=" + snaps.string());
  REQUIRE(t.wait_for("AUTONOMOUS", 10));
  // The scripted session asks for the surgeon at step 3 (about 1 s in).
  REQUIRE(t.wait_for("INTERVENTION REQUESTED", 10));
  CHECK(t.screen().find("SPACE take over") != std::string::npos);
  // The request stays until answered.
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  CHECK(t.screen().find("INTERVENTION REQUESTED") != std::string::npos);
  t.keys("Space");
  REQUIRE(t.wait_for("TELEOP for", 5));
  CHECK(t.screen().find("INTERVENTION REQUESTED") == std::string::npos);
  CHECK(t.screen().find("keyboard jog") != std::string::npos);
  t.keys("x");
  t.keys("z");
  REQUIRE(t.wait_for("jog 0.000000 0.000000 2.000000 mm", 5));
  t.keys("s");
  REQUIRE(t.wait_for("snapshot written", 15));
  CHECK(count_files(snaps, "-view.png") == 1);
  CHECK(count_files(snaps, "-plots.png") == 1);
  CHECK(count_files(snaps, "-state.json") == 1);
  t.keys("'?'");
  REQUIRE(t.wait_for("keys (? closes", 5));
  t.keys("'?'");
  t.keys("q");
  REQUIRE(t.wait_for("EXIT=0", 10));
  t.wait_for("TTY=", 5);
  const std::string end = t.screen();
  CHECK(end.find("console exited: 0, jogs 2, stopped 1") != std::string::npos);
  // The terminal is back in cooked mode with echo.
  CHECK(end.find("TTY=icanon echo") != std::string::npos);
}

TEST_CASE("quitting while the arm moves asks for y first") {
  Tmux t(TG_CONSOLE_FAKE " 1000", 80, 24, "LANG=C.UTF-8 TERM=tmux-256color");
  REQUIRE(t.wait_for("arm moving", 10));
  t.keys("q");
  REQUIRE(t.wait_for("Quit and hold the arm?", 5));
  t.keys("n");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  CHECK(t.screen().find("EXIT=") == std::string::npos);
  t.keys("q");
  REQUIRE(t.wait_for("Quit and hold the arm?", 5));
  t.keys("y");
  REQUIRE(t.wait_for("EXIT=0", 10));
  t.wait_for("TTY=", 5);
}

TEST_CASE("in 80x24 with 8 colours and a non-UTF-8 locale the screen is plain ASCII") {
  Tmux t(TG_CONSOLE_FAKE " 3", 80, 24, "LANG=C LC_ALL=C TERM=screen");
  REQUIRE(t.wait_for("INTERVENTION REQUESTED", 10));
  const std::string s = t.screen();
  CHECK(ascii_only(s));
  CHECK(s.find("u_p +0.200") != std::string::npos);
  t.keys("Space");
  REQUIRE(t.wait_for("TELEOP for", 5));
  t.keys("q");
  REQUIRE(t.wait_for("EXIT=0", 10));
  t.wait_for("TTY=", 5);
}

TEST_CASE("at 80 columns the header leads with the state, step, session time and frame age") {
  Tmux t(TG_CONSOLE_FAKE " 1000", 80, 24, "LANG=C.UTF-8 TERM=tmux-256color");
  REQUIRE(t.wait_for("arm moving", 10));
  const std::string header = lines_of(t.screen()).at(0);
  INFO(header);
  CHECK(header.rfind(" AUTONOMOUS  step ", 0) == 0);
  const auto time = header.find("  sim t "), age = header.find("  frame age ");
  CHECK(time != std::string::npos);
  CHECK(age != std::string::npos);
  CHECK(time < age);
  CHECK(cells_of(header).size() <= 80);
  // Wider, the descriptions follow the numbers, and the scenario is named once.
  t.resize(160, 24);
  REQUIRE(t.wait_for("scenario fake", 5));
  const std::string wide = lines_of(t.screen()).at(0);
  INFO(wide);
  CHECK(wide.find("tissueguard: sim, scenario fake") > wide.find("frame age"));
  CHECK(wide.find("fake") == wide.rfind("fake"));
  REQUIRE(t.quit());
}

TEST_CASE("at 80x24 the help covers what is under it and scrolls to its last line") {
  Tmux t(TG_CONSOLE_FAKE " 1000", 80, 24, "LANG=C.UTF-8 TERM=tmux-256color");
  REQUIRE(t.wait_for("arm moving", 10));
  t.keys("'?'");
  REQUIRE(t.wait_for("keys (? closes", 5));
  // The list is longer than the screen: a mark says there is more.
  REQUIRE(t.wait_for("DOWN: more below", 5));
  const auto rows = lines_of(t.screen());
  int top = -1, bottom = -1;
  for (int r = 0; r < static_cast<int>(rows.size()); ++r) {
    if (rows[static_cast<std::size_t>(r)].find("keys (? closes") != std::string::npos) top = r;
    if (rows[static_cast<std::size_t>(r)].find("more below") != std::string::npos) bottom = r;
  }
  REQUIRE(top >= 0);
  REQUIRE(bottom > top);
  // Inside the box (from two columns left of its title to the right edge of its longest
  // line) nothing of the screen below shows: no view blocks, no plot dots, no separator.
  const std::u32string title = cells_of(rows[static_cast<std::size_t>(top)]);
  const std::size_t x0 = title.find(U"keys (? closes") - 2;
  for (int r = top; r <= bottom; ++r) {
    const std::u32string row = cells_of(rows[static_cast<std::size_t>(r)]);
    CAPTURE(rows[static_cast<std::size_t>(r)]);
    for (std::size_t c = x0; c < std::min<std::size_t>(row.size(), x0 + 60); ++c)
      CHECK((row[c] >= 0x20 && row[c] < 0x7f));
  }
  // DOWN scrolls until the last line of the help, the answers to a question, shows.
  bool last_shown = false;
  for (int i = 0; i < 8 && !last_shown; ++i) {
    t.keys("Down");
    last_shown = t.wait_for("no (answer a question)", 1);
  }
  CHECK(last_shown);
  CHECK(t.screen().find("UP: more above") != std::string::npos);
  t.keys("'?'");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  CHECK(t.screen().find("keys (? closes") == std::string::npos);
  REQUIRE(t.quit());
}

TEST_CASE("e in DONE says the episode is over instead of claiming an e-stop") {
  // Without a request the scripted session converges after 13 steps (about 3.5 s).
  Tmux t(TG_CONSOLE_FAKE " 1000", 80, 24, "LANG=C.UTF-8 TERM=tmux-256color");
  REQUIRE(t.wait_for("DONE for", 15));
  t.keys("e");
  REQUIRE(t.wait_for("episode finished; nothing to stop", 5));
  CHECK(t.screen().find("E-STOP") == std::string::npos);
  CHECK(t.screen().find("DONE for") != std::string::npos);
  t.keys("q");
  REQUIRE(t.wait_for("EXIT=0", 10));
}

TEST_CASE("at 80x24 the view shows the current and goal clouds in 256 and in 8 colours") {
  struct Mode {
    const char* env;
    bool eight;
  };
  for (const Mode m : {Mode{"LANG=C.UTF-8 TERM=tmux-256color", false},
                       Mode{"LANG=C LC_ALL=C TERM=screen", true}}) {
    const std::string env = m.env;
    CAPTURE(env);
    // No request: the slab rises towards the goal, step by step (0.25 s each, from 0.5 s).
    Tmux t(TG_CONSOLE_FAKE " 1000", 80, 24, env);
    REQUIRE(t.wait_for("step 4 ", 10));
    const auto colours = view_colours(t.screen_with_colours());
    int coloured = 0;
    for (const auto& [index, count] : colours) coloured += count;
    CAPTURE(coloured);
    CHECK(coloured >= 100);  // a picture, not an empty pane
    if (m.eight) {
      // 8 colours: the grey current cloud is white (7), the goal red (1).
      CHECK(colours.count(7) == 1);
      CHECK(colours.count(1) == 1);
      if (colours.count(7)) CHECK(colours.at(7) >= 20);
      if (colours.count(1)) CHECK(colours.at(1) >= 20);
    } else {
      CHECK(colours.size() >= 3);  // background, current, goal at least
    }
    REQUIRE(t.quit());
  }
}

TEST_CASE("the console redraws on resize") {
  Tmux t(TG_CONSOLE_FAKE " 1000", 80, 24, "LANG=C.UTF-8 TERM=tmux-256color");
  REQUIRE(t.wait_for("arm moving", 10));
  // The event-log rule spans the screen: about 80 columns now, about 120 after the resize.
  auto rule_width = [&] {
    const std::string s = t.screen();
    const auto at = s.find(" events ");
    if (at == std::string::npos) return 0;
    const auto begin = s.rfind('\n', at) + 1, end = s.find('\n', at);
    int n = 0;  // code points: count bytes that do not continue a UTF-8 sequence
    for (auto i = begin; i < end; ++i) n += (static_cast<unsigned char>(s[i]) & 0xC0) != 0x80;
    return n;
  };
  CHECK(rule_width() >= 78);
  CHECK(rule_width() <= 80);
  t.resize(120, 40);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (rule_width() < 118 && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  CHECK(rule_width() >= 118);
  t.keys("e");  // e-stop: HOLD
  REQUIRE(t.wait_for("HOLD for", 5));
  t.keys("q");
  REQUIRE(t.wait_for("EXIT=0", 10));
  t.wait_for("TTY=", 5);
}

TEST_CASE("SIGTERM ends the console and restores the terminal") {
  Tmux t(TG_CONSOLE_FAKE " 1000", 80, 24, "LANG=C.UTF-8 TERM=tmux-256color");
  REQUIRE(t.wait_for("arm moving", 10));
  const std::string pid = t.pane_pid();
  // The pane's shell runs `env ... console_fake`; signal its child.
  sh("kill -TERM $(pgrep -P " + pid.substr(0, pid.find('\n')) + ")");
  REQUIRE(t.wait_for("EXIT=143", 10));
  t.wait_for("TTY=", 5);
  const std::string end = t.screen();
  CHECK(end.find("console exited: 143") != std::string::npos);
  CHECK(end.find("TTY=icanon echo") != std::string::npos);
}

TEST_CASE("a fatal signal still restores the terminal") {
  Tmux t(TG_CONSOLE_FAKE " 1000 crash", 80, 24, "LANG=C.UTF-8 TERM=tmux-256color");
  REQUIRE(t.wait_for("arm moving", 10));
  // 128 + SIGSEGV (11): the handler restores the tty, then dies of the signal as before.
  REQUIRE(t.wait_for("EXIT=139", 10));
  t.wait_for("TTY=", 5);
  CHECK(t.screen().find("TTY=icanon echo") != std::string::npos);
}

#ifdef TG_CONSOLE_HAVE_POLICY
// A random 3-member lite ensemble and a config that uses it: the loop's mechanics, not the
// policy's skill, are under test; the thresholds are forced so that t = 1 requests, and
// termination is off so that barely-moving random members do not "converge" at t = 0.
std::string random_ensemble_config(const fs::path& root) {
  return tg_test_support::random_ensemble_config(root, 3, 7,
                                                 {{"termination_mm: 1.0", "termination_mm: 0.0"}});
}

TEST_CASE("tissueguard console runs on the simulated backend and hands over on the keys") {
  if (!fs::exists(TG_TISSUEGUARD_BIN)) {
    MESSAGE("skipped: " TG_TISSUEGUARD_BIN " is not built");
    return;
  }
  const fs::path root = fresh_dir("tg_console_real");
  const std::string cfg = random_ensemble_config(root);
  const fs::path snaps = root / "snaps";
  Tmux t(std::string(TG_TISSUEGUARD_BIN) + " console --config " + cfg +
             " --backend sim --position-threshold -1e6 --rotation-threshold -10 --mode either" +
             " --snapshot-dir " + snaps.string() + " --record " + (root / "run").string(),
         100, 30, "LANG=C.UTF-8 TERM=tmux-256color");
  // The forced thresholds request at t = 1; a backend fault (e.g. a camera too slow on a
  // loaded machine) holds the arm instead. Both are answered with SPACE.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  std::string screen;
  bool requested = false, held = false;
  while (std::chrono::steady_clock::now() < end && !requested && !held) {
    screen = t.screen();
    requested = screen.find("INTERVENTION REQUESTED") != std::string::npos;
    held = screen.find("HOLD for") != std::string::npos;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  if (!requested && !held) {
    MESSAGE("screen:\n" << screen);
    FAIL("neither an intervention request nor a HOLD on screen within 120 s");
  }
  if (held) MESSAGE("the session held the arm before a request:\n" << screen);
  // The header says the clock is the simulator's and names the scenario at most once.
  const std::string header = screen.substr(0, screen.find('\n'));
  CHECK(header.find("sim t ") != std::string::npos);
  const auto scenario = header.find("default.yaml");
  CHECK((scenario == std::string::npos || scenario == header.rfind("default.yaml")));
  t.keys("Space");
  REQUIRE(t.wait_for("TELEOP for", 20));
  t.keys("z");  // jog the simulated arm up by one step
  t.keys("s");
  REQUIRE(t.wait_for("snapshot written", 30));
  CHECK(count_files(snaps, "-view.png") == 1);
  CHECK(count_files(snaps, "-plots.png") == 1);
  CHECK(count_files(snaps, "-state.json") == 1);
  t.keys("b");  // hand back
  REQUIRE(t.wait_for("handed back to autonomy", 20));
  t.keys("q");
  if (t.wait_for("Quit and hold the arm?", 2)) t.keys("y");
  REQUIRE(t.wait_for("EXIT=0", 60));
  t.wait_for("TTY=", 5);
  CHECK(t.screen().find("TTY=icanon echo") != std::string::npos);
}
#endif

#if defined(TG_CONSOLE_HAVE_POLICY) && defined(TG_CONSOLE_HAVE_RUN)
TEST_CASE(
    "the console runs a trial list: the ready prompt, the episode, q, the verdict, the next trial, "
    "and a row per goal in the run directory, not repeated when started again") {
  if (!fs::exists(TG_TISSUEGUARD_BIN)) {
    MESSAGE("skipped: " TG_TISSUEGUARD_BIN " is not built");
    return;
  }
  const fs::path root = fresh_dir("tg_console_trials");
  // Short trials: the step limit ends each episode after two steps.
  const std::string cfg = tg_test_support::random_ensemble_config(
      root, 3, 7,
      {{"termination_mm: 1.0", "termination_mm: 0.0"}, {"max_steps: 20", "max_steps: 2"}});
  // Two goals captured on the simulated backend (the world of trial seed 1, as the console's).
  for (int k = 0; k < 2; ++k) {
    const fs::path script = root / ("capture" + std::to_string(k) + ".yaml");
    std::ofstream(script) << "config: " << cfg << "\nscenario: config/scenarios/default.yaml\n"
                          << "surgeon: none\nmax_ticks: 1\ncapture: {teleop_s: " << 2 + 4 * k
                          << ", return: move, directory: " << (root / "goals").string() << "}\n";
    REQUIRE(
        std::system((std::string(TG_TISSUEGUARD_BIN) + " headless --script " + script.string() +
                     " --out " + (root / ("c" + std::to_string(k))).string() + " >/dev/null 2>&1")
                        .c_str()) == 0);
  }
  const std::string cmd = std::string(TG_TISSUEGUARD_BIN) + " console --config " + cfg +
                          " --backend sim --goals " + (root / "goals").string() +
                          " --phase calibration --record " + (root / "run").string();
  {
    Tmux t(cmd, 100, 30, "LANG=C.UTF-8 TERM=tmux-256color");
    for (int k = 1; k <= 2; ++k) {
      REQUIRE(t.wait_for("trial " + std::to_string(k) + " of 2", 60));
      CHECK(t.screen().find("goal-00" + std::to_string(k) + ".pcd") != std::string::npos);
      t.keys("Enter");
      REQUIRE(t.wait_for("DONE for", 60));
      CHECK(t.screen().find("arm still") != std::string::npos);  // DONE holds the arm
      t.keys("q");
      REQUIRE(t.wait_for("Is the shape right?", 20));
      t.keys(k == 1 ? "y" : "n");
    }
    REQUIRE(t.wait_for("EXIT=0", 30));
  }
  const std::vector<tissueguard::run::TrialResult> rows =
      tissueguard::run::read_trials((root / "run").string());
  REQUIRE(rows.size() == 2);
  CHECK(rows[0].phase == "calibration");
  CHECK(rows[0].operator_success == true);
  CHECK(rows[1].operator_success == false);
  CHECK(rows[1].camera_success == rows[1].alone_success);
  CHECK(rows[0].alone_steps == 2);
  // Started again on the same run directory: both goals are done, nothing is asked or run.
  Tmux again(cmd, 100, 30, "LANG=C.UTF-8 TERM=tmux-256color");
  REQUIRE(again.wait_for("EXIT=0", 60));
  CHECK(again.screen().find("0 episodes this time, 2 goals done before") != std::string::npos);
  CHECK(tissueguard::run::read_trials((root / "run").string()).size() == 2);
}
#endif

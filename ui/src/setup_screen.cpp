#include "tissueguard/ui/setup_screen.h"

#include <ncurses.h>

#include <cstdio>

#include "tissueguard/core/error.h"
#include "tissueguard/ui/terminal.h"

namespace tissueguard::ui {

const std::vector<SetupKeyBinding>& setup_key_table() {
  static const std::vector<SetupKeyBinding> table = {
      {'c', "c", SetupAction::kCapture, "capture the view as the goal"},
      {'r', "r", SetupAction::kReturn, "return to the start pose (move_cp)"},
      {'t', "t", SetupAction::kTeleop, "give the arm to the surgeon"},
      {'\r', "Enter", SetupAction::kStart, "start autonomy on the newest goal"},
      {'\n', "Enter", SetupAction::kStart, ""},
      {KEY_ENTER, "Enter", SetupAction::kStart, ""},
      {'q', "q", SetupAction::kQuit, "quit"},
  };
  return table;
}

std::optional<SetupAction> setup_action_for_key(int key) {
  for (const auto& b : setup_key_table())
    if (b.key == key) return b.action;
  return std::nullopt;
}

std::string setup_key_line(int width) {
  std::string line;
  for (const auto& b : setup_key_table()) {
    if (!*b.help) continue;
    const std::string item = std::string(b.name) + " " + b.help;
    if (static_cast<int>(line.size() + item.size() + 2) > width) break;
    line += (line.empty() ? "" : "  ") + item;
  }
  return line;
}

SetupReaction setup_reaction(SetupAction a, const loop::SetupSnapshot& s, double tolerance_m) {
  auto refuse = [](std::string why) { return SetupReaction{false, std::move(why)}; };
  const bool moving =
      s.phase == loop::SetupPhase::kReleasing || s.phase == loop::SetupPhase::kReturning;
  switch (a) {
    case SetupAction::kCapture:
      if (!s.view_problem.empty()) return refuse("no capture: " + s.view_problem);
      if (moving) return refuse("no capture while the arm returns");
      return {true, ""};
    case SetupAction::kReturn:
      if (s.captured.empty()) return refuse("capture a goal first: the return undoes the shape");
      if (moving) return refuse("the return is under way");
      return {true, ""};
    case SetupAction::kTeleop:
      if (s.phase == loop::SetupPhase::kSurgeon) return refuse("the arm is already the surgeon's");
      return {true, ""};
    case SetupAction::kStart: {
      if (s.captured.empty()) return refuse("no goal captured yet (c)");
      if (moving) return refuse("the arm is still returning");
      if (s.distance_to_start_m > tolerance_m) {
        char buf[160];
        std::snprintf(
            buf, sizeof buf,
            "the tool is %.1f mm from the start pose: return it first (r, or by teleoperation)",
            s.distance_to_start_m * 1000.0);
        return refuse(buf);
      }
      return {true, ""};
    }
    case SetupAction::kQuit:
      return {true, ""};
  }
  return refuse("unknown action");
}

namespace {

std::string pose_text(const Pose& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "x %+7.1f  y %+7.1f  z %+7.1f mm", p.position_m.x() * 1000,
                p.position_m.y() * 1000, p.position_m.z() * 1000);
  return buf;
}

}  // namespace

SetupResult run_setup_screen(loop::GoalCapture& cap, double tolerance_m, const std::string& title) {
  Terminal term;
  timeout(100);
  SetupResult result;
  std::string local;  // a refusal, shown until the next key
  for (;;) {
    if (const int sig = Terminal::quit_signal()) {
      result.signal = sig;
      return result;
    }
    cap.poll(0.1);  // the screen's frame: a simulated world runs in real time here
    const loop::SetupSnapshot s = cap.snapshot();
    const int ch = getch();
    if (auto a = ch == ERR ? std::nullopt : setup_action_for_key(ch)) {
      local.clear();
      const SetupReaction r = setup_reaction(*a, s, tolerance_m);
      if (!r.run) {
        local = r.refusal;
      } else if (*a == SetupAction::kQuit) {
        return result;
      } else if (*a == SetupAction::kStart) {
        result.start = true;
        result.goal_file = s.captured.back();
        return result;
      } else {
        try {
          if (*a == SetupAction::kCapture)
            cap.capture();
          else if (*a == SetupAction::kReturn)
            cap.request_return();
          else if (*a == SetupAction::kTeleop)
            cap.give_to_surgeon();
        } catch (const Error& e) {
          local = e.what();
        }
      }
    }
    erase();
    put_line(0, title + "  SETUP: goal capture", A_BOLD | A_REVERSE);
    put_line(2,
         std::string("phase       ") + to_string(s.phase) +
             (s.teleop_following ? "  (console FOLLOWING)" : ""),
         A_BOLD);
    put_line(3, "start pose  " + pose_text(s.start));
    put_line(4, "tool now    " + pose_text(s.measured));
    char buf[160];
    std::snprintf(buf, sizeof buf, "from start  %.1f mm (back within %.1f mm)",
                  s.distance_to_start_m * 1000, tolerance_m * 1000);
    put_line(5, buf);
    if (s.frame_age_s < 0) {
      put_line(6, "view        no camera frame yet", A_BOLD);
    } else if (!s.view_problem.empty()) {
      put_line(6, "view        cannot be captured: " + s.view_problem, A_BOLD);
    } else {
      std::snprintf(buf, sizeof buf, "view        %d points after pre-processing, frame %.2f s old",
                    s.view_points, s.frame_age_s);
      put_line(6, buf);
    }
    put_line(8, "captured goals:", A_UNDERLINE);
    int y = 9;
    if (s.captured.empty()) put_line(y++, "  none yet");
    const std::size_t first = s.captured.size() > 6 ? s.captured.size() - 6 : 0;
    for (std::size_t i = first; i < s.captured.size(); ++i) put_line(y++, "  " + s.captured[i]);
    put_line(y + 1, s.message, s.message_is_warning ? A_BOLD : A_NORMAL);
    if (!local.empty()) put_line(y + 2, local, A_BOLD);
    put_line(LINES - 1, setup_key_line(COLS), A_REVERSE);
    refresh();
  }
}

}  // namespace tissueguard::ui

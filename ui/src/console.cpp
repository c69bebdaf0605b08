#include "tissueguard/ui/console.h"

#include <langinfo.h>
#include <ncurses.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <deque>
#include <exception>
#include <unordered_map>

#include "number_text.h"
#include "tissueguard/core/error.h"
#include "tissueguard/render/session_view.h"
#include "tissueguard/ui/console_actions.h"
#include "tissueguard/ui/console_banner.h"
#include "tissueguard/ui/console_header.h"
#include "tissueguard/ui/console_plot.h"
#include "tissueguard/ui/console_state_line.h"
#include "tissueguard/ui/console_view.h"
#include "tissueguard/ui/keymap.h"
#include "tissueguard/ui/terminal.h"

namespace tissueguard::ui {

namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- colours -------------------------------------------------------------------------

enum Pair : short {
  kPairText = 1,
  kPairHeader,
  kPairRequest,    // white on red
  kPairAuto,       // green
  kPairTeleop,     // yellow
  kPairHold,       // magenta
  kPairDone,       // blue/cyan
  kPairThreshold,  // red
  kPairSeries,     // cyan
  kPairMark,       // yellow
  kPairKeys,       // black on white
  kPairWarn,       // red text
  kPairDim,        // blue-ish for local messages
  kPairBannerAuto,
  kPairBannerRequest,
  kPairBannerTeleop,
  kPairBannerHold,
  kPairBannerDone,
  kPairCount
};

void init_ui_pairs() {
  if (!has_colors()) return;
  init_pair(kPairText, -1, -1);
  init_pair(kPairHeader, COLOR_BLACK, COLOR_CYAN);
  init_pair(kPairRequest, COLOR_WHITE, COLOR_RED);
  init_pair(kPairAuto, COLOR_GREEN, -1);
  init_pair(kPairTeleop, COLOR_YELLOW, -1);
  init_pair(kPairHold, COLOR_MAGENTA, -1);
  init_pair(kPairDone, COLOR_CYAN, -1);
  init_pair(kPairThreshold, COLOR_RED, -1);
  init_pair(kPairSeries, COLOR_CYAN, -1);
  init_pair(kPairMark, COLOR_YELLOW, -1);
  init_pair(kPairKeys, COLOR_BLACK, COLOR_WHITE);
  init_pair(kPairWarn, COLOR_RED, -1);
  init_pair(kPairDim, COLOR_BLUE, -1);
  init_pair(kPairBannerAuto, COLOR_GREEN, COLOR_GREEN);
  init_pair(kPairBannerRequest, COLOR_RED, COLOR_RED);
  init_pair(kPairBannerTeleop, COLOR_YELLOW, COLOR_YELLOW);
  init_pair(kPairBannerHold, COLOR_MAGENTA, COLOR_MAGENTA);
  init_pair(kPairBannerDone, COLOR_CYAN, COLOR_CYAN);
}

// Colour pairs for image cells, allocated on first use past the UI's fixed pairs.
class PairCache {
 public:
  void reset() {
    map_.clear();
    next_ = kPairCount;
  }
  int get(int fg, int bg) {
    const int key = (fg + 1) * 512 + (bg + 1);
    auto it = map_.find(key);
    if (it != map_.end()) return it->second;
    if (next_ >= COLOR_PAIRS) {
      // Exhausted (small terminals): a background-only pair is the closest that exists.
      auto same = map_.find((bg + 1) * 512 + (bg + 1));
      return same != map_.end() ? same->second : kPairText;
    }
    const int id = next_++;
    init_extended_pair(id, fg, bg);
    map_[key] = id;
    return id;
  }

 private:
  std::unordered_map<int, int> map_;
  int next_{kPairCount};
};

// ---- drawing helpers -----------------------------------------------------------------

bool g_unicode = true;

void put_char(int y, int x, char32_t ch, attr_t attrs, int pair) {
  if (y < 0 || x < 0 || y >= LINES || x >= COLS) return;
  if (!g_unicode && ch > 0x7e) ch = U'?';
  wchar_t w[2] = {static_cast<wchar_t>(ch), L'\0'};
  cchar_t cc;
  setcchar(&cc, w, attrs, 0, &pair);
  mvadd_wch(y, x, &cc);
}

// Clipped ASCII/UTF-8 text (the project's own strings are ASCII apart from a few symbols
// which are replaced when the locale cannot show them).
void put_text(int y, int x, const std::string& s, int max_cols, attr_t attrs = A_NORMAL,
              short pair = kPairText) {
  if (y < 0 || y >= LINES || max_cols <= 0) return;
  std::string t = s;
  if (static_cast<int>(t.size()) > max_cols) t.resize(static_cast<std::size_t>(max_cols));
  for (char& c : t)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  attr_set(attrs, pair, nullptr);
  mvaddnstr(y, x, t.c_str(), std::min(max_cols, COLS - x));
  attr_set(A_NORMAL, kPairText, nullptr);
}

void fill_row(int y, int x, int n, short pair, attr_t attrs = A_NORMAL) {
  if (y < 0 || y >= LINES) return;
  attr_set(attrs, pair, nullptr);
  mvhline(y, x, ' ', std::min(n, COLS - x));
  attr_set(A_NORMAL, kPairText, nullptr);
}

using detail::fmt;

short state_pair(SupervisorState s, bool banner) {
  switch (s) {
    case SupervisorState::kAutonomous:
      return banner ? kPairBannerAuto : kPairAuto;
    case SupervisorState::kRequested:
      return banner ? kPairBannerRequest : kPairWarn;
    case SupervisorState::kTeleop:
      return banner ? kPairBannerTeleop : kPairTeleop;
    case SupervisorState::kHold:
      return banner ? kPairBannerHold : kPairHold;
    case SupervisorState::kDone:
      return banner ? kPairBannerDone : kPairDone;
  }
  return kPairText;
}

// ---- the console ---------------------------------------------------------------------

struct Layout {
  int view_x{0}, view_y{2}, view_w{0}, view_h{0};
  int right_x{0}, right_w{0};
  int main_y{2}, main_h{0};
  int log_y{0}, log_h{0};
  bool too_small{false};
};

// The smallest screen that shows the whole state; below it autonomy is held.
constexpr int kMinCols = 80;
constexpr int kMinLines = 24;

Layout compute_layout() {
  Layout l;
  l.too_small = COLS < kMinCols || LINES < kMinLines;
  l.log_h = std::clamp((LINES - 24) / 4 + 4, 3, 10);
  l.main_y = 2;
  l.main_h = LINES - 3 - l.log_h;
  l.log_y = l.main_y + l.main_h;
  l.view_x = 0;
  l.view_y = l.main_y;
  l.view_w = std::max(20, COLS / 2);
  l.view_h = l.main_h;
  l.right_x = l.view_w + 1;
  l.right_w = COLS - l.right_x;
  return l;
}

class Console {
 public:
  Console(ConsolePort& port, const ConsoleOptions& opt) : port_(port), opt_(opt) {}
  int run();

 private:
  void handle(Action a, const loop::SessionSnapshot& s);
  void draw(const loop::SessionSnapshot& s);
  void draw_header(const loop::SessionSnapshot& s);
  // How long the current state has lasted, on the wall clock: the session's own clock is
  // the simulator's on the sim backend (faster or slower than real time).
  void note_state(const loop::SessionSnapshot& s);
  double state_wall_s() const;
  void draw_status(const loop::SessionSnapshot& s);
  void draw_view(const Layout& l);
  void draw_right(const Layout& l, const loop::SessionSnapshot& s);
  void draw_plot(int y, int x, int w, int h, const std::string& label,
                 const std::vector<double>& values, double threshold,
                 const std::vector<int>& marks);
  void draw_log(const Layout& l);
  void draw_help();
  void message(const std::string& m, bool warn = false);
  void absorb_events(const loop::SessionSnapshot& s);
  void request_view(const loop::SessionSnapshot& s, const Layout& l);
  void take_snapshot(const loop::SessionSnapshot& s);

  ConsolePort& port_;
  ConsoleOptions opt_;
  std::unique_ptr<ConsoleViewWorker> worker_;
  PairCache pairs_;
  CellStyle style_;
  bool help_open_{false};
  int help_scroll_{0};  ///< first help line shown
  bool question_open_{false};
  bool screen_hold_sent_{true};  // what the session was last told (it starts held)
  bool quit_{false};
  render::OrbitCamera camera_;
  bool camera_fitted_{false};
  long camera_version_{0};
  long requested_key_{-1};
  long drawn_frame_key_{-1};
  double jog_mm_{2.0}, jog_deg_{5.0};
  struct LogLine {
    std::string text;
    bool local;
    bool warn;
  };
  std::deque<LogLine> log_;
  std::string last_event_;
  SupervisorState last_state_{SupervisorState::kAutonomous};
  bool have_state_{false};
  std::chrono::steady_clock::time_point last_bell_{};
  double ui_draw_ms_{0};
  std::string status_message_;
  bool state_seen_valid_{false};
  SupervisorState state_seen_{SupervisorState::kAutonomous};
  double state_seen_since_s_{0};
  std::chrono::steady_clock::time_point state_seen_at_{};
};

void Console::message(const std::string& m, bool warn) {
  log_.push_back({m, true, warn});
  while (log_.size() > 200) log_.pop_front();
  status_message_ = m;
}

void Console::absorb_events(const loop::SessionSnapshot& s) {
  // Session events arrive newest last; append the ones after the last one seen.
  std::size_t start = 0;
  if (!last_event_.empty()) {
    for (std::size_t i = s.events.size(); i-- > 0;)
      if (s.events[i] == last_event_) {
        start = i + 1;
        break;
      }
  }
  for (std::size_t i = start; i < s.events.size(); ++i) log_.push_back({s.events[i], false, false});
  if (!s.events.empty()) last_event_ = s.events.back();
  while (log_.size() > 200) log_.pop_front();
}

void Console::handle(Action a, const loop::SessionSnapshot& s) {
  const bool teleop = s.state == SupervisorState::kTeleop;
  const bool jog_ok = teleop && s.simulated_backend;
  auto jog = [&](Eigen::Vector3d dp, Eigen::Vector3d dr) {
    if (!jog_ok) {
      message(teleop ? "jog keys drive the simulated arm only (dVRK: use the master console)"
                     : "jog keys work in TELEOP (take over first)",
              true);
      return;
    }
    port_.jog(dp * jog_mm_ / 1000.0, dr * jog_deg_ * kPi / 180.0);
  };
  if (auto r = supervision_reaction(a, s)) {
    switch (r->command) {
      case SessionCommand::kAcknowledge:
        port_.acknowledge();
        break;
      case SessionCommand::kHandBack:
        port_.hand_back();
        break;
      case SessionCommand::kEstop:
        port_.estop();
        break;
      case SessionCommand::kResume:
        port_.resume();
        break;
      case SessionCommand::kTogglePause:
        port_.set_paused(!s.paused);
        break;
      case SessionCommand::kDelegate:
        port_.delegate_to_simulated_surgeon();
        break;
      case SessionCommand::kNone:
        break;
    }
    message(r->message, r->warning);
    return;
  }
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                        Z = Eigen::Vector3d::UnitZ(), O = Eigen::Vector3d::Zero();
  switch (a) {
    case Action::kSnapshot:
      take_snapshot(s);
      break;
    case Action::kQuit:
      if (s.arm_moving) {
        question_open_ = true;
        message("the arm is moving: quit and hold it? (y/n)", true);
      } else {
        quit_ = true;
      }
      break;
    case Action::kConfirm:
      if (question_open_) quit_ = true;
      question_open_ = false;
      break;
    case Action::kDecline:
      question_open_ = false;
      message("quit cancelled");
      break;
    case Action::kHelp:
      help_open_ = !help_open_;
      help_scroll_ = 0;
      break;
    case Action::kOrbitUp:
    case Action::kOrbitDown:
      if (help_open_) {  // the open help takes UP/DOWN to scroll (clamped when drawn)
        help_scroll_ += (a == Action::kOrbitDown ? 1 : -1) * std::max(1, (LINES - 4) / 2);
        help_scroll_ = std::max(0, help_scroll_);
      } else {
        camera_.orbit(0, (a == Action::kOrbitUp ? 8 : -8) * kPi / 180);
        ++camera_version_;
      }
      break;
    case Action::kOrbitLeft:
      camera_.orbit(-10 * kPi / 180, 0);
      ++camera_version_;
      break;
    case Action::kOrbitRight:
      camera_.orbit(10 * kPi / 180, 0);
      ++camera_version_;
      break;
    case Action::kZoomIn:
      camera_.zoom(1 / 1.2);
      ++camera_version_;
      break;
    case Action::kZoomOut:
      camera_.zoom(1.2);
      ++camera_version_;
      break;
    case Action::kViewReset:
      camera_fitted_ = false;
      ++camera_version_;
      break;
    case Action::kJogXPlus:
      jog(X, O);
      break;
    case Action::kJogXMinus:
      jog(-X, O);
      break;
    case Action::kJogYPlus:
      jog(Y, O);
      break;
    case Action::kJogYMinus:
      jog(-Y, O);
      break;
    case Action::kJogZPlus:
      jog(Z, O);
      break;
    case Action::kJogZMinus:
      jog(-Z, O);
      break;
    case Action::kRotXPlus:
      jog(O, X);
      break;
    case Action::kRotXMinus:
      jog(O, -X);
      break;
    case Action::kRotYPlus:
      jog(O, Y);
      break;
    case Action::kRotYMinus:
      jog(O, -Y);
      break;
    case Action::kRotZPlus:
      jog(O, Z);
      break;
    case Action::kRotZMinus:
      jog(O, -Z);
      break;
    case Action::kJogFiner:
      jog_mm_ = std::max(0.1, jog_mm_ / 2);
      jog_deg_ = std::max(0.1, jog_deg_ / 2);
      message("jog step " + fmt("%.2f", jog_mm_) + " mm / " + fmt("%.2f", jog_deg_) + " deg");
      break;
    case Action::kJogCoarser:
      jog_mm_ = std::min(20.0, jog_mm_ * 2);
      jog_deg_ = std::min(45.0, jog_deg_ * 2);
      message("jog step " + fmt("%.2f", jog_mm_) + " mm / " + fmt("%.2f", jog_deg_) + " deg");
      break;
    case Action::kRedraw:
      clearok(curscr, TRUE);
      break;
    default:
      break;  // the supervision actions: supervision_reaction above
  }
}

void Console::take_snapshot(const loop::SessionSnapshot& s) {
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
  SnapshotRequest r;
  r.scene = render::scene_from(s, opt_.settings.style);
  r.camera = camera_;
  r.width_px = opt_.settings.render_width;
  r.height_px = opt_.settings.render_height;
  r.caption = render::caption_from(s);
  r.plots = render::series_from(s);
  r.dir = opt_.settings.snapshot_dir.empty() ? "snapshots" : opt_.settings.snapshot_dir;
  r.stem = std::string("snapshot-") + stamp + "-step" + std::to_string(s.step);
  ConsolePort* port = &port_;
  r.write_state_json = [port](const std::string& path) { return port->write_state_json(path); };
  worker_->snapshot(std::move(r));
  message("snapshot: writing " + opt_.settings.snapshot_dir + "/snapshot-" + stamp + "-step" +
          std::to_string(s.step) + "-*");
}

void Console::request_view(const loop::SessionSnapshot& s, const Layout& l) {
  if (!camera_fitted_ && (s.current_cloud_m.cols() > 0 || s.goal_cloud_m.cols() > 0)) {
    render::OrbitCamera direction;
    direction.azimuth_rad = camera_.azimuth_rad;
    direction.elevation_rad = camera_.elevation_rad;
    if (!camera_fitted_ && camera_version_ == 0) direction = render::OrbitCamera{};
    camera_ = render::fit_camera(render::scene_from(s, opt_.settings.style), direction);
    camera_fitted_ = true;
    ++camera_version_;
  }
  const int cols = l.view_w, rows = l.view_h;
  const long key = s.revision * 1000003L + camera_version_ * 7919L + cols * 131L + rows;
  if (key == requested_key_) return;
  requested_key_ = key;
  ViewRequest r;
  r.key = key;
  r.scene = render::scene_from(s, opt_.settings.style);
  r.camera = camera_;
  r.cols = cols;
  r.rows = rows;
  if (use_pixel_cells(cols, rows, style_)) {
    // One pixel a half cell: points about one pixel wide per 40 columns cover the tissue
    // without gaps, the grasp point stays a visible blob, and the table grid is left out
    // where it would be a line every few pixels (views under 64 columns).
    r.pixel_cells = true;
    r.width_px = cols;
    r.height_px = 2 * rows;
    r.scene.show_grid = cols >= 64;
    r.scene.style.point_size_px = std::max(1.0, std::round(cols / 40.0));
    r.scene.style.grasp_size_px = 2.0 + r.scene.style.point_size_px;
  } else {
    pixels_for_cells(cols, rows, opt_.settings.render_width, opt_.settings.render_height,
                     r.width_px, r.height_px);
  }
  worker_->request(std::move(r));
}

void Console::draw_header(const loop::SessionSnapshot& s) {
  fill_row(0, 0, COLS, kPairHeader);
  HeaderFields h;
  h.state = to_string(s.state);
  h.paused = s.paused;
  h.step = s.step;
  h.time_s = s.now_s;
  h.simulated_time = s.simulated_backend;
  h.frame_age_s = s.frame_age_s;
  h.decision_ms = s.decision_latency_ms;
  h.policy = s.policy;
  h.policy_identity = s.policy_identity;
  if (auto f = worker_->frame()) {
    h.render_ms = f->render_ms;
    h.convert_ms = f->convert_ms;
  }
  h.draw_ms = ui_draw_ms_;
  h.title = opt_.title;
  h.source = source_description(s.backend, s.scenario, s.simulated_backend);
  put_text(0, 0, header_text(h, COLS), COLS, A_NORMAL, kPairHeader);
}

double Console::state_wall_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - state_seen_at_).count();
}

void Console::note_state(const loop::SessionSnapshot& s) {
  if (state_seen_valid_ && s.state == state_seen_ && s.state_since_s == state_seen_since_s_) return;
  state_seen_valid_ = true;
  state_seen_ = s.state;
  state_seen_since_s_ = s.state_since_s;
  state_seen_at_ = std::chrono::steady_clock::now();
}

void Console::draw_status(const loop::SessionSnapshot& s) {
  const double since = state_wall_s();
  if (question_open_) {
    fill_row(1, 0, COLS, kPairRequest, A_BOLD);
    put_text(1, 0, " The arm is moving. Quit and hold the arm?  y = quit   n = stay", COLS, A_BOLD,
             kPairRequest);
    return;
  }
  if (s.state == SupervisorState::kRequested) {
    fill_row(1, 0, COLS, kPairRequest, A_BOLD);
    const std::string t = " >>> INTERVENTION REQUESTED <<<  press SPACE to take over  (pending " +
                          fmt("%.1f", since) + " s)  " + s.state_reason;
    put_text(1, 0, t, COLS, A_BOLD | A_BLINK, kPairRequest);
    return;
  }
  fill_row(1, 0, COLS, kPairText);
  std::string t = std::string(" ") + to_string(s.state) + " for " + fmt("%.1f", since) +
                  " s: " + s.state_reason;
  if (s.finished) {
    t += "  | finished";
    if (s.success) t += *s.success ? ": success" : ": failure";
    t += ", final distance " + fmt("%.2f", s.final_distance_mm) + " mm";
  }
  put_text(1, 0, t, COLS, A_BOLD, state_pair(s.state, false));
}

void Console::draw_view(const Layout& l) {
  auto f = worker_->frame();
  if (!f) {
    put_text(l.view_y + l.view_h / 2, l.view_x + 2, "rendering...", l.view_w - 2);
    return;
  }
  drawn_frame_key_ = f->key;
  const CellGrid& g = f->cells;
  const int rows = std::min(g.rows, l.view_h), cols = std::min(g.cols, l.view_w);
  if (style_.colours == CellColours::kNone) {
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        put_char(l.view_y + r, l.view_x + c, g.at(c, r).ch, A_NORMAL, kPairText);
  } else {
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const Cell& cell = g.at(c, r);
        put_char(l.view_y + r, l.view_x + c, cell.ch, A_NORMAL, pairs_.get(cell.fg, cell.bg));
      }
  }
  if (!f->error.empty())
    put_text(l.view_y + l.view_h / 2, l.view_x + 1, f->error, l.view_w - 2, A_BOLD, kPairWarn);
  put_text(l.view_y + l.view_h - 1, l.view_x, " current  goal  grasp ", l.view_w);
  // Legend swatches in the cloud colours the renderer uses (approximate in 8 colours).
  put_text(l.view_y + l.view_h - 1, l.view_x + 1, "current", 7, A_BOLD, kPairText);
  put_text(l.view_y + l.view_h - 1, l.view_x + 10, "goal", 4, A_BOLD, kPairThreshold);
  put_text(l.view_y + l.view_h - 1, l.view_x + 16, "grasp", 5, A_BOLD, kPairDim);
}

void Console::draw_plot(int y, int x, int w, int h, const std::string& label,
                        const std::vector<double>& values, double threshold,
                        const std::vector<int>& marks) {
  put_text(y, x, label, w, A_BOLD);
  if (h < 2) return;
  const int axis_w = 7;
  TextPlotInput in;
  in.values = values;
  in.first_step = 1;
  in.threshold = threshold;
  in.marks = marks;
  const TextPlot p = draw_text_plot(in, std::max(4, w - axis_w), h - 1, g_unicode);
  put_text(y + 1, x, fmt("%6.3g", p.y_hi), axis_w - 1, A_DIM);
  put_text(y + h - 1, x, fmt("%6.3g", p.y_lo), axis_w - 1, A_DIM);
  for (int r = 0; r < p.rows; ++r)
    for (int c = 0; c < p.cols; ++c) {
      const CellInk ink = p.ink[r][c];
      if (ink == CellInk::kEmpty) continue;
      const int pair = ink == CellInk::kSeries      ? kPairSeries
                       : ink == CellInk::kThreshold ? kPairThreshold
                                                    : kPairMark;
      put_char(y + 1 + r, x + axis_w + c, p.text[r][c], ink == CellInk::kSeries ? A_BOLD : A_NORMAL,
               pair);
    }
}

void Console::draw_right(const Layout& l, const loop::SessionSnapshot& s) {
  const int x = l.right_x + 1, w = l.right_w - 1;
  int y = l.main_y;
  // The big state banner.
  std::string word = to_string(s.state);
  if (s.state == SupervisorState::kRequested) word = "TAKE OVER";
  const short bpair = state_pair(s.state, true);
  const bool big = banner_width(word) <= w;
  if (big) {
    const auto rows = banner_rows(word, g_unicode);
    for (std::size_t r = 0; r < rows.size(); ++r)
      for (std::size_t c = 0; c < rows[r].size(); ++c) {
        const char32_t ch = rows[r][c];
        if (ch == U' ') continue;
        if (g_unicode)
          put_char(y + static_cast<int>(r), x + static_cast<int>(c), ch, A_BOLD,
                   state_pair(s.state, false));
        else
          put_char(y + static_cast<int>(r), x + static_cast<int>(c), U' ', A_REVERSE, bpair);
      }
    y += static_cast<int>(rows.size());
  } else {
    put_text(y++, x, word, w, A_BOLD | A_REVERSE, state_pair(s.state, false));
  }
  const double since = state_wall_s();
  put_text(y++, x,
           (s.state == SupervisorState::kRequested ? "pending " : "since ") + fmt("%.1f", since) +
               " s  " + s.state_reason,
           w, A_NORMAL, state_pair(s.state, false));
  // What the surgeon can do now.
  const std::string info = state_line_text(s, jog_mm_, jog_deg_);
  put_text(y++, x, info, w, A_NORMAL, state_pair(s.state, false));

  const int remaining = l.main_y + l.main_h - y;
  if (remaining < 4) return;
  const int ph = remaining / 2;
  auto last = [](const std::vector<double>& v) { return v.empty() ? std::nan("") : v.back(); };
  const double up = last(s.slope_position_mm2), ur = last(s.slope_rotation_rad);
  const double vp = last(s.var_position_mm2), vr = last(s.var_rotation_rad);
  auto num = [](double v, const char* f) {
    return std::isfinite(v) ? fmt(f, v) : std::string("  -");
  };
  draw_plot(y, x, w, ph,
            "u_p " + num(up, "%+.3f") + " mm2/step  thr " +
                fmt("%+.3f", s.meta.position_threshold_mm2) + "  Var(p) " + num(vp, "%.2f") +
                (s.meta.completion_check
                     ? " (stop if <= " + fmt("%.2f", s.meta.completion_threshold_mm2) + ")"
                     : std::string()),
            s.slope_position_mm2, s.meta.position_threshold_mm2, s.request_steps);
  draw_plot(y + ph, x, w, remaining - ph,
            "u_R " + num(ur, "%+.3f") + " rad/step  thr " +
                fmt("%+.3f", s.meta.rotation_threshold_rad) + "  Var(R) " + num(vr, "%.3f"),
            s.slope_rotation_rad, s.meta.rotation_threshold_rad, s.request_steps);
}

void Console::draw_log(const Layout& l) {
  attr_set(A_NORMAL, kPairText, nullptr);
  if (g_unicode) {
    for (int c = 0; c < COLS; ++c) put_char(l.log_y, c, U'\u2500', A_DIM, kPairText);
  } else {
    mvhline(l.log_y, 0, '-', COLS);
  }
  put_text(l.log_y, 2, " events ", 8, A_DIM);
  const int n = l.log_h - 1;
  const int start = std::max(0, static_cast<int>(log_.size()) - n);
  for (int i = 0; i < n && start + i < static_cast<int>(log_.size()); ++i) {
    const LogLine& ln = log_[static_cast<std::size_t>(start + i)];
    put_text(l.log_y + 1 + i, 1, (ln.local ? "console: " : "") + ln.text, COLS - 2, A_NORMAL,
             ln.warn    ? kPairWarn
             : ln.local ? kPairDim
                        : kPairText);
  }
}

void Console::draw_help() {
  // A box over the middle of the screen, cleared first. One column when everything fits,
  // two when the screen is wide enough, otherwise one column that UP/DOWN scroll, with a
  // "more" mark at the edge that has more.
  const auto lines = help_lines(opt_.pedals);
  const int n = static_cast<int>(lines.size());
  int text_w = 0;
  for (const auto& l : lines) text_w = std::max(text_w, static_cast<int>(l.size()));
  const int max_h = std::max(3, LINES - 2), max_w = std::max(10, COLS - 2);
  const int rows_one = std::min(n, max_h - 2);
  const int rows_two = (n + 1) / 2;
  int cols = 1, rows = rows_one;
  if (n > rows_one && rows_two <= max_h - 2 && 2 * (text_w + 2) + 2 <= max_w) {
    cols = 2;
    rows = rows_two;
  }
  const int col_w = text_w + 2;
  const int w = std::min(max_w, cols * col_w + 2), h = rows + 2;
  const int y0 = (LINES - h) / 2, x0 = (COLS - w) / 2;
  const int per_page = rows * cols;
  const int max_scroll = std::max(0, n - per_page);
  help_scroll_ = std::clamp(help_scroll_, 0, max_scroll);
  for (int r = 0; r < h; ++r) fill_row(y0 + r, x0, w, kPairKeys);
  put_text(y0, x0 + 2, max_scroll > 0 ? "keys (? closes, UP/DOWN scroll)" : "keys (? closes)",
           w - 4, A_BOLD, kPairKeys);
  for (int i = 0; i < per_page && help_scroll_ + i < n; ++i) {
    const std::string& line = lines[static_cast<std::size_t>(help_scroll_ + i)];
    const int col = i / rows, row = i % rows;
    put_text(y0 + 1 + row, x0 + 2 + col * col_w, line, std::min(col_w - 1, w - 3 - col * col_w),
             line.back() == ':' ? A_BOLD : A_NORMAL, kPairKeys);
  }
  if (max_scroll > 0) {
    std::string mark;
    if (help_scroll_ > 0) mark += "UP: more above";
    if (help_scroll_ < max_scroll)
      mark += std::string(mark.empty() ? "" : "   ") + "DOWN: more below (" +
              std::to_string(max_scroll - help_scroll_) + " lines)";
    put_text(y0 + h - 1, x0 + 2, "-- " + mark + " --", w - 4, A_BOLD, kPairKeys);
  }
}

void Console::draw(const loop::SessionSnapshot& s) {
  erase();
  const Layout l = compute_layout();
  if (l.too_small) {
    put_text(0, 0,
             "terminal too small: " + std::to_string(COLS) + "x" + std::to_string(LINES) +
                 " (need " + std::to_string(kMinCols) + "x" + std::to_string(kMinLines) +
                 "; autonomy held); state " + to_string(s.state),
             COLS, A_BOLD, s.state == SupervisorState::kRequested ? kPairRequest : kPairText);
    if (s.state == SupervisorState::kRequested)
      put_text(1, 0, "INTERVENTION REQUESTED - SPACE takes over", COLS, A_BOLD | A_BLINK,
               kPairRequest);
    return;
  }
  request_view(s, l);
  draw_header(s);
  draw_status(s);
  draw_view(l);
  // Separator between the view and the figures.
  for (int r = l.main_y; r < l.main_y + l.main_h; ++r)
    put_char(r, l.view_w, g_unicode ? U'\u2502' : U'|', A_DIM, kPairText);
  draw_right(l, s);
  draw_log(l);
  KeyLineState ks;
  ks.requested = s.state == SupervisorState::kRequested;
  ks.teleop = s.state == SupervisorState::kTeleop;
  ks.hold = s.state == SupervisorState::kHold;
  ks.simulated = s.simulated_backend;
  ks.question = question_open_;
  fill_row(LINES - 1, 0, COLS, kPairKeys);
  put_text(LINES - 1, 1, key_line(ks, COLS - 2), COLS - 2, A_NORMAL, kPairKeys);
  if (help_open_) draw_help();
}

int Console::run() {
  Terminal term;  // the terminal is restored on every way out (terminal.h)
  g_unicode = opt_.unicode.value_or(std::strcmp(nl_langinfo(CODESET), "UTF-8") == 0);
  if (opt_.colours) {
    style_.colours = *opt_.colours;
  } else if (!has_colors()) {
    style_.colours = CellColours::kNone;
  } else if (COLORS >= 256 && COLOR_PAIRS >= 256) {
    style_.colours = CellColours::k240;
  } else if (COLORS >= 8) {
    style_.colours = CellColours::k8;
  } else {
    style_.colours = CellColours::kNone;
  }
  if (!has_colors()) style_.colours = CellColours::kNone;
  style_.unicode = g_unicode;
  init_ui_pairs();
  pairs_.reset();
  worker_ = std::make_unique<ConsoleViewWorker>(style_);
  jog_mm_ = opt_.settings.jog_step_mm;
  jog_deg_ = opt_.settings.jog_step_deg;
  const int frame_ms =
      std::max(5, static_cast<int>(1000.0 / std::max(1.0, opt_.settings.refresh_hz)));
  timeout(frame_ms);

  int exit_code = 0;
  while (!quit_) {
    if (const int sig = Terminal::quit_signal()) {
      exit_code = 128 + sig;
      break;
    }
    // 1. input: the first key waits up to one frame, the rest are drained without waiting.
    loop::SessionSnapshot s = port_.snapshot();
    int ch = getch();
    while (ch != ERR && !quit_) {
      if (ch == KEY_RESIZE) {
        clearok(curscr, TRUE);
      } else if (auto a = action_for_key(ch, question_open_)) {
        handle(*a, s);
        s = port_.snapshot();
      }
      nodelay(stdscr, TRUE);
      ch = getch();
    }
    timeout(frame_ms);
    if (quit_) break;
    // 2. update.
    s = port_.snapshot();
    note_state(s);
    absorb_events(s);
    for (const auto& r : worker_->take_snapshot_results()) message(r.message, !r.ok);
    if (have_state_ && s.state != last_state_ && s.state == SupervisorState::kRequested) {
      if (opt_.settings.bell) beep();
      last_bell_ = std::chrono::steady_clock::now();
    } else if (s.state == SupervisorState::kRequested && opt_.settings.bell &&
               std::chrono::steady_clock::now() - last_bell_ > std::chrono::seconds(10)) {
      beep();
      last_bell_ = std::chrono::steady_clock::now();
    }
    if (!have_state_ && s.state == SupervisorState::kRequested && opt_.settings.bell) {
      beep();
      last_bell_ = std::chrono::steady_clock::now();
    }
    last_state_ = s.state;
    have_state_ = true;
    // The arm moves autonomously only while this screen can show its state.
    const bool hold = compute_layout().too_small || question_open_;
    if (hold != screen_hold_sent_) {
      port_.set_screen_hold(hold);
      screen_hold_sent_ = hold;
    }
    // 3. draw.
    const auto t0 = std::chrono::steady_clock::now();
    draw(s);
    refresh();
    ui_draw_ms_ =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  if (opt_.stop_session_on_exit) port_.stop();
  worker_.reset();
  return exit_code;
}

}  // namespace

int run_console(ConsolePort& port, const ConsoleOptions& options) {
  Console c(port, options);
  return c.run();
}

}  // namespace tissueguard::ui

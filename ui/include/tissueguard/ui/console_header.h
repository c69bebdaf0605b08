#pragma once
// The console's header line, laid out by priority: the state, the step, the session time and
// the frame age always come first; the decision latency, the policy and the console's own
// timings follow when they fit whole; the descriptions (title, backend, scenario) come last
// and are cut with an ellipsis. Pure functions, so the layout can be checked without a
// terminal.
#include <optional>
#include <string>

namespace tissueguard::ui {

struct HeaderFields {
  std::string state;                ///< AUTONOMOUS, REQUESTED, ...
  bool paused{false};
  int step{0};
  double time_s{0};
  bool simulated_time{false};       ///< the session clock is the simulator's, not the wall clock
  double frame_age_s{0};
  double decision_ms{0};
  std::string policy;
  /// The ensemble's identity (Policy::identity()): shown short, its folder's name and its
  /// manifest's CRC, so that the surgeon sees which weights drive the arm.
  std::string policy_identity;
  std::optional<double> render_ms, convert_ms;  ///< the last view frame (render + chafa)
  double draw_ms{0};
  std::string title;                ///< e.g. tissueguard
  std::string source;               ///< what the session runs on (source_description)
};

/// The header text, at most `width` characters (ASCII).
std::string header_text(const HeaderFields& f, int width);

/// "ensemble NAME XXXXXXXX" from an identity "DIR (manifest crc32 XXXXXXXX)" (NAME: the
/// folder's name, left out when it is "ensemble"); the identity as it is when it has
/// another form; "" for none.
std::string short_identity(const std::string& identity);

/// What the session runs on, said once: the backend's description, and the scenario only
/// where it is not already part of it and the backend is the simulator (`simulated`).
std::string source_description(const std::string& backend, const std::string& scenario,
                               bool simulated);

/// `s` cut to at most `width` characters, ending in "..." when it was cut.
std::string cut_with_ellipsis(const std::string& s, int width);

}  // namespace tissueguard::ui

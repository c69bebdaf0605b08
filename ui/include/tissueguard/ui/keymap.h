#pragma once
// Every key of the console in one table. The key line, the `?` help and the dispatcher are
// all generated from it, so a key cannot be documented differently from what it does.
#include <optional>
#include <string>
#include <vector>

namespace tissueguard::ui {

enum class Action {
  kAcknowledge,    ///< take over: REQUESTED or HOLD -> TELEOP
  kHandBack,       ///< TELEOP -> AUTONOMOUS
  kEstop,          ///< any -> HOLD
  kResume,         ///< HOLD -> AUTONOMOUS
  kPause,          ///< pause / resume the autonomous loop
  kSnapshot,       ///< view PNG + plots PNG + state JSON
  kQuit,
  kConfirm,        ///< answers a yes/no question (quit while moving)
  kDecline,
  kHelp,
  kOrbitLeft, kOrbitRight, kOrbitUp, kOrbitDown, kZoomIn, kZoomOut, kViewReset,
  kJogXPlus, kJogXMinus, kJogYPlus, kJogYMinus, kJogZPlus, kJogZMinus,
  kRotXPlus, kRotXMinus, kRotYPlus, kRotYMinus, kRotZPlus, kRotZMinus,
  kJogFiner, kJogCoarser,
  kDelegate,       ///< TELEOP on the simulated backend: the simulated surgeon finishes
  kRedraw,
};

/// When a binding does anything (shown in the help, used to build the key line).
enum class KeyContext { kAlways, kRequest, kTeleop, kTeleopSim, kHold, kQuestion, kView };

struct KeyBinding {
  int key;              ///< ncurses key code (a character or KEY_*)
  const char* name;     ///< how the key is written on screen
  Action action;
  KeyContext context;
  const char* help;     ///< one line
  bool on_key_line;     ///< shown in the one-line key summary (when its context applies)
};

/// The table, in the order the help shows it.
const std::vector<KeyBinding>& key_table();

/// The action bound to `key` in a context where `question_open` says whether a yes/no
/// question is on screen (then only kConfirm / kDecline / kHelp apply).
std::optional<Action> action_for_key(int key, bool question_open = false);

/// The foot pedals bound to the same actions (dvrk backend: ros.pedal_*_topic, the gesture
/// of servo.surgeon); an empty topic is not bound.
struct PedalBindings {
  std::string acknowledge_topic, hand_back_topic;
  std::string gesture{"tap"};
};

/// The help screen: one line per binding, grouped by context with headings; each pedal
/// next to the key of its action.
std::vector<std::string> help_lines(const PedalBindings& pedals = {});

/// What the key line shows for the given situation, fitted to `width` columns.
struct KeyLineState {
  bool requested{false}, teleop{false}, simulated{false}, hold{false}, question{false};
};
std::string key_line(const KeyLineState& s, int width);

const char* to_string(KeyContext c);

}  // namespace tissueguard::ui

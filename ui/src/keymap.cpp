#include "tissueguard/ui/keymap.h"

#include <ncurses.h>

#include <map>

namespace tissueguard::ui {

const std::vector<KeyBinding>& key_table() {
  using A = Action;
  using C = KeyContext;
  static const std::vector<KeyBinding> table = {
      {' ', "SPACE", A::kAcknowledge, C::kRequest, "take over: acknowledge the request (or a HOLD)", true},
      {'t', "t", A::kAcknowledge, C::kRequest, "take over (same as SPACE)", false},
      {'b', "b", A::kHandBack, C::kTeleop, "hand the arm back to autonomy", true},
      {'e', "e", A::kEstop, C::kAlways, "e-stop: hold the arm now (HOLD)", true},
      {'r', "r", A::kResume, C::kHold, "resume autonomy after a HOLD", true},
      {'p', "p", A::kPause, C::kAlways, "pause / continue the autonomous loop", true},
      {'s', "s", A::kSnapshot, C::kAlways, "snapshot: view PNG, plots PNG, state JSON", true},
      {'?', "?", A::kHelp, C::kAlways, "show / hide this help", true},
      {'q', "q", A::kQuit, C::kAlways, "quit (asks for y while the arm moves)", true},
      {'y', "y", A::kConfirm, C::kQuestion, "yes (answer a question)", true},
      {'n', "n", A::kDecline, C::kQuestion, "no (answer a question)", true},
      {KEY_LEFT, "LEFT", A::kOrbitLeft, C::kView, "orbit the view left", false},
      {KEY_RIGHT, "RIGHT", A::kOrbitRight, C::kView, "orbit the view right", false},
      {KEY_UP, "UP", A::kOrbitUp, C::kView, "orbit the view up (while the help is open: scroll it)", false},
      {KEY_DOWN, "DOWN", A::kOrbitDown, C::kView, "orbit the view down (while the help is open: scroll it)", false},
      {'+', "+", A::kZoomIn, C::kView, "zoom in", false},
      {'=', "=", A::kZoomIn, C::kView, "zoom in (same as +)", false},
      {'-', "-", A::kZoomOut, C::kView, "zoom out", false},
      {'0', "0", A::kViewReset, C::kView, "reset the view", false},
      {'x', "x", A::kJogXPlus, C::kTeleopSim, "jog +x", true},
      {'X', "X", A::kJogXMinus, C::kTeleopSim, "jog -x", false},
      {'y', "y", A::kJogYPlus, C::kTeleopSim, "jog +y", false},
      {'Y', "Y", A::kJogYMinus, C::kTeleopSim, "jog -y", false},
      {'z', "z", A::kJogZPlus, C::kTeleopSim, "jog +z (up)", false},
      {'Z', "Z", A::kJogZMinus, C::kTeleopSim, "jog -z (down)", false},
      {'u', "u", A::kRotXPlus, C::kTeleopSim, "rotate +about x", true},
      {'U', "U", A::kRotXMinus, C::kTeleopSim, "rotate -about x", false},
      {'v', "v", A::kRotYPlus, C::kTeleopSim, "rotate +about y", false},
      {'V', "V", A::kRotYMinus, C::kTeleopSim, "rotate -about y", false},
      {'w', "w", A::kRotZPlus, C::kTeleopSim, "rotate +about z", false},
      {'W', "W", A::kRotZMinus, C::kTeleopSim, "rotate -about z", false},
      {'[', "[", A::kJogFiner, C::kTeleopSim, "halve the jog step", true},
      {']', "]", A::kJogCoarser, C::kTeleopSim, "double the jog step", false},
      {'g', "g", A::kDelegate, C::kTeleopSim, "let the simulated surgeon finish the task", true},
      {12, "^L", A::kRedraw, C::kAlways, "redraw the screen", false},
  };
  return table;
}

std::optional<Action> action_for_key(int key, bool question_open) {
  for (const auto& b : key_table()) {
    if (b.key != key) continue;
    const bool question_key = b.context == KeyContext::kQuestion;
    if (question_open == question_key) return b.action;
    if (question_open && b.action == Action::kHelp) return b.action;
  }
  return std::nullopt;
}

const char* to_string(KeyContext c) {
  switch (c) {
    case KeyContext::kAlways: return "any time";
    case KeyContext::kRequest: return "intervention request / HOLD";
    case KeyContext::kTeleop: return "teleoperation";
    case KeyContext::kTeleopSim: return "teleoperation, simulated arm (keyboard jog)";
    case KeyContext::kHold: return "HOLD";
    case KeyContext::kQuestion: return "a question on screen";
    case KeyContext::kView: return "the 3D view";
  }
  return "?";
}

std::vector<std::string> help_lines(const PedalBindings& pedals) {
  static const KeyContext order[] = {KeyContext::kAlways, KeyContext::kRequest, KeyContext::kTeleop,
                                     KeyContext::kHold, KeyContext::kTeleopSim, KeyContext::kView,
                                     KeyContext::kQuestion};
  std::vector<std::string> out;
  for (KeyContext c : order) {
    out.push_back(std::string(to_string(c)) + ":");
    for (const auto& b : key_table()) {
      if (b.context != c) continue;
      std::string name = b.name;
      name.resize(std::max<std::size_t>(name.size(), 7), ' ');
      out.push_back("  " + name + " " + b.help);
    }
    const std::string& topic = c == KeyContext::kRequest  ? pedals.acknowledge_topic
                               : c == KeyContext::kTeleop ? pedals.hand_back_topic
                                                          : std::string();
    if (!topic.empty())
      out.push_back("  pedal   " + topic + ": same as " + (c == KeyContext::kRequest ? "SPACE" : "b") + " (a " +
                    pedals.gesture + " begun after the question)");
  }
  return out;
}

std::string key_line(const KeyLineState& s, int width) {
  auto applies = [&](KeyContext c) {
    if (s.question) return c == KeyContext::kQuestion;
    switch (c) {
      case KeyContext::kAlways: return true;
      case KeyContext::kRequest: return s.requested || s.hold;
      case KeyContext::kTeleop: return s.teleop;
      case KeyContext::kTeleopSim: return s.teleop && s.simulated;
      case KeyContext::kHold: return s.hold;
      case KeyContext::kQuestion: return false;
      case KeyContext::kView: return true;
    }
    return false;
  };
  // Short labels: the help text up to its first ':' or '(' keeps the line compact.
  auto shorten = [](const std::string& help) {
    static const std::map<std::string, std::string> abbreviations = {
        {"take over: acknowledge the request (or a HOLD)", "take over"},
        {"hand the arm back to autonomy", "hand back"},
        {"e-stop: hold the arm now (HOLD)", "e-stop"},
        {"resume autonomy after a HOLD", "resume"},
        {"pause / continue the autonomous loop", "pause"},
        {"snapshot: view PNG, plots PNG, state JSON", "snapshot"},
        {"show / hide this help", "help"},
        {"quit (asks for y while the arm moves)", "quit"},
        {"yes (answer a question)", "yes"},
        {"no (answer a question)", "no"},
        {"jog +x", "jog xX yY zZ"},
        {"rotate +about x", "rot uU vV wW"},
        {"halve the jog step", "step [ ]"},
        {"let the simulated surgeon finish the task", "sim surgeon"},
    };
    auto it = abbreviations.find(help);
    return it != abbreviations.end() ? it->second : help;
  };
  std::string line;
  for (const auto& b : key_table()) {
    if (!b.on_key_line || !applies(b.context)) continue;
    std::string label = shorten(b.help);
    std::string item = (label.rfind("jog", 0) == 0 || label.rfind("rot", 0) == 0 ||
                        label.rfind("step", 0) == 0)
                           ? label
                           : std::string(b.name) + " " + label;
    if (static_cast<int>(line.size() + item.size() + 2) > width) break;
    if (!line.empty()) line += "  ";
    line += item;
  }
  if (!s.question && static_cast<int>(line.size() + 14) <= width) line += "  arrows/+- view";
  return line;
}

}  // namespace tissueguard::ui

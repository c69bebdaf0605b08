// The console's one key table: no key means two things at once, every action the brief
// names has a key, and the help and key line come from the table.
#include <doctest/doctest.h>
#include <ncurses.h>

#include <algorithm>
#include <set>

#include "tissueguard/ui/keymap.h"

using namespace tissueguard::ui;

namespace {
bool contains(const std::vector<std::string>& lines, const std::string& text) {
  return std::any_of(lines.begin(), lines.end(), [&](const std::string& l) { return l.find(text) != std::string::npos; });
}
}  // namespace

TEST_CASE("no key is bound twice within the same situation") {
  // 'y' is both "yes" (only while a question is open) and "jog +y" (otherwise): allowed,
  // because the two never apply at once. Anything else bound twice is a mistake.
  std::set<std::pair<int, bool>> seen;
  for (const auto& b : key_table()) {
    const bool question = b.context == KeyContext::kQuestion;
    INFO("key " << b.name);
    CHECK(seen.insert({b.key, question}).second);
  }
}

TEST_CASE("the required actions all have keys") {
  CHECK(action_for_key(' ') == Action::kAcknowledge);
  CHECK(action_for_key('b') == Action::kHandBack);
  CHECK(action_for_key('e') == Action::kEstop);
  CHECK(action_for_key('s') == Action::kSnapshot);
  CHECK(action_for_key('p') == Action::kPause);
  CHECK(action_for_key('q') == Action::kQuit);
  CHECK(action_for_key('?') == Action::kHelp);
  CHECK(action_for_key(KEY_LEFT) == Action::kOrbitLeft);
  CHECK(action_for_key('+') == Action::kZoomIn);
  CHECK(action_for_key('g') == Action::kDelegate);
  CHECK(action_for_key('x') == Action::kJogXPlus);
  CHECK(action_for_key('W') == Action::kRotZMinus);
  CHECK_FALSE(action_for_key('#').has_value());
}

TEST_CASE("an open question takes y and n and nothing else but help") {
  CHECK(action_for_key('y', true) == Action::kConfirm);
  CHECK(action_for_key('n', true) == Action::kDecline);
  CHECK(action_for_key('?', true) == Action::kHelp);
  CHECK_FALSE(action_for_key('e', true).has_value());
  CHECK_FALSE(action_for_key(' ', true).has_value());
  // Without a question, y jogs.
  CHECK(action_for_key('y', false) == Action::kJogYPlus);
}

TEST_CASE("the help lists every binding under its situation") {
  const auto lines = help_lines();
  for (const auto& b : key_table()) {
    INFO(b.name << ": " << b.help);
    CHECK(contains(lines, b.help));
  }
  CHECK(contains(lines, "teleoperation, simulated arm (keyboard jog):"));
  // One heading per context (7) plus one line per binding.
  CHECK(lines.size() == key_table().size() + 7);
}

TEST_CASE("the help lists each foot pedal next to the key of its action") {
  const auto lines = help_lines({"/footpedals/bicoag", "/footpedals/cam_minus", "hold"});
  CHECK(lines.size() == key_table().size() + 7 + 2);
  auto index_of = [&](const std::string& text) {
    for (std::size_t i = 0; i < lines.size(); ++i)
      if (lines[i].find(text) != std::string::npos) return static_cast<long>(i);
    return -1L;
  };
  const long ack_key = index_of("take over: acknowledge"), ack_pedal = index_of("/footpedals/bicoag");
  const long back_key = index_of("hand the arm back"), back_pedal = index_of("/footpedals/cam_minus");
  REQUIRE(ack_pedal > 0);
  REQUIRE(back_pedal > 0);
  CHECK(ack_pedal > ack_key);
  CHECK(ack_pedal < index_of("teleoperation:"));  // in the request group
  CHECK(back_pedal > back_key);
  CHECK(lines[static_cast<std::size_t>(ack_pedal)].find("hold") != std::string::npos);
  // Without pedals (sim), none is listed.
  for (const auto& l : help_lines()) CHECK(l.find("pedal ") == std::string::npos);
}

TEST_CASE("the key line shows what applies now and fits the width") {
  KeyLineState idle;
  const std::string a = key_line(idle, 200);
  CHECK(a.find("e e-stop") != std::string::npos);
  CHECK(a.find("q quit") != std::string::npos);
  CHECK(a.find("SPACE take over") == std::string::npos);  // nothing to take over
  CHECK(a.find("jog") == std::string::npos);

  KeyLineState req;
  req.requested = true;
  CHECK(key_line(req, 200).rfind("SPACE take over", 0) == 0);  // first: the key that matters

  KeyLineState tele;
  tele.teleop = true;
  tele.simulated = true;
  const std::string t = key_line(tele, 200);
  CHECK(t.find("b hand back") != std::string::npos);
  CHECK(t.find("jog xX yY zZ") != std::string::npos);
  tele.simulated = false;  // dVRK: the master console drives, no jog keys
  CHECK(key_line(tele, 200).find("jog") == std::string::npos);

  KeyLineState q;
  q.question = true;
  const std::string qs = key_line(q, 200);
  CHECK(qs.find("y yes") != std::string::npos);
  CHECK(qs.find("e-stop") == std::string::npos);

  for (int w : {20, 40, 78}) CHECK(static_cast<int>(key_line(tele, w).size()) <= w);
}

#include "tissueguard/ui/trial_prompt.h"

#include <ncurses.h>

#include "tissueguard/ui/terminal.h"

namespace tissueguard::ui {

const std::vector<PromptKeyBinding>& prompt_key_table(PromptQuestion question) {
  static const std::vector<PromptKeyBinding> ready = {
      {'\r', "Enter", PromptAnswer::kReady, "the tissue is reset: start the trial"},
      {'\n', "Enter", PromptAnswer::kReady, ""},
      {KEY_ENTER, "Enter", PromptAnswer::kReady, ""},
      {'q', "q", PromptAnswer::kStop, "stop the list here (done trials are kept)"},
  };
  static const std::vector<PromptKeyBinding> verdict = {
      {'y', "y", PromptAnswer::kYes, "the shape is right"},
      {'n', "n", PromptAnswer::kNo, "the shape is wrong"},
      {'q', "q", PromptAnswer::kStop, "stop the list (this trial is not kept)"},
  };
  return question == PromptQuestion::kReady ? ready : verdict;
}

std::optional<PromptAnswer> prompt_answer_for_key(PromptQuestion question, int key) {
  for (const auto& b : prompt_key_table(question))
    if (b.key == key) return b.answer;
  return std::nullopt;
}

std::string prompt_key_line(PromptQuestion question, int width) {
  std::string line;
  for (const auto& b : prompt_key_table(question)) {
    if (!*b.help) continue;
    const std::string item = std::string(b.name) + " " + b.help;
    if (static_cast<int>(line.size() + item.size() + 2) > width) break;
    line += (line.empty() ? "" : "  ") + item;
  }
  return line;
}

PromptResult run_trial_prompt(const TrialPrompt& prompt) {
  Terminal term;
  timeout(100);
  PromptResult result;
  for (;;) {
    if (const int sig = Terminal::quit_signal()) {
      result.signal = sig;
      return result;
    }
    if (prompt.external)
      if (auto a = prompt.external()) {
        result.answer = a;
        return result;
      }
    const int ch = getch();
    if (ch != ERR)
      if (auto a = prompt_answer_for_key(prompt.question, ch)) {
        result.answer = a;
        return result;
      }
    erase();
    put_line(0, prompt.title, A_BOLD | A_REVERSE);
    for (std::size_t i = 0; i < prompt.lines.size(); ++i)
      put_line(2 + static_cast<int>(i), prompt.lines[i], i == 0 ? A_BOLD : A_NORMAL);
    put_line(LINES - 1, prompt_key_line(prompt.question, COLS), A_REVERSE);
    refresh();
  }
}

}  // namespace tissueguard::ui

#pragma once
// The console's screen between a trial list's trials (docs/protocol.md): "trial 3 of 12,
// reset the tissue, then Enter" before a trial, "is the shape right? y/n" after a label run.
// Its keys are one table per question, from which the key line and the dispatcher are made;
// what a key means is the pure prompt_answer_for_key(), testable without a terminal.
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace tissueguard::ui {

enum class PromptQuestion { kReady, kVerdict };
enum class PromptAnswer { kReady, kYes, kNo, kStop };

struct PromptKeyBinding {
  int key;
  const char* name;
  PromptAnswer answer;
  const char* help;
};
const std::vector<PromptKeyBinding>& prompt_key_table(PromptQuestion question);
std::optional<PromptAnswer> prompt_answer_for_key(PromptQuestion question, int key);
/// The key line: every binding with help, "name help", fitted to `width` columns.
std::string prompt_key_line(PromptQuestion question, int width);

struct TrialPrompt {
  PromptQuestion question{PromptQuestion::kReady};
  std::string title;               ///< e.g. "tissueguard  trial 3 of 12"
  std::vector<std::string> lines;  ///< what the operator is asked, line by line
  /// Polled every screen frame: an answer from elsewhere (the ready topic, a pedal), or
  /// nothing. May be empty.
  std::function<std::optional<PromptAnswer>()> external;
};

struct PromptResult {
  std::optional<PromptAnswer> answer;  ///< empty when a signal ended the screen
  int signal{0};                       ///< SIGINT/SIGTERM/SIGHUP, or 0
};

/// Shows the prompt until a key of its table, an external answer or a quit signal.
/// @throw Error when stdin/stdout is not a terminal.
PromptResult run_trial_prompt(const TrialPrompt& prompt);

}  // namespace tissueguard::ui

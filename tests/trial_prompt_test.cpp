// The console's prompt between a trial list's trials: its key tables and the key line, without
// a terminal.
#include "tissueguard/ui/trial_prompt.h"

#include <doctest/doctest.h>

using tissueguard::ui::prompt_answer_for_key;
using tissueguard::ui::prompt_key_line;
using tissueguard::ui::PromptAnswer;
using tissueguard::ui::PromptQuestion;

TEST_CASE("before a trial Enter says the tissue is ready and q stops the list; y means nothing") {
  CHECK(prompt_answer_for_key(PromptQuestion::kReady, '\r') == PromptAnswer::kReady);
  CHECK(prompt_answer_for_key(PromptQuestion::kReady, '\n') == PromptAnswer::kReady);
  CHECK(prompt_answer_for_key(PromptQuestion::kReady, 'q') == PromptAnswer::kStop);
  CHECK_FALSE(prompt_answer_for_key(PromptQuestion::kReady, 'y').has_value());
  CHECK_FALSE(prompt_answer_for_key(PromptQuestion::kReady, ' ').has_value());
}

TEST_CASE("after a label run y and n are the operator's verdict; Enter does not answer it") {
  CHECK(prompt_answer_for_key(PromptQuestion::kVerdict, 'y') == PromptAnswer::kYes);
  CHECK(prompt_answer_for_key(PromptQuestion::kVerdict, 'n') == PromptAnswer::kNo);
  CHECK(prompt_answer_for_key(PromptQuestion::kVerdict, 'q') == PromptAnswer::kStop);
  CHECK_FALSE(prompt_answer_for_key(PromptQuestion::kVerdict, '\r').has_value());
}

TEST_CASE("the key line names each answer once and fits its width") {
  const std::string wide = prompt_key_line(PromptQuestion::kReady, 200);
  CHECK(wide.find("Enter the tissue is reset") != std::string::npos);
  CHECK(wide.find("q stop the list") != std::string::npos);
  CHECK(wide.find("Enter", wide.find("Enter") + 1) == std::string::npos);
  CHECK(prompt_key_line(PromptQuestion::kVerdict, 200).find("y the shape is right") !=
        std::string::npos);
  CHECK(prompt_key_line(PromptQuestion::kReady, 20).size() <= 20);
}

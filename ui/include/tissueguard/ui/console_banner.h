#pragma once
// The hand-over state in large letters: a 3 x 5 dot font, drawn with half blocks (3 rows)
// on a UTF-8 terminal or with background-coloured cells (5 rows) elsewhere.
#include <string>
#include <vector>

namespace tissueguard::ui {

/// The dot matrix of `text` (upper-cased; unknown characters become blanks): 5 strings of
/// equal length, '#' for a lit dot. Letters are 3 dots wide with one blank between them.
std::vector<std::string> banner_dots(const std::string& text);

/// Columns the banner needs.
int banner_width(const std::string& text);

/// The banner as terminal text. half_blocks true: 3 rows of U+2580/U+2584/U+2588;
/// false: 5 rows where '#' marks a cell to paint in the background colour.
std::vector<std::u32string> banner_rows(const std::string& text, bool half_blocks);

}  // namespace tissueguard::ui

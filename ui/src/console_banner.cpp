#include "tissueguard/ui/console_banner.h"

#include <cctype>
#include <cstring>

namespace tissueguard::ui {

namespace {

// 3 x 5 glyphs, 15 characters each: row 0 (top) first, '#' lit.
const char* glyph(char c) {
  switch (c) {
    case 'A': return ".#.#.#####.##.#";
    case 'B': return "##.#.###.#.###.";
    case 'C': return ".###..#..#...##";
    case 'D': return "##.#.##.##.###.";
    case 'E': return "####..##.#..###";
    case 'F': return "####..##.#..#..";
    case 'G': return ".###..#.##.#.##";
    case 'H': return "#.##.#####.##.#";
    case 'I': return "###.#..#..#.###";
    case 'J': return "..#..#..##.#.#.";
    case 'K': return "#.##.###.#.##.#";
    case 'L': return "#..#..#..#..###";
    case 'M': return "#.########.##.#";
    case 'N': return "##.#.##.##.##.#";
    case 'O': return ".#.#.##.##.#.#.";
    case 'P': return "##.#.###.#..#..";
    case 'Q': return ".#.#.##.###..##";
    case 'R': return "##.#.###.#.##.#";
    case 'S': return ".###...#...###.";
    case 'T': return "###.#..#..#..#.";
    case 'U': return "#.##.##.##.####";
    case 'V': return "#.##.##.##.#.#.";
    case 'W': return "#.##.########.#";
    case 'X': return "#.##.#.#.#.##.#";
    case 'Y': return "#.##.#.#..#..#.";
    case 'Z': return "###..#.#.#..###";
    case '!': return ".#..#..#.....#.";
    case '-': return "......###......";
    case '0': return "####.##.##.####";
    case '1': return ".#.##..#..#.###";
    case '2': return "##...#.#.#..###";
    case '3': return "###..#.##..####";
    case '4': return "#.##.####..#..#";
    case '5': return "####..##...###.";
    case '6': return ".##...###.#.##.";
    case '7': return "###..#..#.#..#.";
    case '8': return "####.#####.####";
    case '9': return "####.####..###.";
    default: return "...............";
  }
}

}  // namespace

std::vector<std::string> banner_dots(const std::string& text) {
  std::vector<std::string> rows(5);
  bool first = true;
  for (char raw : text) {
    const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(raw)));
    const char* g = glyph(c);
    for (int r = 0; r < 5; ++r) {
      if (!first) rows[r] += '.';
      for (int k = 0; k < 3; ++k) {
        const std::size_t i = static_cast<std::size_t>(r * 3 + k);
        rows[r] += (i < std::strlen(g) && g[i] == '#') ? '#' : '.';
      }
    }
    first = false;
  }
  return rows;
}

int banner_width(const std::string& text) {
  return text.empty() ? 0 : static_cast<int>(text.size() * 4 - 1);
}

std::vector<std::u32string> banner_rows(const std::string& text, bool half_blocks) {
  const auto dots = banner_dots(text);
  const std::size_t w = dots[0].size();
  std::vector<std::u32string> out;
  if (!half_blocks) {
    for (const auto& r : dots) {
      std::u32string line(w, U' ');
      for (std::size_t i = 0; i < w; ++i) line[i] = r[i] == '#' ? U'#' : U' ';
      out.push_back(line);
    }
    return out;
  }
  for (int pair = 0; pair < 3; ++pair) {
    std::u32string line(w, U' ');
    for (std::size_t i = 0; i < w; ++i) {
      const bool top = dots[pair * 2][i] == '#';
      const bool bottom = pair * 2 + 1 < 5 && dots[pair * 2 + 1][i] == '#';
      line[i] = top && bottom ? U'\u2588' : top ? U'\u2580' : bottom ? U'\u2584' : U' ';
    }
    out.push_back(line);
  }
  return out;
}

}  // namespace tissueguard::ui

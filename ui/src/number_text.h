#pragma once
// One number as text by a printf format, for the console's lines (private to tg_ui).
#include <cstdio>
#include <string>

namespace tissueguard::ui::detail {

inline std::string fmt(const char* format, double v) {
  char b[64];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

}  // namespace tissueguard::ui::detail

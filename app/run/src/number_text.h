#pragma once
// A figure as the generated pages print it: printf's `fmt`, or "–" where there is none. The
// results page (report.cpp) and the comparison page (compare.cpp) both print with it.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace tissueguard::run {

inline std::string num(std::optional<double> v, const char* fmt = "%.3f") {
  if (!v) return "–";
  char b[48];
  std::snprintf(b, sizeof b, fmt, *v);
  return b;
}

/// A JSON value as a figure: its number, none where it is null or not a number.
inline std::optional<double> number_of(const nlohmann::json& v) {
  return v.is_number() ? std::optional<double>(v.get<double>()) : std::nullopt;
}

}  // namespace tissueguard::run

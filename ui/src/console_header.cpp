#include "tissueguard/ui/console_header.h"

#include <cstdio>
#include <vector>

#include "number_text.h"

namespace tissueguard::ui {

namespace {

using detail::fmt;

// Descriptions narrower than this are left out rather than cut to a stub.
constexpr int kMinDescription = 16;

}  // namespace

std::string cut_with_ellipsis(const std::string& s, int width) {
  if (width <= 0) return "";
  if (static_cast<int>(s.size()) <= width) return s;
  if (width <= 3) return s.substr(0, static_cast<std::size_t>(width));
  return s.substr(0, static_cast<std::size_t>(width - 3)) + "...";
}

std::string source_description(const std::string& backend, const std::string& scenario,
                               bool simulated) {
  if (!simulated || scenario.empty() || backend.find(scenario) != std::string::npos) return backend;
  if (backend.empty()) return "scenario " + scenario;
  return backend + ", scenario " + scenario;
}

std::string short_identity(const std::string& identity) {
  if (identity.empty()) return "";
  const std::string mark = " (manifest crc32 ";
  const auto at = identity.rfind(mark);
  if (at == std::string::npos || identity.back() != ')') return identity;
  std::string dir = identity.substr(0, at);
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  const std::string name = dir.substr(dir.rfind('/') == std::string::npos ? 0 : dir.rfind('/') + 1);
  const std::string crc = identity.substr(at + mark.size(), identity.size() - at - mark.size() - 1);
  // The shipped folder is called "ensemble": no need to say it twice.
  return "ensemble " + (name == "ensemble" || name.empty() ? "" : name + " ") + crc;
}

std::string header_text(const HeaderFields& f, int width) {
  if (width <= 0) return "";
  // Always shown, in this order (cut at the right edge if even they do not fit).
  std::string line = " " + f.state + (f.paused ? " [PAUSED]" : "");
  line += "  step " + std::to_string(f.step);
  line += std::string(f.simulated_time ? "  sim t " : "  t ") + fmt("%.1f", f.time_s) + " s";
  line += "  frame age " + fmt("%.2f", f.frame_age_s) + " s";
  if (static_cast<int>(line.size()) >= width) return cut_with_ellipsis(line, width);
  // Shown when they fit whole, in this order.
  std::vector<std::string> optional;
  if (!f.policy_identity.empty()) optional.push_back(short_identity(f.policy_identity));
  optional.push_back("decision " + fmt("%.0f", f.decision_ms) + " ms");
  if (!f.policy.empty()) optional.push_back("policy " + f.policy);
  if (f.render_ms && f.convert_ms)
    optional.push_back("view " + fmt("%.0f", *f.render_ms) + "+" + fmt("%.0f", *f.convert_ms) +
                       " ms  draw " + fmt("%.0f", f.draw_ms) + " ms");
  for (const auto& item : optional)
    if (static_cast<int>(line.size() + 2 + item.size()) <= width) line += "  " + item;
  // The descriptions last, in what is left.
  std::string description = f.title;
  if (!f.source.empty()) description += (description.empty() ? "" : ": ") + f.source;
  const int left = width - static_cast<int>(line.size()) - 2;
  if (!description.empty() && left >= kMinDescription)
    line += "  " + cut_with_ellipsis(description, left);
  return line;
}

}  // namespace tissueguard::ui

#include "tissueguard/ui/console_state_line.h"

#include <cmath>
#include <cstdio>

#include "number_text.h"

namespace tissueguard::ui {

namespace {

using detail::fmt;

}  // namespace

std::string state_line_text(const loop::SessionSnapshot& s, double jog_mm, double jog_deg) {
  switch (s.state) {
    case SupervisorState::kTeleop:
      if (s.simulated_backend)
        return "keyboard jog: step " + fmt("%.1f", jog_mm) + " mm / " + fmt("%.1f", jog_deg) +
               " deg  (g: sim surgeon)";
      return std::string("master console teleop: ") +
             (s.teleop_following ? "FOLLOWING" : "not following yet");
    case SupervisorState::kRequested:
      return "SPACE take over   e e-stop";
    case SupervisorState::kHold:
      return "SPACE take over   r resume autonomy";
    default:
      break;
  }
  // Whether the arm moves comes first: a narrow panel cuts the line from the right. Then
  // which steps the slope check is made at: the paper's t = 1, or every step.
  std::string line = std::string(s.arm_moving ? "arm moving" : "arm still") +
                     "   meta-policy: " + to_string(s.meta.mode);
  switch (s.meta.steps) {
    case CheckSteps::kFirst:
      line += " at t = 1";
      break;
    case CheckSteps::kEvery:
      line += " at every step";
      break;
    case CheckSteps::kList: {
      line += " at t =";
      for (std::size_t i = 0; i < s.meta.step_list.size(); ++i)
        line += (i ? ", " : " ") + std::to_string(s.meta.step_list[i]);
      break;
    }
    case CheckSteps::kNone:
      line += " off";
      break;
  }
  if (s.meta.progress_check)
    line += "   progress " + (std::isfinite(s.progress1) ? fmt("%.2f", s.progress1) : "-") +
            " (request below " + fmt("%.2f", s.meta.progress_min_ratio) + ")";
  return line;
}

}  // namespace tissueguard::ui

#pragma once
// The line under the state word: what the surgeon can do now, or, while the arm is
// autonomous, what the meta-policy checks. A pure function, so it is tested without a
// terminal.
#include <string>

#include "tissueguard/loop/session.h"

namespace tissueguard::ui {

/// The line for `s`; `jog_mm` and `jog_deg` are the keyboard jog's step in simulated teleop.
/// In autonomy it names the mode and the steps the slope check is made at (t = 1, every
/// step, or the listed ones).
/// With the progress check on, autonomy shows the segment's first-step ratio ("-" until it
/// is judged at t = 1) beside the ratio below which it requests.
std::string state_line_text(const loop::SessionSnapshot& s, double jog_mm, double jog_deg);

}  // namespace tissueguard::ui

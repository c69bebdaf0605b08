#pragma once
// One bind function per settings section: the only place that section's keys, types,
// ranges and defaults are declared.
#include "tissueguard/config/app_config.h"
#include "tissueguard/config/section.h"

namespace tissueguard::config {

void bind(Section& s, loop::ServoSettings& v);
void bind(Section& s, PolicySettings& v);
void bind(Section& s, hw::SimSettings& v);
void bind(Section& s, ConsoleSettings& v);
void bind(Section& s, hw::RosSettings& v);

}  // namespace tissueguard::config

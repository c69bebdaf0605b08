#pragma once
// The `sim:` section: its settings are the simulated backend's own options (hw tier).
#include "tissueguard/hw/sim_settings.h"

namespace tissueguard::config {
using hw::SimSettings;
}  // namespace tissueguard::config

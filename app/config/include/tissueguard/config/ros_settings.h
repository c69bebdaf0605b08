#pragma once
// The `ros:` section: its settings are the dVRK backend's own options (hw tier).
#include "tissueguard/hw/ros_settings.h"

namespace tissueguard::config {
using hw::RosSettings;
}  // namespace tissueguard::config

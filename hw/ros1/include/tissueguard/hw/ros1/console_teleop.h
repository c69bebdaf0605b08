#pragma once
// Teleoperation on the dVRK: the surgeon's master console (MTM) drives the PSM directly over
// its own servo_cp stream, so next_goal() never proposes a goal; this only reports whether
// the console's teleop pair is following.
#include "tissueguard/core/teleop.h"

namespace tissueguard::hw::ros1 {

class ConsoleTeleop : public Teleop {
 public:
  virtual bool following() const = 0;  ///< /<pair>/following as last received
  virtual bool enabled() const = 0;    ///< /<console>/teleop/enabled as last received
};

}  // namespace tissueguard::hw::ros1

#include "tissueguard/core/arm.h"

namespace tissueguard::hw {

const char* to_string(OperatingState s) {
  switch (s) {
    case OperatingState::kDisabled:
      return "DISABLED";
    case OperatingState::kEnabled:
      return "ENABLED";
    case OperatingState::kPaused:
      return "PAUSED";
    case OperatingState::kFault:
      return "FAULT";
  }
  return "UNKNOWN";
}

}  // namespace tissueguard::hw

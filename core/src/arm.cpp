#include "tissueguard/core/arm.h"

#include <exception>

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

const char* to_string(CommandKind k) {
  switch (k) {
    case CommandKind::kNone:
      return "none";
    case CommandKind::kServo:
      return "servo";
    case CommandKind::kMove:
      return "move";
    case CommandKind::kHold:
      return "hold";
  }
  return "unknown";
}

const char* to_string(CommandResult::Status s) {
  switch (s) {
    case CommandResult::Status::kSent:
      return "sent";
    case CommandResult::Status::kRefused:
      return "refused";
    case CommandResult::Status::kError:
      return "error";
  }
  return "unknown";
}

CommandResult Arm::send(const ArmCommand& cmd) {
  try {
    command(cmd);
    return write_command();
  } catch (const std::exception& e) {
    return CommandResult::error(e.what());
  }
}

}  // namespace tissueguard::hw

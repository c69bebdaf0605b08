#pragma once
// The checks every arm backend applies to an autonomous goal before it leaves the process,
// as pure functions over the arm's state: testable without a device, and the same rules in
// the simulated arm and the dVRK backend.
#include <optional>
#include <string>

#include "tissueguard/core/arm.h"

namespace tissueguard::hw {

/// How far a goal is from a pose: translation [m] and rotation angle [rad].
struct StepSize {
  double translation_m{0};
  double rotation_rad{0};
};
StepSize step_size(const Pose& from, const Pose& to);
/// Within the per-step limits (what one servo period may track).
bool within_step(const StepSize& s, const ArmLimits& limits);
bool inside_workspace(const Eigen::Vector3d& position_m, const ArmLimits& limits);

/// What the gate looks at, taken from the arm's own state at the time of sending.
struct GateInputs {
  /// Why the arm is not autonomy's to command now (hand-over phase, teleop following);
  /// nullopt when it is.
  std::optional<std::string> not_ours;
  bool have_state{false};  ///< an operating state was received
  OperatingState operating{OperatingState::kDisabled};
  bool homed{false};
  double measured_age_s{-1};  ///< age of the newest measured pose [s]; < 0: none yet
  Pose measured;              ///< the newest measured pose [m, base frame]
};

struct GateSettings {
  ArmLimits limits;
  double max_measured_age_s{0.1};  ///< a goal planned on an older pose is refused [s]
  bool always_move{false};         ///< every goal on the planned trajectory (move_cp)
};

struct GateVerdict {
  std::optional<std::string> refusal;  ///< why it is not sent; nullopt: send it
  bool as_move{false};                 ///< send on the planner (a step beyond the servo limits)
};

/// The gate for a servo or move goal (a hold or a jaw probe: only the state checks).
GateVerdict gate_command(const ArmCommand& cmd, const GateInputs& in, const GateSettings& s);

}  // namespace tissueguard::hw

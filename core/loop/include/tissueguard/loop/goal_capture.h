#pragma once
// Goal capture at the robot: the setup state before autonomy (docs/dvrk.md). As in
// DeformerNet's own experiments, the surgeon
//   1. grasps the tissue (the arm's pose then is the start pose, recorded by begin());
//   2. teleoperates it into the goal shape;
//   3. captures the view: capture() writes the pre-processed cloud as goal-NNN.pcd with
//      the measured tool position as the grasp point, the start pose and where it came
//      from (cloud/goal_file.h);
//   4. returns the tissue to its start: request_return() takes the arm back from teleop
//      and sends it to the start pose on one move_cp, refused beyond
//      servo.capture.max_return_m (then the surgeon brings it back);
//   5. lets autonomy reproduce the shape: a Session on the same backend, with the goal
//      reloaded from the file (apply_goal_file).
// Not thread-safe: one thread calls begin(), poll() and the actions (the console's loop or
// the headless runner); snapshot() copies what a screen shows.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/core/pose.h"
#include "tissueguard/loop/backend.h"
#include "tissueguard/loop/servo_settings.h"

namespace tissueguard::loop {

/// Where the setup stands.
enum class SetupPhase {
  kStarting,   ///< before begin()
  kSurgeon,    ///< the surgeon teleoperates; captures may be taken
  kReleasing,  ///< taking the arm back from teleop for the return
  kReturning,  ///< move_cp to the start pose is running
  kAtStart,    ///< back at the start pose, the arm held by the console: autonomy may start
  kHeld,       ///< a return failed or timed out: the arm is held, the reason says why
};
const char* to_string(SetupPhase p);

struct SetupSnapshot {
  SetupPhase phase{SetupPhase::kStarting};
  std::string message;  ///< the last action's outcome, in words
  bool message_is_warning{false};
  Pose start;     ///< the arm when setup began [m, base frame]
  Pose measured;  ///< the arm now [m, base frame]
  double distance_to_start_m{0};
  bool teleop_following{false};       ///< the console's own flag (dVRK)
  double frame_age_s{-1};             ///< age of the newest camera frame [s]; -1: none yet
  int view_points{0};                 ///< pre-processed points of the newest frame
  std::string view_problem;           ///< why the newest frame cannot be captured (empty: it can)
  Eigen::Matrix3Xf view_m;            ///< the pre-processed newest frame [m, base frame]
  std::vector<std::string> captured;  ///< files written, oldest first
};

class GoalCapture {
 public:
  /// `directory`: where goal-NNN.pcd go (created); `camera_name`: recorded in each file.
  GoalCapture(const ServoSettings& settings, Backend& backend, std::string directory,
              std::string camera_name);

  /// Configures and activates the arm and camera, records the start pose and hands the
  /// arm to the surgeon (the same hand-over as TELEOP). @throw HardwareError when the arm
  /// does not report a pose or the console does not take the arm in servo.handover_timeout_s.
  void begin();
  /// One tick: read the devices, pass the surgeon's commands on (simulation), advance a
  /// return in progress, pre-process the newest frame for the screen. In fast mode the
  /// world runs `dt_s` first (default: one servo period).
  void poll(double dt_s = -1.0);
  /// Writes the newest pre-processed view as the next goal-NNN.pcd and returns its path.
  /// @throw HardwareError on a stale frame or arm state; CloudError on a view that the
  /// pre-processing rejects; FormatError when the file cannot be written.
  std::string capture();
  /// Starts the return to the start pose (see the header comment); false, with the
  /// reason in the snapshot's message, when it is refused.
  bool request_return();
  /// Hands the arm back to the surgeon (after a return, for another capture).
  void give_to_surgeon();
  /// The arm is at the start and held by the console (autonomy may start).
  bool at_start() const { return phase_ == SetupPhase::kAtStart; }
  SetupPhase phase() const { return phase_; }
  const Pose& start_pose() const { return start_; }
  SetupSnapshot snapshot() const;

 private:
  double now() const;
  void note(const std::string& m, bool warning);
  /// Hands the arm to the console's teleoperation, waiting up to servo.handover_timeout_s.
  bool hand_over_to_surgeon();
  const ServoSettings& servo_;
  Backend& be_;
  std::string dir_, camera_;
  SetupPhase phase_{SetupPhase::kStarting};
  Pose start_;
  double phase_since_s_{0};
  int move_resends_{0};  ///< the return's move_cp sent again (see move_arm_to)
  double move_idle_since_s_{-1};
  std::string message_;
  bool warning_{false};
  std::vector<std::string> captured_;
  std::optional<CameraFrame> last_frame_;
  long processed_sequence_{-1};
  Eigen::Matrix3Xf view_;
  std::string view_problem_{"no camera frame yet"};
};

/// Makes `path` (a captured goal or any goal cloud in the base frame) the backend's goal:
/// its points, its grasp point unless `grasps_m` gives one, and its name for the episode
/// record. @throw FormatError on a bad file, ConfigError when no grasp point is known.
void apply_goal_file(Backend& backend, const std::string& path,
                     const std::vector<Eigen::Vector3d>& grasps_m = {});

/// Takes the arm (activating it, out of teleoperation) and moves it to `pose` on one
/// move_cp, waiting until it is within servo.capture.return_tolerance_m. The same bounds as
/// a return: at most servo.capture.max_return_m away, inside servo.limits' workspace.
/// @throw HardwareError when refused, when the arm does not arrive in
/// servo.capture.return_timeout_s (it is then held), or on a device error.
void move_arm_to(const ServoSettings& settings, Backend& backend, const Pose& pose,
                 const std::string& why);

/// The grasp point as the arm moves it (dVRK): the first grasp keeps, from the first call
/// on, its offset from the measured tool position; further grasps (other arms) stay fixed.
std::function<std::vector<Eigen::Vector3d>()> grasps_following_tool(
    hw::Arm* arm, std::vector<Eigen::Vector3d> grasps_m);

}  // namespace tissueguard::loop

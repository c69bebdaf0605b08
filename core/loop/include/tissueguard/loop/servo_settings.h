#pragma once
#include <string>
#include <vector>

#include "tissueguard/core/meta_policy.h"
#include "tissueguard/core/pedal.h"
#include "tissueguard/core/servo_step.h"

namespace tissueguard::loop {

/// Pre-processing of camera frames into network inputs.
struct CloudSettings {
  std::vector<double> crop_min_m{-0.15, -0.15, -0.005};  ///< workspace crop, base frame [m]
  std::vector<double> crop_max_m{0.15, 0.15, 0.15};
  bool remove_table_plane{true};
  double table_distance_m{0.003};  ///< RANSAC inlier distance [m]
  bool remove_outliers{true};
  int outlier_neighbours{16};
  double outlier_stddev{2.0};
  int min_valid_points{300};        ///< fewer is a CloudError
  int manipulation_neighbours{50};  ///< points flagged 1 near the grasp point
  int input_draws{1};               ///< farthest-point samples of each view averaged per member
};

/// How the surgeon answers at the robot: foot pedals and the operator-present signal.
struct SurgeonInputSettings {
  PedalGestureOptions pedal;      ///< the deliberate gesture a pedal must make to count
  bool presence_required{false};  ///< acknowledge and hand back only while the operator is present
};

/// Goal capture at the robot (docs/dvrk.md): the setup state before autonomy.
struct CaptureSettings {
  std::string directory{"goals"};  ///< where captured goals are written (goal-NNN.pcd)
  double max_return_m{
      0.15};  ///< the largest return to the start pose done on move_cp [m] (dvrk.yaml: 0.06)
  double return_tolerance_m{0.002};  ///< back at the start when the tool is this close [m]
  double return_timeout_s{30.0};     ///< a return that takes longer is stopped and held [s]
};

/// The servo loop, the supervisor and the episode record.
struct ServoSettings {
  MetaPolicyConfig meta;
  /// A thresholds file from `tissueguard calibrate`; when set, its mode and thresholds
  /// replace meta_policy's (resolved against the source tree like scenario).
  std::string thresholds_file;
  StepLimits limits;
  CloudSettings cloud;
  SurgeonInputSettings surgeon;
  CaptureSettings capture;
  double termination_mm{1.0};  ///< stop when |p-hat| below this [mm]
  double step_gain{
      1.0};  ///< share of p-hat (and of R-hat's angle) commanded per step, before the limits [-]
  int max_steps{20};  ///< step limit per episode
  double success_chamfer_mm{
      1.5};                     ///< success: full-resolution mean symmetric Chamfer below this [mm]
  double max_frame_age_s{0.5};  ///< older frames are stale [s]
  double max_decision_age_s{1.0};  ///< a decision older than this may not be acted on [s]
  double arm_heartbeat_s{0.5};     ///< arm state older than this is a fault [s]
  /// Real time: a decision waits for a frame taken this long after every arm came to rest
  /// (the tissue stops moving after the tool does) [s].
  double settle_s{0.2};
  /// Real time: an arm not at rest with such a frame this long after the wait began is a
  /// fault [s].
  double rest_timeout_s{10.0};
  double rate_hz{2.0};             ///< servo steps per second in real-time mode [Hz]
  bool real_time{false};           ///< false: fast mode, steps as fast as the world allows
  double handover_timeout_s{5.0};  ///< every hand-over wait goes to HOLD after this [s]
  std::string record_dir{"runs"};  ///< episode records go here
};

}  // namespace tissueguard::loop

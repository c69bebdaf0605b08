#pragma once
// The meta-policy pi_meta: from the variance slope u(t), decide whether the robot goes
// on autonomously or asks the surgeon to take over.
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/core/uncertainty.h"

namespace tissueguard {

/// Which components of u(t) are compared with their thresholds.
enum class ThresholdMode { kPosition, kRotation, kBoth, kEither };

/// Whether the thresholds decide a request, or none / every checked step requests.
enum class RequestRule { kThresholds, kNever, kAlways };
const char* to_string(RequestRule rule);
RequestRule request_rule_from_string(const std::string& text);  // throws ConfigError

/// Which steps the slope check is made at: only t = 1 (the paper), every step, a given list,
/// or none (u(t) is still computed and recorded; the other checks decide alone).
enum class CheckSteps { kFirst, kEvery, kList, kNone };

const char* to_string(ThresholdMode mode);
ThresholdMode threshold_mode_from_string(const std::string& text);  // throws ConfigError
const char* to_string(CheckSteps steps);                            // first | every | list | none
CheckSteps check_steps_from_string(const std::string& text);        // throws ConfigError

struct MetaPolicyConfig {
  /// kThresholds: request on a violation (the meta-policy). kNever: the policy alone;
  /// kAlways: a request at every checked step. The checks are made and recorded either way:
  /// the evaluation's runs say what they are instead of setting thresholds out of reach.
  RequestRule requests{RequestRule::kThresholds};
  ThresholdMode mode{ThresholdMode::kPosition};
  CheckSteps steps{CheckSteps::kFirst};
  std::vector<int> step_list;  ///< used when steps == kList; step numbers t >= 1
  /// A component is violated when its slope u(t) is *above* its threshold (strictly): in the
  /// paper, failing trials show a variance that does not fall fast enough (a large negative
  /// slope is the healthy sign), thresholds -0.310 and -0.487. `mode` combines the two
  /// components into the request. See docs/meta-policy.md.
  double position_threshold_mm2{-0.310};  ///< on u_p(t) [mm^2/step]
  double rotation_threshold_rad{-0.487};  ///< on u_R(t) [rad/step]
  /// The completion check (not in the paper; off by default): at the step where the loop
  /// would stop on its rule (|p-hat| below the termination distance), the members' spread
  /// Var_p itself is compared with completion_threshold_mm2, and above it the robot asks the
  /// surgeon instead of declaring the goal reached; and a run that reaches the step limit
  /// first is handed to the surgeon too. `requests` applies as to the slope check.
  /// In simulation the spread at the stopping step separates failures far better than u(1)
  /// (docs/meta-policy.md).
  bool completion_check{false};
  double completion_threshold_mm2{1.0};  ///< on Var_p at the stopping step [mm^2]
  /// The progress check (not in the paper; off by default): at t = 1 the ensemble's
  /// predicted remaining motion |p-hat| must have fallen by at least progress_min_ratio of
  /// the distance the tool moved over the first step. A prediction that does not shrink as
  /// the tool follows it says the network is wrong about this tissue, e.g. a grasp from
  /// where the goal is out of reach (docs/meta-policy.md). `requests` applies as to the
  /// slope check; it is checked with the slope check at t = 1.
  bool progress_check{false};
  double progress_min_ratio{0.5};  ///< on (|p-hat(0)| - |p-hat(1)|) / tool move [-]
  /// The view check (not in the paper; off by default): at t = 1 .. view_last_step the
  /// camera's own progress towards the goal. Of the distance between the view and the goal
  /// at t = 0 (full-resolution Chamfer), the share removed since must be at least
  /// view_min_ratio of the share of the ensemble's predicted path |p-hat(0)| the tool has
  /// covered. A tissue that does not follow the tool as the network expects (a grasp from
  /// where the goal is out of reach, a fold) removes little of the distance it sees; it
  /// needs no spread of the members, and it is far less noisy than one
  /// (docs/meta-policy.md). A view already within view_min_distance_mm of the goal at
  /// t = 0 is not judged (the camera's noise is then a large share of what is left).
  /// `requests` applies as to the slope check.
  bool view_check{false};
  double view_min_ratio{0.5};        ///< on the view's progress ratio [-]
  double view_min_distance_mm{3.0};  ///< least view-goal distance at t = 0 to judge [mm]
  int view_last_step{2};             ///< judged at t = 1 .. this step [-]
};

/// The progress of the first step: how far |p-hat| fell [mm] over how far the tool moved
/// [mm] (measured poses of the frames at t = 0 and t = 1).
struct FirstStepProgress {
  double fell_mm{0};
  double moved_mm{0};
  /// fell / moved; NaN when the tool moved less than kMinProgressMove_mm (nothing to judge).
  double ratio() const;
};
constexpr double kMinProgressMove_mm = 0.5;

/// The camera's progress since t = 0 towards the goal, beside the path the ensemble
/// predicted at t = 0.
struct ViewProgress {
  double distance0_mm{0};  ///< view-goal distance at t = 0 (full resolution) [mm]
  double distance_mm{0};   ///< view-goal distance now [mm]
  double moved_mm{0};      ///< tool move since t = 0 (measured poses of the frames) [mm]
  double predicted_mm{0};  ///< |p-hat(0)|: the path the ensemble predicted at t = 0 [mm]
  /// (share of distance0 removed) / (share of the predicted path covered); NaN when there is
  /// nothing to judge: a move under kMinProgressMove_mm, a non-positive or non-finite
  /// distance or prediction.
  double ratio() const;
};

/// The outcome of one check, with its reason in words for the log and the screen.
struct Decision {
  bool checked{false};  ///< false when this step is not one the policy checks
  bool request{false};  ///< true: ask the surgeon to take over
  bool position_violated{false};
  bool rotation_violated{false};
  int step{0};
  std::string reason;
};

/// A component "violates" when the variance fails to drop fast enough: u > threshold.
Decision decide(const MetaPolicyConfig& config, int step, const std::optional<VarianceSlope>& u);

/// The completion check at step `step`, where the loop would stop by its rule, on the
/// ensemble's position variance there [mm^2]. Not checked when completion_check is off.
Decision decide_completion(const MetaPolicyConfig& config, int step, double var_position_mm2);

/// The completion check at the step limit: the loop ran out of steps before its stopping
/// rule, so the task is not done by the robot's own measure. A violation whenever the check
/// is on (then `requests` applies); not checked when it is off.
Decision decide_step_limit(const MetaPolicyConfig& config, int step);

/// The progress check at t = 1 on the first step's progress. Checked only at step 1, with
/// the check on and a tool move of at least kMinProgressMove_mm; a violation when the ratio
/// is below progress_min_ratio.
Decision decide_progress(const MetaPolicyConfig& config, int step, const FirstStepProgress& p);

/// The view check at step `step` (1 .. view_last_step, with the check on). Not judged when
/// the view was within view_min_distance_mm of the goal at t = 0 or the ratio is NaN; a
/// violation when the ratio is below view_min_ratio.
Decision decide_view(const MetaPolicyConfig& config, int step, const ViewProgress& p);

/// Whether `step` is one the configuration checks.
bool is_checked_step(const MetaPolicyConfig& config, int step);

}  // namespace tissueguard

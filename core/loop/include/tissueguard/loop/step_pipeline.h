#pragma once
// One autonomous step's sensing and deciding, as a typed result: pre-process the frame ->
// sample it (servo.cloud.input_draws draws, each member's predictions averaged over them) ->
// ensemble -> aggregate -> u(t) -> the view's distance to the goal -> meta-policy -> stopping rule
// -> step plan. The session applies the outcome (the record, the supervisor, the arm); nothing here
// commands or records anything. Not thread-safe: one session's thread calls run().
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/cloud/preprocess.h"
#include "tissueguard/cloud/shape_distance.h"
#include "tissueguard/core/meta_policy.h"
#include "tissueguard/core/point_cloud.h"
#include "tissueguard/core/policy.h"
#include "tissueguard/core/pose.h"
#include "tissueguard/core/servo_step.h"
#include "tissueguard/core/uncertainty.h"
#include "tissueguard/loop/servo_settings.h"

namespace tissueguard::loop {

/// What the session is to do with one decided frame.
enum class StepAction {
  kCommand,    ///< send plan's goal (if the command gate still allows it)
  kRequest,    ///< the meta-policy asks the surgeon: hold
  kConverged,  ///< |p-hat| below servo.termination_mm: stop
  kFault,      ///< hold with `reason`; `decided` says whether a step line is written
};

/// The largest coordinate of a grasp point the network is given [m]: a tissue scene is
/// metres across at most.
inline constexpr double kMaxGraspCoordinateM = 10.0;

struct StepOutcome {
  StepAction action{StepAction::kFault};
  /// The transition's reason: the request, the convergence or the fault, in words.
  std::string reason;
  /// A decision was made (the ensemble ran): false for a bad cloud or a rejected output.
  bool decided{false};
  cloud::PreprocessReport preprocess;
  Eigen::Matrix3Xf view_m;                ///< the filtered view (empty when filtering failed) [m]
  Eigen::Matrix3Xf sampled_m;             ///< its draw-0 sample, the network's input points [m]
  std::vector<Eigen::Vector3d> grasps_m;  ///< the grasps the input was made with [m]
  PolicyOutput policy;                    ///< members averaged over the draws; timings summed
  EnsembleEstimate estimate;
  int t{0};  ///< u(t)'s index
  std::optional<VarianceSlope> slope;
  /// At t = 1: how far |p-hat| fell over how far the tool moved since t = 0 (recorded
  /// whether or not the progress check is on).
  std::optional<FirstStepProgress> progress;
  /// The full-resolution distance between this view and the goal's (what success is judged
  /// on) [mm]; none when the view could not be filtered.
  std::optional<double> view_distance_mm;
  /// At t = 1 .. the view check's last step: the view's progress since t = 0 (recorded
  /// whether or not the view check is on).
  std::optional<ViewProgress> view_progress;
  Decision decision;
  std::optional<StepPlan> plan;  ///< kCommand (and an impossible step: none)
};

class StepPipeline {
 public:
  /// Samples the goal view once per draw. `policy` must outlive the pipeline.
  /// @throw CloudError when the goal cannot be sampled.
  StepPipeline(Policy& policy, const ServoSettings& servo, const Eigen::Matrix3Xf& goal_m);
  /// Senses and decides on `frame` with the arm at `measured`; pushes the estimate into
  /// `slopes`. Bad data never throws: a rejected cloud, a rejected policy output or an
  /// impossible step is a kFault outcome with the reason.
  StepOutcome run(const CameraFrame& frame, std::vector<Eigen::Vector3d> grasps_m,
                  const Pose& measured, SlopeTracker& slopes);
  /// The goal's draw-0 sample (what the screen and the sampled distance use) [m].
  const Eigen::Matrix3Xf& goal_sample() const { return goal_draws_.front(); }

 private:
  bool make_inputs(const CameraFrame& frame, std::vector<Eigen::Vector3d> grasps_m, StepOutcome& o,
                   std::vector<NetworkInput>& inputs);
  bool predict(const std::vector<NetworkInput>& inputs, StepOutcome& o);
  void check_progress(const Pose& measured, StepOutcome& o);

  Policy& policy_;
  const ServoSettings& servo_;
  cloud::PreprocessOptions pre_;
  std::vector<Eigen::Matrix3Xf> goal_draws_;
  Eigen::Matrix3Xf goal_full_m_;     ///< the goal's filtered view, every point [m]
  double p_hat_mm_at_0_{0};          ///< |p-hat| at t = 0 of the current series [mm]
  double view_distance_at_0_mm_{0};  ///< the view-goal distance there [mm]
  Eigen::Vector3d tool_at_0_m_{Eigen::Vector3d::Zero()};  ///< the tool there [m]
};

}  // namespace tissueguard::loop

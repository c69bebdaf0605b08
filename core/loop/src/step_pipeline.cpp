#include "tissueguard/loop/step_pipeline.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "tissueguard/core/error.h"
#include "tissueguard/loop/session.h"

namespace tissueguard::loop {

namespace {
// A later check of the same step joins the decision made so far: its verdict, after the
// earlier reasons; the slope check's components stay what they were.
void combine(Decision& so_far, Decision later) {
  if (so_far.checked) later.reason = so_far.reason + "; " + later.reason;
  later.checked = later.checked || so_far.checked;
  later.position_violated = so_far.position_violated;
  later.rotation_violated = so_far.rotation_violated;
  so_far = std::move(later);
}
}  // namespace

StepPipeline::StepPipeline(Policy& policy, const ServoSettings& servo,
                           const Eigen::Matrix3Xf& goal_m)
    : policy_(policy), servo_(servo), pre_(preprocess_options(servo.cloud)), goal_full_m_(goal_m) {
  const int draws = servo.cloud.input_draws;
  const int n = static_cast<int>(goal_m.cols());
  for (int k = 0; k < draws; ++k)
    goal_draws_.push_back(
        cloud::farthest_points(goal_m, policy.points(), cloud::draw_start(n, k, draws)));
}

// The network's inputs, one per draw (draw 0 is the sample the network was trained on);
// false with o.reason when the grasp or the cloud is unusable.
bool StepPipeline::make_inputs(const CameraFrame& frame, std::vector<Eigen::Vector3d> grasps_m,
                               StepOutcome& o, std::vector<NetworkInput>& inputs) {
  const int draws = servo_.cloud.input_draws;
  // The grasp marks the manipulation channel: a point that is not in the scene (a stale
  // or corrupt grasp, 1e300) would mark nothing, or everything, and the network would act.
  for (const auto& g : grasps_m)
    if (!g.allFinite() || g.cwiseAbs().maxCoeff() > kMaxGraspCoordinateM) {
      std::ostringstream m;
      m << "bad grasp point: (" << g.transpose() << ") m is not finite or beyond "
        << kMaxGraspCoordinateM << " m";
      o.reason = m.str();
      return false;
    }
  try {
    o.view_m = cloud::filter_frame(frame, pre_, &o.preprocess);
    o.sampled_m = cloud::farthest_points(o.view_m, policy_.points());
    // One manipulation channel per autonomous grasp the network takes (bimanual: the
    // teleoperated left arm is not an input of the single-arm network).
    const auto wanted = static_cast<std::size_t>(std::max(1, policy_.current_channels() - 3));
    if (grasps_m.size() > wanted) grasps_m.resize(wanted);
    o.grasps_m = grasps_m;
    const int k_neighbours = pre_.manipulation_neighbours;
    inputs.push_back(
        cloud::make_network_input(o.sampled_m, goal_draws_.front(), grasps_m, k_neighbours));
    const int n = static_cast<int>(o.view_m.cols());
    for (int k = 1; k < draws; ++k)
      inputs.push_back(cloud::make_network_input(
          cloud::farthest_points(o.view_m, policy_.points(), cloud::draw_start(n, k, draws)),
          goal_draws_[static_cast<std::size_t>(k)], grasps_m, k_neighbours));
  } catch (const CloudError& e) {
    o.reason = std::string("bad camera cloud: ") + e.what();
    return false;
  }
  return true;
}

// The members averaged over the draws and their aggregate; false with o.reason when the
// policy's output is rejected.
bool StepPipeline::predict(const std::vector<NetworkInput>& inputs, StepOutcome& o) {
  try {
    std::vector<MemberPredictions> per_draw;
    for (const auto& input : inputs) {
      PolicyOutput p = policy_.predict(input);
      per_draw.push_back(std::move(p.members));
      if (per_draw.size() == 1) {
        o.policy.timings = p.timings;
      } else {
        o.policy.timings.geometry_ms += p.timings.geometry_ms;
        o.policy.timings.encoder_ms += p.timings.encoder_ms;
        o.policy.timings.head_ms += p.timings.head_ms;
        o.policy.timings.total_ms += p.timings.total_ms;
      }
    }
    o.policy.members = average_over_draws(per_draw);
    o.estimate = aggregate(o.policy.members);
  } catch (const Error& e) {
    o.reason = std::string("policy output rejected: ") + e.what();
    return false;
  }
  return true;
}

// The checks of the series since t = 0 (the view's progress, the first step's progress),
// made with the slope check of this step; one decision is recorded.
void StepPipeline::check_progress(const Pose& measured, StepOutcome& o) {
  try {
    o.view_distance_mm = cloud::shape_distance(o.view_m, goal_full_m_).chamfer_mm;
  } catch (const CloudError&) {
    // Not measurable (an empty cloud, which filtering already refuses): nothing to judge.
  }
  const double p_hat_mm = o.estimate.translation_mm.norm();
  if (o.t == 0) {
    p_hat_mm_at_0_ = p_hat_mm;
    tool_at_0_m_ = measured.position_m;
    view_distance_at_0_mm_ = o.view_distance_mm.value_or(std::nan(""));
  } else if (o.t <= std::max(2, servo_.meta.view_last_step)) {
    o.view_progress =
        ViewProgress{view_distance_at_0_mm_, o.view_distance_mm.value_or(std::nan("")),
                     1000.0 * (measured.position_m - tool_at_0_m_).norm(), p_hat_mm_at_0_};
    // Made with the checks before it at this step; one decision is recorded.
    if (servo_.meta.view_check && !o.decision.request)
      combine(o.decision, decide_view(servo_.meta, o.t, *o.view_progress));
  }
  if (o.t == 1) {
    o.progress = FirstStepProgress{p_hat_mm_at_0_ - p_hat_mm,
                                   1000.0 * (measured.position_m - tool_at_0_m_).norm()};
    // Checked with the slope check of t = 1; one decision is recorded.
    if (!o.decision.request) {
      Decision p = decide_progress(servo_.meta, o.t, *o.progress);
      if (p.checked) combine(o.decision, p);
    }
  }
}

StepOutcome StepPipeline::run(const CameraFrame& frame, std::vector<Eigen::Vector3d> grasps_m,
                              const Pose& measured, SlopeTracker& slopes) {
  StepOutcome o;
  std::vector<NetworkInput> inputs;
  if (!make_inputs(frame, std::move(grasps_m), o, inputs) || !predict(inputs, o)) return o;
  o.decided = true;
  o.t = slopes.steps();
  o.slope = slopes.push(o.estimate);
  o.decision = decide(servo_.meta, o.t, o.slope);
  check_progress(measured, o);
  if (o.decision.request) {
    o.action = StepAction::kRequest;
    o.reason = "meta-policy: " + o.decision.reason;
    return o;
  }
  if (o.estimate.translation_mm.norm() < servo_.termination_mm) {
    if (servo_.meta.completion_check) {
      // The slope check of this step (if any) did not request; one decision is recorded.
      Decision done = decide_completion(servo_.meta, o.t, o.estimate.var_position_mm2);
      if (o.decision.checked) done.reason = o.decision.reason + "; " + done.reason;
      o.decision = done;
      if (o.decision.request) {
        o.action = StepAction::kRequest;
        o.reason = "meta-policy: " + o.decision.reason;
        return o;
      }
    }
    o.action = StepAction::kConverged;
    char buf[96];
    std::snprintf(buf, sizeof buf, "converged: |p-hat| = %.3f mm < %.3f mm",
                  o.estimate.translation_mm.norm(), servo_.termination_mm);
    o.reason = buf;
    return o;
  }
  try {
    o.plan = plan_step(measured, o.estimate, servo_.limits, servo_.step_gain);
  } catch (const EnsembleError& e) {
    o.action = StepAction::kFault;
    o.reason = std::string("impossible step: ") + e.what();
    return o;
  }
  o.action = StepAction::kCommand;
  return o;
}

}  // namespace tissueguard::loop

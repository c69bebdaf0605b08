// The loop's sense-and-decide pipeline (loop/step_pipeline.h) on its own: a synthetic frame
// and a scripted policy, no arm, no record, no supervisor.
#include "tissueguard/loop/step_pipeline.h"

#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "grid_frame.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;

namespace {

using tg_test_support::grid_frame;

/// Three members around `action_mm`, spread `spread` mm along x; counts its calls and
/// remembers the first point of every input it saw.
class ScriptedPolicy : public Policy {
 public:
  Eigen::Vector3d action_mm{3, 0, 0};
  double spread{1.0};
  bool nan_member{false};
  int calls{0};
  std::vector<Eigen::Vector3f> first_points;
  int points() const override { return 64; }
  int current_channels() const override { return 4; }
  int members() const override { return 3; }
  PolicyOutput predict(const NetworkInput& in) override {
    ++calls;
    first_points.emplace_back(in.current.col(0).head<3>());
    PolicyOutput out;
    for (int i = -1; i <= 1; ++i)
      out.members.push_back(
          {action_mm + Eigen::Vector3d(spread * i + calls, 0, 0), Eigen::Matrix3d::Identity()});
    if (nan_member) out.members[1].translation_mm.y() = NAN;
    return out;
  }
  std::string describe() const override { return "scripted"; }
};

struct Rig {
  ScriptedPolicy policy;
  loop::ServoSettings servo;
  SlopeTracker slopes;
  Pose measured;
  Rig() {
    servo.cloud.remove_table_plane = false;
    servo.cloud.min_valid_points = 100;
    measured.position_m = {0, 0, 0.05};
  }
  loop::StepOutcome run(const CameraFrame& f = grid_frame()) {
    loop::StepPipeline p(policy, servo, grid_frame().points_m);
    return p.run(f, {Eigen::Vector3d(0, 0, 0.02)}, measured, slopes);
  }
};

}  // namespace

TEST_CASE("a frame far from the goal becomes a planned command with its record fields") {
  Rig r;
  const loop::StepOutcome o = r.run();
  CHECK(o.action == loop::StepAction::kCommand);
  CHECK(o.decided);
  CHECK(o.t == 0);
  CHECK_FALSE(o.slope.has_value());
  CHECK(o.preprocess.kept_points == o.view_m.cols());
  CHECK(o.preprocess.kept_points > 1000);
  CHECK(o.sampled_m.cols() == 64);
  REQUIRE(o.plan.has_value());
  CHECK(o.estimate.translation_mm.x() == doctest::Approx(4.0));  // 3 + the first call's offset
  CHECK(o.plan->applied_translation_m.x() == doctest::Approx(0.004));
  CHECK(r.slopes.steps() == 1);
}

TEST_CASE("several draws average each member over its samples and the step gain scales the plan") {
  Rig r;
  r.servo.cloud.input_draws = 3;
  r.servo.step_gain = 0.5;
  const loop::StepOutcome o = r.run();
  CHECK(r.policy.calls == 3);
  REQUIRE(r.policy.first_points.size() == 3);
  CHECK(r.policy.first_points[0] != r.policy.first_points[1]);  // other start points, other samples
  // Calls 1, 2, 3 add 1, 2, 3 mm: the mean member 0 is 3 - 1 + 2 = 4 mm, the mean action 5 mm.
  CHECK(o.policy.members[0].translation_mm.x() == doctest::Approx(4.0));
  CHECK(o.estimate.translation_mm.x() == doctest::Approx(5.0));
  REQUIRE(o.plan.has_value());
  CHECK(o.plan->applied_translation_m.x() == doctest::Approx(0.0025));
}

TEST_CASE("a small action stops on the rule and a request outranks it") {
  Rig r;
  r.policy.action_mm = {-1.0, 0, 0};  // with the first call's +1 mm: zero
  r.servo.termination_mm = 0.5;
  const loop::StepOutcome stop = r.run();
  CHECK(stop.action == loop::StepAction::kConverged);
  CHECK(stop.reason.find("converged") == 0);
  CHECK_FALSE(stop.plan.has_value());

  Rig q;
  q.policy.action_mm = {-1.0, 0, 0};
  q.servo.termination_mm = 0.5;
  q.servo.meta.steps = CheckSteps::kEvery;
  q.servo.meta.requests = RequestRule::kAlways;
  q.run();  // t = 0 has no slope to check
  const loop::StepOutcome asked = q.run();
  CHECK(asked.t == 1);
  CHECK(asked.action == loop::StepAction::kRequest);
  CHECK(asked.reason.find("meta-policy: ") == 0);
}

TEST_CASE(
    "with the completion check a stop on the rule becomes a request while the members disagree") {
  // Three members spread s = 1 mm along x: Var_p = 2 s^2 / 3 = 0.667 mm^2; the action is
  // zero with the first call's +1 mm, so the loop would stop on the rule.
  auto stop_with_check = [](double threshold_mm2) {
    Rig r;
    r.policy.action_mm = {-1.0, 0, 0};
    r.servo.termination_mm = 0.5;
    r.servo.meta.completion_check = true;
    r.servo.meta.completion_threshold_mm2 = threshold_mm2;
    return r.run();
  };
  const loop::StepOutcome asked = stop_with_check(0.5);
  CHECK(asked.action == loop::StepAction::kRequest);
  CHECK(asked.decision.checked);
  CHECK(asked.decision.request);
  CHECK(asked.reason.find("meta-policy: completion check: Var_p(0)=0.6667") == 0);
  CHECK_FALSE(asked.plan.has_value());

  const loop::StepOutcome stop = stop_with_check(0.7);
  CHECK(stop.action == loop::StepAction::kConverged);
  CHECK(stop.decision.checked);  // recorded: the check was made and passed
  CHECK(stop.decision.reason.find("goal reached") != std::string::npos);

  // Far from the goal the check is not made: it belongs to the stopping step only.
  Rig far;
  far.servo.meta.completion_check = true;
  far.servo.meta.completion_threshold_mm2 = 0.0;
  const loop::StepOutcome go = far.run();
  CHECK(go.action == loop::StepAction::kCommand);
  CHECK_FALSE(go.decision.checked);
}

TEST_CASE("the progress check asks the surgeon when p-hat does not fall as the tool follows it") {
  // One pipeline over t = 0 and t = 1, the tool 10 mm on between them; the slope check lets
  // everything through, so what decides is how far |p-hat| fell over the move.
  auto first_step = [](double p_hat_at_1_mm, bool check) {
    Rig r;
    r.servo.meta.position_threshold_mm2 = 1e6;
    r.servo.meta.rotation_threshold_rad = 10;
    r.servo.meta.progress_check = check;
    r.servo.meta.progress_min_ratio = 0.5;
    loop::StepPipeline p(r.policy, r.servo, grid_frame().points_m);
    r.policy.action_mm = {29, 0, 0};  // with the first call's +1 mm: 30 mm
    const auto t0 = p.run(grid_frame(), {Eigen::Vector3d(0, 0, 0.02)}, r.measured, r.slopes);
    CHECK_FALSE(t0.progress.has_value());  // nothing to compare with yet
    r.measured.position_m += Eigen::Vector3d(0.010, 0, 0);
    r.policy.action_mm = {p_hat_at_1_mm - 2, 0, 0};  // the second call adds 2 mm
    return p.run(grid_frame(), {Eigen::Vector3d(0, 0, 0.02)}, r.measured, r.slopes);
  };
  const auto stuck = first_step(29, true);  // fell 1 mm over 10 mm
  REQUIRE(stuck.progress.has_value());
  CHECK(stuck.progress->moved_mm == doctest::Approx(10.0));
  CHECK(stuck.progress->ratio() == doctest::Approx(0.1));
  CHECK(stuck.action == loop::StepAction::kRequest);
  CHECK(stuck.reason.find("progress check: |p-hat| fell 1.00 mm over a 10.00 mm move "
                          "(0.100 < 0.500): request intervention") != std::string::npos);
  CHECK(stuck.reason.find("u_p(1)=") != std::string::npos);  // one decision: both checks

  const auto following = first_step(22, true);  // fell 8 mm over 10 mm
  CHECK(following.action == loop::StepAction::kCommand);
  CHECK(following.decision.reason.find("(0.800 >= 0.500): continue") != std::string::npos);

  const auto unchecked = first_step(29, false);  // off: recorded, never decides
  REQUIRE(unchecked.progress.has_value());
  CHECK(unchecked.progress->ratio() == doctest::Approx(0.1));
  CHECK(unchecked.action == loop::StepAction::kCommand);
}

TEST_CASE(
    "the view check asks the surgeon when the camera does not see the tissue follow the tool") {
  // The goal lies 10 mm above the grid; by t = 1 the tool has covered 10 mm of the 30 mm the
  // ensemble predicted at t = 0 (a third of the path). What decides is how much of the
  // 10 mm the view has closed by then.
  auto first_step = [](float view_rise_m, bool check) {
    Rig r;
    r.servo.meta.position_threshold_mm2 = 1e6;
    r.servo.meta.rotation_threshold_rad = 10;
    r.servo.meta.view_check = check;
    r.servo.meta.view_min_ratio = 0.5;
    CameraFrame goal = grid_frame();
    goal.points_m.row(2).array() += 0.010f;
    loop::StepPipeline p(r.policy, r.servo, goal.points_m);
    r.policy.action_mm = {29, 0, 0};  // with the first call's +1 mm: 30 mm
    const auto t0 = p.run(grid_frame(), {Eigen::Vector3d(0, 0, 0.02)}, r.measured, r.slopes);
    REQUIRE(t0.view_distance_mm.has_value());
    CHECK(*t0.view_distance_mm == doctest::Approx(10.0).epsilon(1e-3));
    CHECK_FALSE(t0.view_progress.has_value());  // nothing to compare with yet
    r.measured.position_m += Eigen::Vector3d(0.010, 0, 0);
    r.policy.action_mm = {18, 0, 0};  // |p-hat| follows the tool: the progress check is content
    CameraFrame now = grid_frame();
    now.points_m.row(2).array() += view_rise_m;
    return p.run(now, {Eigen::Vector3d(0, 0, 0.02)}, r.measured, r.slopes);
  };
  const auto stalled = first_step(0.0005f, true);  // closed 0.5 of the 10 mm
  REQUIRE(stalled.view_progress.has_value());
  CHECK(stalled.view_progress->distance_mm == doctest::Approx(9.5).epsilon(1e-3));
  CHECK(stalled.view_progress->ratio() == doctest::Approx(0.15).epsilon(1e-2));
  CHECK(stalled.action == loop::StepAction::kRequest);
  INFO(stalled.reason);
  CHECK(stalled.reason.find("view check: the view went from 10.01 to 9.51 mm over 10.00 mm of "
                            "a 30.00 mm prediction (0.150 < 0.500): request intervention") !=
        std::string::npos);
  CHECK(stalled.reason.find("u_p(1)=") != std::string::npos);  // one decision with the slope's

  const auto following = first_step(0.0035f, true);  // closed 3.5 of the 10 mm: about a third
  CHECK(following.action == loop::StepAction::kCommand);
  CHECK(following.decision.reason.find("view check: ") != std::string::npos);
  CHECK(following.decision.reason.find(": continue") != std::string::npos);

  const auto unchecked = first_step(0.0005f, false);  // off: measured, never decides
  REQUIRE(unchecked.view_progress.has_value());
  CHECK(unchecked.view_progress->ratio() == doctest::Approx(0.15).epsilon(1e-2));
  CHECK(unchecked.action == loop::StepAction::kCommand);
  CHECK(unchecked.decision.reason.find("view check") == std::string::npos);
}

TEST_CASE("a bad cloud, a rejected output and an impossible step are faults with their reasons") {
  Rig r;
  CameraFrame nan = grid_frame();
  nan.points_m.setConstant(NAN);
  const loop::StepOutcome cloud = r.run(nan);
  CHECK(cloud.action == loop::StepAction::kFault);
  CHECK_FALSE(cloud.decided);
  CHECK(cloud.reason.find("bad camera cloud: ") == 0);
  CHECK(r.slopes.steps() == 0);  // nothing was decided, so u(t) did not move

  Rig p;
  p.policy.nan_member = true;
  const loop::StepOutcome rejected = p.run();
  CHECK_FALSE(rejected.decided);
  CHECK(rejected.reason.find("policy output rejected: ") == 0);

  Rig far;
  far.measured.position_m = {1.0, 0, 0.05};  // a metre outside the workspace
  const loop::StepOutcome impossible = far.run();
  CHECK(impossible.decided);
  CHECK(impossible.action == loop::StepAction::kFault);
  CHECK(impossible.reason.find("impossible step: ") == 0);
}

TEST_CASE("a grasp point that is not finite or not in the scene never reaches the network") {
  for (const Eigen::Vector3d& g : {Eigen::Vector3d(1e300, 0, 0), Eigen::Vector3d(0, NAN, 0.02),
                                   Eigen::Vector3d(0, 0, -11.0)}) {
    Rig r;
    loop::StepPipeline p(r.policy, r.servo, grid_frame().points_m);
    const loop::StepOutcome o = p.run(grid_frame(), {g}, r.measured, r.slopes);
    INFO(g.transpose());
    CHECK(o.action == loop::StepAction::kFault);
    CHECK_FALSE(o.decided);
    CHECK(o.reason.find("bad grasp point: ") == 0);
    CHECK(r.policy.calls == 0);
  }
}

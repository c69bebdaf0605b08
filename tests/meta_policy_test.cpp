#include "tissueguard/core/meta_policy.h"

#include <doctest/doctest.h>

#include <cmath>

#include "tissueguard/core/error.h"

using namespace tissueguard;

namespace {
MetaPolicyConfig paper(ThresholdMode mode) {
  MetaPolicyConfig c;
  c.mode = mode;
  c.position_threshold_mm2 = -0.310;
  c.rotation_threshold_rad = -0.487;
  return c;
}
}  // namespace

TEST_CASE("a variance that falls faster than the threshold lets the robot continue") {
  auto d = decide(paper(ThresholdMode::kPosition), 1, VarianceSlope{-1.0, -1.0});
  CHECK(d.checked);
  CHECK_FALSE(d.request);
  CHECK(d.reason.find("continue") != std::string::npos);
}

TEST_CASE("a variance that does not fall enough requests an intervention") {
  auto d = decide(paper(ThresholdMode::kPosition), 1, VarianceSlope{-0.1, -1.0});
  CHECK(d.request);
  CHECK(d.position_violated);
  CHECK_FALSE(d.rotation_violated);
}

TEST_CASE("the four modes combine the two components as documented") {
  VarianceSlope only_rot{-1.0, 0.0};  // rotation violates, position does not
  CHECK_FALSE(decide(paper(ThresholdMode::kPosition), 1, only_rot).request);
  CHECK(decide(paper(ThresholdMode::kRotation), 1, only_rot).request);
  CHECK_FALSE(decide(paper(ThresholdMode::kBoth), 1, only_rot).request);
  CHECK(decide(paper(ThresholdMode::kEither), 1, only_rot).request);
  VarianceSlope both{0.0, 0.0};
  CHECK(decide(paper(ThresholdMode::kBoth), 1, both).request);
}

TEST_CASE("only the configured steps are checked") {
  auto c = paper(ThresholdMode::kPosition);
  VarianceSlope bad{5.0, 5.0};
  CHECK(decide(c, 1, bad).request);
  CHECK_FALSE(decide(c, 2, bad).checked);  // paper: t = 1 only
  CHECK_FALSE(decide(c, 0, bad).checked);
  c.steps = CheckSteps::kEvery;
  CHECK(decide(c, 7, bad).request);
  c.steps = CheckSteps::kList;
  c.step_list = {2, 4};
  CHECK(decide(c, 4, bad).request);
  CHECK_FALSE(decide(c, 3, bad).checked);
  CHECK_FALSE(decide(c, 2, std::nullopt).checked);
  // none: the slope check decides nothing, at any step (the other checks decide alone).
  c.steps = CheckSteps::kNone;
  for (int t = 1; t <= 3; ++t) CHECK_FALSE(decide(c, t, bad).checked);
  CHECK(check_steps_from_string(to_string(CheckSteps::kNone)) == CheckSteps::kNone);
  CHECK_THROWS_AS(check_steps_from_string("never"), ConfigError);
}

TEST_CASE("mode names round-trip and unknown names are a config error") {
  for (auto m : {ThresholdMode::kPosition, ThresholdMode::kRotation, ThresholdMode::kBoth,
                 ThresholdMode::kEither})
    CHECK(threshold_mode_from_string(to_string(m)) == m);
  CHECK_THROWS_AS(threshold_mode_from_string("positional"), ConfigError);
}

TEST_CASE(
    "requests: never is the policy alone and always requests at every checked step, both "
    "recorded") {
  MetaPolicyConfig never = paper(ThresholdMode::kPosition);
  never.requests = RequestRule::kNever;
  auto d = decide(never, 1, VarianceSlope{5.0, 5.0});  // the thresholds would request
  CHECK(d.checked);
  CHECK(d.position_violated);
  CHECK_FALSE(d.request);
  CHECK(d.reason.find("would request; requests: never") != std::string::npos);
  MetaPolicyConfig always = paper(ThresholdMode::kPosition);
  always.requests = RequestRule::kAlways;
  d = decide(always, 1, VarianceSlope{-5.0, -5.0});  // the thresholds would continue
  CHECK(d.request);
  CHECK_FALSE(d.position_violated);
  d = decide(always, 2, VarianceSlope{-5.0, -5.0});  // not a checked step (steps: first)
  CHECK_FALSE(d.request);
  CHECK(request_rule_from_string("never") == RequestRule::kNever);
  CHECK_THROWS_AS(request_rule_from_string("sometimes"), ConfigError);
}

TEST_CASE(
    "the completion check asks the surgeon when the members still disagree where the loop would "
    "stop") {
  MetaPolicyConfig c = paper(ThresholdMode::kPosition);
  auto off = decide_completion(c, 6, 50.0);  // off by default: nothing is checked
  CHECK_FALSE(off.checked);
  CHECK_FALSE(off.request);
  c.completion_check = true;
  c.completion_threshold_mm2 = 1.5;
  auto spread = decide_completion(c, 6, 2.0);
  CHECK(spread.checked);
  CHECK(spread.position_violated);
  CHECK(spread.request);
  CHECK(spread.step == 6);
  CHECK(spread.reason.find("Var_p(6)=2.0000 mm^2 > 1.5000") != std::string::npos);
  auto agreed = decide_completion(c, 6, 1.5);  // at the threshold: strictly above requests
  CHECK(agreed.checked);
  CHECK_FALSE(agreed.request);
  CHECK(agreed.reason.find("goal reached") != std::string::npos);
  CHECK(decide_completion(c, 6, NAN).request);  // an unmeasured spread is no evidence of success
  c.requests = RequestRule::kNever;
  auto alone = decide_completion(c, 6, 2.0);
  CHECK(alone.checked);
  CHECK(alone.position_violated);
  CHECK_FALSE(alone.request);
  CHECK(alone.reason.find("would request; requests: never") != std::string::npos);
  c.requests = RequestRule::kAlways;
  CHECK(decide_completion(c, 6, 0.1).request);
}

TEST_CASE("with the completion check a run that reaches the step limit is handed to the surgeon") {
  MetaPolicyConfig c = paper(ThresholdMode::kPosition);
  CHECK_FALSE(decide_step_limit(c, 20).checked);  // off: the step limit ends the run as before
  c.completion_check = true;
  auto d = decide_step_limit(c, 20);
  CHECK(d.checked);
  CHECK(d.request);
  CHECK(d.reason ==
        "completion check: step limit 20 reached before the stopping rule: "
        "request intervention");
  c.requests = RequestRule::kNever;
  d = decide_step_limit(c, 20);
  CHECK(d.checked);
  CHECK_FALSE(d.request);
  CHECK(d.reason.find("would request; requests: never, stop at the step limit") !=
        std::string::npos);
}

TEST_CASE("the progress check judges the first step only, and only a real move") {
  MetaPolicyConfig c = paper(ThresholdMode::kPosition);
  const FirstStepProgress stuck{0.5, 10.0};           // |p-hat| fell 0.5 mm over a 10 mm move
  CHECK_FALSE(decide_progress(c, 1, stuck).checked);  // off by default
  c.progress_check = true;
  c.progress_min_ratio = 0.5;
  auto d = decide_progress(c, 1, stuck);
  CHECK(d.checked);
  CHECK(d.request);
  CHECK(d.reason ==
        "progress check: |p-hat| fell 0.50 mm over a 10.00 mm move (0.050 < 0.500): request "
        "intervention");
  CHECK_FALSE(decide_progress(c, 1, {6.0, 10.0}).request);  // 0.6: following the prediction
  CHECK(decide_progress(c, 1, {-3.0, 10.0}).request);       // the prediction grew
  CHECK_FALSE(decide_progress(c, 2, stuck).checked);        // t = 1 only
  const auto still = decide_progress(c, 1, {0.1, 0.2});     // the tool barely moved
  CHECK_FALSE(still.checked);
  CHECK_FALSE(still.request);
  CHECK(still.reason.find("moved 0.20 mm: nothing to judge") != std::string::npos);
  CHECK(std::isnan(FirstStepProgress{0.1, 0.2}.ratio()));
  c.requests = RequestRule::kNever;
  d = decide_progress(c, 1, stuck);
  CHECK_FALSE(d.request);
  CHECK(d.reason.find("would request; requests: never") != std::string::npos);
}

TEST_CASE("the view check compares the distance the camera sees removed with the path covered") {
  MetaPolicyConfig c = paper(ThresholdMode::kPosition);
  // 20 mm of a 40 mm prediction covered: half the path; the view went from 10 to 9.5 mm,
  // a twentieth of its distance: a tissue that does not follow the tool.
  const ViewProgress stalled{10.0, 9.5, 20.0, 40.0};
  CHECK(stalled.ratio() == doctest::Approx(0.1));
  CHECK_FALSE(decide_view(c, 1, stalled).checked);  // off by default
  c.view_check = true;
  c.view_min_ratio = 0.5;
  auto d = decide_view(c, 1, stalled);
  CHECK(d.checked);
  CHECK(d.request);
  CHECK(d.reason ==
        "view check: the view went from 10.00 to 9.50 mm over 20.00 mm of a 40.00 mm "
        "prediction (0.100 < 0.500): request intervention");
  CHECK_FALSE(decide_view(c, 2, {10.0, 5.0, 20.0, 40.0}).request);  // following: ratio 1
  CHECK(decide_view(c, 2, {10.0, 11.0, 20.0, 40.0}).request);       // the view moved away
  CHECK_FALSE(decide_view(c, 3, stalled).checked);                  // after view_last_step
  CHECK_FALSE(decide_view(c, 0, stalled).checked);                  // nothing moved yet
  c.view_last_step = 3;
  CHECK(decide_view(c, 3, stalled).request);
}

TEST_CASE("the view check does not judge a view near the goal, a still tool or a bad number") {
  MetaPolicyConfig c = paper(ThresholdMode::kPosition);
  c.view_check = true;
  const auto near = decide_view(c, 1, {2.0, 1.9, 10.0, 12.0});  // within the 3 mm default
  CHECK_FALSE(near.checked);
  CHECK_FALSE(near.request);
  CHECK(near.reason.find("2.00 mm from the goal at t = 0 (< 3.00): nothing to judge") !=
        std::string::npos);
  const auto still = decide_view(c, 1, {10.0, 10.0, 0.2, 40.0});
  CHECK_FALSE(still.checked);
  CHECK(still.reason.find("moved 0.20 mm of a 40.00 mm prediction: nothing to judge") !=
        std::string::npos);
  CHECK(std::isnan(ViewProgress{10.0, 9.0, 10.0, 0.0}.ratio()));
  CHECK(std::isnan(ViewProgress{10.0, std::nan(""), 10.0, 40.0}.ratio()));
  CHECK_FALSE(decide_view(c, 1, {std::nan(""), 9.0, 10.0, 40.0}).checked);
  c.requests = RequestRule::kNever;
  const auto d = decide_view(c, 1, {10.0, 9.5, 20.0, 40.0});
  CHECK(d.checked);
  CHECK_FALSE(d.request);
  CHECK(d.reason.find("would request; requests: never") != std::string::npos);
}

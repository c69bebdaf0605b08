#include "tissueguard/core/meta_policy.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "tissueguard/core/error.h"

namespace tissueguard {

const char* to_string(ThresholdMode mode) {
  switch (mode) {
    case ThresholdMode::kPosition:
      return "position";
    case ThresholdMode::kRotation:
      return "rotation";
    case ThresholdMode::kBoth:
      return "both";
    case ThresholdMode::kEither:
      return "either";
  }
  return "position";
}

ThresholdMode threshold_mode_from_string(const std::string& text) {
  if (text == "position") return ThresholdMode::kPosition;
  if (text == "rotation") return ThresholdMode::kRotation;
  if (text == "both") return ThresholdMode::kBoth;
  if (text == "either") return ThresholdMode::kEither;
  throw ConfigError("threshold mode '" + text + "' is not one of position, rotation, both, either");
}

const char* to_string(CheckSteps steps) {
  switch (steps) {
    case CheckSteps::kFirst:
      return "first";
    case CheckSteps::kEvery:
      return "every";
    case CheckSteps::kList:
      return "list";
    case CheckSteps::kNone:
      return "none";
  }
  return "first";
}

CheckSteps check_steps_from_string(const std::string& text) {
  if (text == "first") return CheckSteps::kFirst;
  if (text == "every") return CheckSteps::kEvery;
  if (text == "list") return CheckSteps::kList;
  if (text == "none") return CheckSteps::kNone;
  throw ConfigError("steps '" + text + "' is not one of first, every, list, none");
}

bool is_checked_step(const MetaPolicyConfig& config, int step) {
  if (step < 1) return false;  // u(0) does not exist
  switch (config.steps) {
    case CheckSteps::kFirst:
      return step == 1;
    case CheckSteps::kEvery:
      return true;
    case CheckSteps::kList:
      return std::find(config.step_list.begin(), config.step_list.end(), step) !=
             config.step_list.end();
    case CheckSteps::kNone:
      return false;
  }
  return false;
}

const char* to_string(RequestRule rule) {
  switch (rule) {
    case RequestRule::kThresholds:
      return "thresholds";
    case RequestRule::kNever:
      return "never";
    case RequestRule::kAlways:
      return "always";
  }
  return "?";
}

RequestRule request_rule_from_string(const std::string& text) {
  if (text == "thresholds") return RequestRule::kThresholds;
  if (text == "never") return RequestRule::kNever;
  if (text == "always") return RequestRule::kAlways;
  throw ConfigError("requests: '" + text + "' is not one of thresholds, never, always");
}

namespace {
// Applies `requests` to a check's own verdict (d.request) and says what follows, in words;
// `go_on` is what happens without a request.
std::string apply_request_rule(const MetaPolicyConfig& config, Decision& d, const char* go_on) {
  const bool by_thresholds = d.request;
  if (config.requests == RequestRule::kNever) d.request = false;
  if (config.requests == RequestRule::kAlways) d.request = true;
  switch (config.requests) {
    case RequestRule::kNever:
      return by_thresholds ? std::string("would request; requests: never, ") + go_on
                           : std::string(go_on) + " (requests: never)";
    case RequestRule::kAlways:
      return "request intervention (requests: always)";
    case RequestRule::kThresholds:
      break;
  }
  return d.request ? "request intervention" : go_on;
}
}  // namespace

Decision decide(const MetaPolicyConfig& config, int step, const std::optional<VarianceSlope>& u) {
  Decision d;
  d.step = step;
  if (!is_checked_step(config, step) || !u) {
    d.reason = "step " + std::to_string(step) + " not checked";
    return d;
  }
  d.checked = true;
  d.position_violated = u->position_mm2 > config.position_threshold_mm2;
  d.rotation_violated = u->rotation_rad > config.rotation_threshold_rad;
  switch (config.mode) {
    case ThresholdMode::kPosition:
      d.request = d.position_violated;
      break;
    case ThresholdMode::kRotation:
      d.request = d.rotation_violated;
      break;
    case ThresholdMode::kBoth:
      d.request = d.position_violated && d.rotation_violated;
      break;
    case ThresholdMode::kEither:
      d.request = d.position_violated || d.rotation_violated;
      break;
  }
  const std::string outcome = apply_request_rule(config, d, "continue");
  char buf[256];
  std::snprintf(buf, sizeof buf, "u_p(%d)=%+.4f mm^2 %s %.4f, u_R(%d)=%+.4f rad %s %.4f [%s]: %s",
                step, u->position_mm2,
                d.position_violated ? ">" : "<=", config.position_threshold_mm2, step,
                u->rotation_rad, d.rotation_violated ? ">" : "<=", config.rotation_threshold_rad,
                to_string(config.mode), outcome.c_str());
  d.reason = buf;
  return d;
}

namespace {
// The completion check's verdict `violated` at `step` with the request rule applied (off:
// not checked); `what` says what was compared, `go_on` what happens without a request.
Decision completion_decision(const MetaPolicyConfig& config, int step, bool violated,
                             const std::string& what, const char* go_on) {
  Decision d;
  d.step = step;
  if (!config.completion_check) {
    d.reason = "no completion check";
    return d;
  }
  d.checked = true;
  d.position_violated = violated;
  d.request = violated;
  d.reason = "completion check: " + what + ": " + apply_request_rule(config, d, go_on);
  return d;
}
}  // namespace

Decision decide_completion(const MetaPolicyConfig& config, int step, double var_position_mm2) {
  // A spread that cannot be measured is no evidence of success.
  const bool violated =
      !std::isfinite(var_position_mm2) || var_position_mm2 > config.completion_threshold_mm2;
  char what[128];
  std::snprintf(what, sizeof what, "Var_p(%d)=%.4f mm^2 %s %.4f", step, var_position_mm2,
                violated ? ">" : "<=", config.completion_threshold_mm2);
  return completion_decision(config, step, violated, what, "stop, goal reached");
}

double FirstStepProgress::ratio() const {
  return moved_mm >= kMinProgressMove_mm ? fell_mm / moved_mm : std::nan("");
}

Decision decide_progress(const MetaPolicyConfig& config, int step, const FirstStepProgress& p) {
  Decision d;
  d.step = step;
  if (!config.progress_check || step != 1) {
    d.reason = "no progress check";
    return d;
  }
  const double r = p.ratio();
  char what[160];
  if (!std::isfinite(r)) {
    std::snprintf(what, sizeof what, "progress check: the tool moved %.2f mm: nothing to judge",
                  p.moved_mm);
    d.reason = what;
    return d;
  }
  d.checked = true;
  d.request = r < config.progress_min_ratio;  // a NaN ratio was handled above
  std::snprintf(what, sizeof what, "|p-hat| fell %.2f mm over a %.2f mm move (%.3f %s %.3f)",
                p.fell_mm, p.moved_mm, r, d.request ? "<" : ">=", config.progress_min_ratio);
  d.reason =
      std::string("progress check: ") + what + ": " + apply_request_rule(config, d, "continue");
  return d;
}

double ViewProgress::ratio() const {
  const bool judgeable = std::isfinite(distance0_mm) && std::isfinite(distance_mm) &&
                         std::isfinite(moved_mm) && std::isfinite(predicted_mm) &&
                         distance0_mm > 0 && predicted_mm > 0 && moved_mm >= kMinProgressMove_mm;
  if (!judgeable) return std::nan("");
  return ((distance0_mm - distance_mm) / distance0_mm) / (moved_mm / predicted_mm);
}

Decision decide_view(const MetaPolicyConfig& config, int step, const ViewProgress& p) {
  Decision d;
  d.step = step;
  if (!config.view_check || step < 1 || step > config.view_last_step) {
    d.reason = "no view check";
    return d;
  }
  char what[200];
  if (!(p.distance0_mm >= config.view_min_distance_mm)) {
    std::snprintf(what, sizeof what,
                  "view check: the view was %.2f mm from the goal at t = 0 (< %.2f): nothing to "
                  "judge",
                  p.distance0_mm, config.view_min_distance_mm);
    d.reason = what;
    return d;
  }
  const double r = p.ratio();
  if (!std::isfinite(r)) {
    std::snprintf(what, sizeof what,
                  "view check: the tool moved %.2f mm of a %.2f mm prediction: nothing to judge",
                  p.moved_mm, p.predicted_mm);
    d.reason = what;
    return d;
  }
  d.checked = true;
  d.request = r < config.view_min_ratio;
  std::snprintf(what, sizeof what,
                "the view went from %.2f to %.2f mm over %.2f mm of a %.2f mm prediction "
                "(%.3f %s %.3f)",
                p.distance0_mm, p.distance_mm, p.moved_mm, p.predicted_mm, r,
                d.request ? "<" : ">=", config.view_min_ratio);
  d.reason = std::string("view check: ") + what + ": " + apply_request_rule(config, d, "continue");
  return d;
}

Decision decide_step_limit(const MetaPolicyConfig& config, int step) {
  // Not converged: nothing says the goal is reached.
  return completion_decision(
      config, step, true,
      "step limit " + std::to_string(step) + " reached before the stopping rule",
      "stop at the step limit");
}

}  // namespace tissueguard

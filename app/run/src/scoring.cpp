#include "tissueguard/run/scoring.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>

namespace tissueguard::run {

using nlohmann::json;

// Whether the trial's request hands over where the loop stopped (the completion check, the
// step limit, or a slope check at that same step) rather than at t = 1 or a later step's
// slope check. A hand-over at step 1 is the same state whichever check made it: the t = 1
// run.
bool handed_over_at_stop(const TrialResult& r) {
  const int k = r.requested_at_step.value_or(1);
  return k != 1 && k == r.alone_steps;
}

// The system outcome: the surgeon run's when requested, the policy alone's otherwise.
void set_system_outcome(TrialResult& r) {
  const bool at_stop = handed_over_at_stop(r);
  const std::optional<bool>& ok = at_stop ? r.stop_surgeon_success : r.surgeon_success;
  const std::optional<double>& mm = at_stop ? r.stop_surgeon_distance_mm : r.surgeon_distance_mm;
  const bool surgeon = r.requested && ok;
  r.system_success = surgeon ? *ok : r.alone_success;
  r.system_distance_mm = surgeon && mm ? *mm : r.alone_distance_mm;
}

// Whether the trial has the surgeon run its request needs (none needed when unrequested).
bool has_surgeon_run(const TrialResult& r) {
  if (!r.requested) return true;
  if (handed_over_at_stop(r)) return r.stop_surgeon_success.has_value();
  return r.surgeon_success.has_value() && r.surgeon_handover_step == r.requested_at_step;
}

std::optional<int> request_step(const TrialResult& r, const MetaPolicyConfig& meta) {
  // The slope check at every step it is made at, in the loop's order: u(1) exists when the
  // run got past t = 1 (the paper's check); u(t) of later steps when they were recorded.
  std::vector<VarianceSlope> u;
  if (r.u1_position_mm2 && r.u1_rotation_rad) {
    u.push_back({*r.u1_position_mm2, *r.u1_rotation_rad});
    for (std::size_t i = 1; i < r.slopes_position_mm2.size() && i < r.slopes_rotation_rad.size();
         ++i)
      u.push_back({r.slopes_position_mm2[i], r.slopes_rotation_rad[i]});
  }
  // The progress check is made with the slope check of t = 1 (the record keeps the ratio;
  // over a unit move it is the fall).
  const bool progress_fails =
      r.progress1 && decide_progress(meta, 1, FirstStepProgress{*r.progress1, 1.0}).request;
  // The view check after the slope check of its step (the record keeps the ratio; over a
  // unit path and distance it is the share removed).
  auto view_fails = [&](int t) {
    const std::optional<double>& ratio = t == 1 ? r.view_progress1 : r.view_progress2;
    if (!ratio || !r.view_distance0_mm) return false;
    const double d0 = *r.view_distance0_mm;
    return decide_view(meta, t, ViewProgress{d0, d0 * (1 - *ratio), 1.0, 1.0}).request;
  };
  const std::size_t last = std::max<std::size_t>(u.size(), r.view_progress2 ? 2 : 1);
  for (std::size_t i = 0; i < last; ++i) {
    const int t = static_cast<int>(i) + 1;
    if (i < u.size() && decide(meta, t, u[i]).request) return t;
    if (t <= 2 && view_fails(t)) return t;
    if (t == 1 && progress_fails) return 1;
  }
  // The completion check is made where the loop stopped on its rule.
  if (meta.completion_check && r.alone_converged &&
      decide_completion(meta, r.alone_steps, r.var_final_position_mm2.value_or(NAN)).request)
    return r.alone_steps;
  if (r.alone_step_limited && decide_step_limit(meta, r.alone_steps).request) return r.alone_steps;
  return std::nullopt;
}

Confusion confusion_for(const std::vector<TrialResult>& results, const MetaPolicyConfig& meta) {
  Confusion c;
  for (const auto& r : results) {
    if (!r.detection_trial()) continue;
    // A supervised protocol trial asked (or not) live, on the robot: that is its request;
    // a simulated trial's is read from its alone run, for any meta-policy.
    const bool req = r.phase == "supervised" ? r.requested : request_step(r, meta).has_value();
    const bool needed = !r.alone_success;
    if (req && needed)
      ++c.tp;
    else if (req && !needed)
      ++c.fp;
    else if (!req && needed)
      ++c.fn;
    else
      ++c.tn;
  }
  return c;
}

json interval_json(const Interval& i) {
  return std::isfinite(i.lo) && std::isfinite(i.hi) ? json::array({i.lo, i.hi}) : json(nullptr);
}

std::vector<ScoredTrial> scored_trials(const std::vector<TrialResult>& rs, bool position,
                                       bool slope) {
  std::vector<ScoredTrial> out;
  for (const auto& r : rs) {
    auto v = slope ? (position ? r.u1_position_mm2 : r.u1_rotation_rad)
                   : (position ? r.var0_position_mm2 : r.var0_rotation_rad);
    if (v) out.push_back({*v, !r.alone_success});
  }
  return out;
}

namespace {

// The completion check's score: Var_p at the stopping step, of the trials that stopped on
// the rule (the others never reach the check).
std::vector<ScoredTrial> scored_final(const std::vector<TrialResult>& rs) {
  std::vector<ScoredTrial> out;
  for (const auto& r : rs)
    if (r.alone_converged && r.var_final_position_mm2)
      out.push_back({*r.var_final_position_mm2, !r.alone_success});
  return out;
}

// The progress check's score: the first step's shortfall, -progress1 (higher: the
// prediction followed the tool less), of the trials that got to t = 1 and moved.
std::vector<ScoredTrial> scored_progress(const std::vector<TrialResult>& rs) {
  std::vector<ScoredTrial> out;
  for (const auto& r : rs)
    if (r.progress1) out.push_back({-*r.progress1, !r.alone_success});
  return out;
}

// The view check's score at step t: the shortfall -view_progress(t) (higher: the view
// closed less of its distance than the tool covered of the predicted path), of the trials
// it judges (a view at least `min_distance_mm` from the goal at t = 0).
std::vector<ScoredTrial> scored_view(const std::vector<TrialResult>& rs, int t,
                                     double min_distance_mm) {
  std::vector<ScoredTrial> out;
  for (const auto& r : rs) {
    const std::optional<double>& v = t == 1 ? r.view_progress1 : r.view_progress2;
    if (v && r.view_distance0_mm && *r.view_distance0_mm >= min_distance_mm)
      out.push_back({-*v, !r.alone_success});
  }
  return out;
}

// The success test before the full-resolution measure: 256-point samples against 4 mm.
constexpr double kOldSampledThresholdMm = 4.0;

double rate(int k, std::size_t n) {
  return n == 0 ? NAN : static_cast<double>(k) / static_cast<double>(n);
}

}  // namespace

std::vector<double> position_variances(const TrialResult& r) {
  std::vector<double> v;
  if (!r.var0_position_mm2) return v;
  v.push_back(*r.var0_position_mm2);
  if (!r.slopes_position_mm2.empty())
    for (double u : r.slopes_position_mm2) v.push_back(v.back() + u);
  else if (r.u1_position_mm2)
    v.push_back(v.back() + *r.u1_position_mm2);
  return v;
}

std::optional<double> variance_ls_slope(const TrialResult& r, int k) {
  const std::vector<double> v = position_variances(r);
  if (k < 1 || v.size() < static_cast<std::size_t>(k) + 1) return std::nullopt;
  const double mean_t = k / 2.0;
  double num = 0, den = 0;
  for (int t = 0; t <= k; ++t) {
    num += (t - mean_t) * v[static_cast<std::size_t>(t)];
    den += (t - mean_t) * (t - mean_t);
  }
  return num / den;
}

std::optional<double> normalised_slope(const TrialResult& r, int t) {
  const std::vector<double> v = position_variances(r);
  if (t < 1 || v.size() < static_cast<std::size_t>(t) + 1) return std::nullopt;
  const double before = v[static_cast<std::size_t>(t) - 1];
  if (!(before > 0)) return std::nullopt;
  return (v[static_cast<std::size_t>(t)] - before) / before;
}

namespace {
// A score of each trial that has one, against the camera's label (the policy alone failed).
std::vector<ScoredTrial> scored_by(
    const std::vector<TrialResult>& rs,
    const std::function<std::optional<double>(const TrialResult&)>& f) {
  std::vector<ScoredTrial> out;
  for (const auto& r : rs)
    if (const auto v = f(r); v && std::isfinite(*v)) out.push_back({*v, !r.alone_success});
  return out;
}
}  // namespace

json auroc_json(const std::vector<TrialResult>& rs) {
  auto finite = [](double a) { return std::isfinite(a) ? json(a) : json(nullptr); };
  json a;
  for (bool position : {true, false}) {
    const std::string comp = position ? "position" : "rotation";
    for (bool is_slope : {true, false}) {
      const auto sample = scored_trials(rs, position, is_slope);
      const std::string key = is_slope ? "slope_u1" : "raw_var0";
      a[comp][key] = finite(roc_auc(sample));
      a[comp][key + "_ci95"] = interval_json(roc_auc_interval(sample));
    }
  }
  const auto final_spread = scored_final(rs);
  a["position"]["var_final"] = finite(roc_auc(final_spread));
  a["position"]["var_final_ci95"] = interval_json(roc_auc_interval(final_spread));
  const auto progress = scored_progress(rs);
  a["position"]["progress1"] = finite(roc_auc(progress));
  a["position"]["progress1_ci95"] = interval_json(roc_auc_interval(progress));
  const double min_distance = MetaPolicyConfig{}.view_min_distance_mm;
  for (int t : {1, 2}) {
    const auto view = scored_view(rs, t, min_distance);
    const std::string key = "view_progress" + std::to_string(t);
    a["position"][key] = finite(roc_auc(view));
    a["position"][key + "_ci95"] = interval_json(roc_auc_interval(view));
  }
  // Offline estimators of the slope, never in the loop: over more steps (less noise), and
  // relative to the spread it starts from (the level of the spread carries the signal).
  const std::pair<const char*, std::function<std::optional<double>(const TrialResult&)>>
      estimators[] = {
          {"slope_ls2", [](const TrialResult& r) { return variance_ls_slope(r, 2); }},
          {"slope_ls3", [](const TrialResult& r) { return variance_ls_slope(r, 3); }},
          {"slope_u1_normalised", [](const TrialResult& r) { return normalised_slope(r, 1); }},
          {"slope_u2_normalised", [](const TrialResult& r) { return normalised_slope(r, 2); }}};
  for (const auto& [key, f] : estimators) {
    const auto sample = scored_by(rs, f);
    a["position"][key] = finite(roc_auc(sample));
    a["position"][std::string(key) + "_ci95"] = interval_json(roc_auc_interval(sample));
  }
  // Trivial scores beside the detectors: an uncertainty score is useful only where it beats
  // them. Steps taken is known only at the end; the raw variance after the first step is
  // what u(1) is made of; random ranks at 0.5 by construction.
  std::vector<ScoredTrial> steps, var1, view0;
  for (const auto& r : rs) {
    steps.push_back({static_cast<double>(r.alone_steps), !r.alone_success});
    if (r.view_distance0_mm) view0.push_back({*r.view_distance0_mm, !r.alone_success});
    if (r.var0_position_mm2 && r.u1_position_mm2)
      var1.push_back({*r.var0_position_mm2 + *r.u1_position_mm2, !r.alone_success});
  }
  a["baselines"] = {{"steps_taken", finite(roc_auc(steps))},
                    {"steps_taken_ci95", interval_json(roc_auc_interval(steps))},
                    {"raw_var1_position", finite(roc_auc(var1))},
                    {"raw_var1_position_ci95", interval_json(roc_auc_interval(var1))},
                    {"view_distance0", finite(roc_auc(view0))},
                    {"view_distance0_ci95", interval_json(roc_auc_interval(view0))},
                    {"random", 0.5}};
  a["trials"] = rs.size();
  return a;
}

json spread_json(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return {{"n", 0}};
  std::sort(v.begin(), v.end());
  auto q = [&v](double p) {
    const double k = p * static_cast<double>(v.size() - 1);
    const auto i = static_cast<std::size_t>(k);
    const double f = k - static_cast<double>(i);
    return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
  };
  return {
      {"n", v.size()}, {"median", q(0.5)}, {"p95", q(0.95)}, {"min", v.front()}, {"max", v.back()}};
}

json group_stats_json(const std::string& name, const std::vector<const TrialResult*>& sel,
                      double threshold_mm) {
  int ok = 0, torn = 0, node_ok = 0, old_ok = 0, converged = 0;
  std::size_t node_n = 0, old_n = 0;
  std::vector<double> full, sampled, node;
  for (const TrialResult* r : sel) {
    ok += r->alone_success ? 1 : 0;
    torn += r->alone_torn ? 1 : 0;
    converged += r->alone_converged ? 1 : 0;
    full.push_back(r->alone_distance_mm);
    if (r->alone_node_distance_mm) {
      ++node_n;
      node_ok += (!r->alone_torn && *r->alone_node_distance_mm < threshold_mm) ? 1 : 0;
      node.push_back(*r->alone_node_distance_mm);
    }
    if (r->alone_distance_sampled_mm) {
      ++old_n;
      old_ok += (!r->alone_torn && *r->alone_distance_sampled_mm < kOldSampledThresholdMm) ? 1 : 0;
      sampled.push_back(*r->alone_distance_sampled_mm);
    }
  }
  return {{"group", name},
          {"kind", sel.front()->kind},
          {"trials", sel.size()},
          {"alone_successes", ok},
          {"alone_success_rate", rate(ok, sel.size())},
          {"alone_success_ci95", interval_json(wilson_interval(ok, static_cast<int>(sel.size())))},
          {"torn", torn},
          {"converged_before_step_limit", converged},
          {"node_success_rate", node_n ? json(rate(node_ok, node_n)) : json(nullptr)},
          {"old_measure_success_rate", old_n ? json(rate(old_ok, old_n)) : json(nullptr)},
          {"final_distance_mm", spread_json(full)},
          {"final_distance_sampled_mm", spread_json(sampled)},
          {"final_node_distance_mm", spread_json(node)}};
}

json floor_json(const std::vector<TrialResult>& results) {
  std::vector<double> cam, cam_s, sur, sur_s, sur_n;
  for (const auto& r : results) {
    if (r.kind == "mc_dropout" || r.kind == "repeat") continue;  // the same worlds again
    if (r.camera_floor_mm) cam.push_back(*r.camera_floor_mm);
    if (r.camera_floor_sampled_mm) cam_s.push_back(*r.camera_floor_sampled_mm);
    if (r.surgeon_handover_step.value_or(1) != 1) continue;  // handed over later: no floor
    if (r.surgeon_distance_mm) sur.push_back(*r.surgeon_distance_mm);
    if (r.surgeon_distance_sampled_mm) sur_s.push_back(*r.surgeon_distance_sampled_mm);
    if (r.surgeon_node_distance_mm) sur_n.push_back(*r.surgeon_node_distance_mm);
  }
  return {{"camera_noise_mm", spread_json(cam)},
          {"camera_noise_sampled_mm", spread_json(cam_s)},
          {"surgeon_mm", spread_json(sur)},
          {"surgeon_sampled_mm", spread_json(sur_s)},
          {"surgeon_node_mm", spread_json(sur_n)}};
}

json failure_hand_overs_json(const std::vector<TrialResult>& rs) {
  int failures = 0, first = 0, later = 0, at_stop = 0, at_limit = 0, missed = 0;
  std::vector<double> steps;
  for (const auto& r : rs) {
    if (r.alone_success) continue;
    ++failures;
    if (!r.requested || !r.requested_at_step) {
      ++missed;
      continue;
    }
    const int step = *r.requested_at_step;
    steps.push_back(step);
    if (step == 1)
      ++first;
    else if (step != r.alone_steps)
      ++later;  // a later step's slope check (servo.meta_policy.steps), before the stop
    else if (r.alone_step_limited)
      ++at_limit;
    else
      ++at_stop;
  }
  const json median = spread_json(steps).value("median", json(nullptr));
  return {{"failures", failures},         {"at_first_step", first},    {"at_later_step", later},
          {"at_stop", at_stop},           {"at_step_limit", at_limit}, {"missed", missed},
          {"median_request_step", median}};
}

namespace {
// The node-judged outcome of the system when hand-overs after step `deadline` do not count:
// the surgeon run's nodes where it took over in time, the policy alone's otherwise.
std::optional<bool> node_system_success(const TrialResult& r, int deadline) {
  const std::optional<bool> alone = node_success(r);
  if (!alone) return std::nullopt;
  if (!r.requested || !r.requested_at_step || *r.requested_at_step > deadline) return alone;
  const std::optional<double>& nodes =
      handed_over_at_stop(r) ? r.stop_surgeon_node_distance_mm : r.surgeon_node_distance_mm;
  if (!nodes) return alone;  // no surgeon run of that hand-over: the arm's outcome
  return *nodes <= kClearSuccessNodeMm;
}
}  // namespace

namespace {
// The class's trial at its median node distance (the lower of the middle two for an even
// count; torn trials sort by where their nodes ended): what the class looks like, with its
// alone run's final view. Null for an empty class.
json representative(std::vector<const TrialResult*> sel) {
  if (sel.empty()) return nullptr;
  // A tear without a node distance sorts last: its nodes are nowhere near the goal.
  auto nodes = [](const TrialResult* r) { return r->alone_node_distance_mm.value_or(INFINITY); };
  std::stable_sort(sel.begin(), sel.end(), [&nodes](const TrialResult* a, const TrialResult* b) {
    return nodes(a) < nodes(b);
  });
  const TrialResult& r = *sel[(sel.size() - 1) / 2];
  const bool camera = std::isfinite(r.alone_distance_mm);
  return {{"group", r.group},
          {"seed", r.seed},
          {"node_distance_mm",
           r.alone_node_distance_mm ? json(*r.alone_node_distance_mm) : json(nullptr)},
          {"camera_distance_mm", camera ? json(r.alone_distance_mm) : json(nullptr)},
          {"torn", r.alone_torn},
          {"picture", r.run_dir.empty() ? json(nullptr) : json(r.run_dir + "/alone/final.png")}};
}
}  // namespace

json severity_json(const std::vector<TrialResult>& rs) {
  int max_steps = 1;
  for (const auto& r : rs) max_steps = std::max(max_steps, r.alone_steps);
  struct Class {
    int trials{0}, camera_success{0}, by_step_1{0}, by_step_2{0}, handed_over{0};
  };
  Class classes[3];
  std::vector<const TrialResult*> members[3];
  int known = 0, unknown = 0;
  for (const auto& r : rs) {
    const Severity sev = severity(r);
    if (sev == Severity::kUnknown) {
      ++unknown;
      continue;
    }
    ++known;
    members[static_cast<int>(sev) - 1].push_back(&r);
    Class& c = classes[static_cast<int>(sev) - 1];
    ++c.trials;
    c.camera_success += r.alone_success ? 1 : 0;
    if (!r.requested || !r.requested_at_step) continue;
    ++c.handed_over;
    c.by_step_1 += *r.requested_at_step <= 1 ? 1 : 0;
    c.by_step_2 += *r.requested_at_step <= 2 ? 1 : 0;
  }
  if (known == 0) return nullptr;
  json out = {{"rule",
               {{"clear_success_node_mm", kClearSuccessNodeMm},
                {"gross_failure_node_mm", kGrossFailureNodeMm}}},
              {"trials", known},
              {"without_ground_truth", unknown}};
  for (Severity sev : {Severity::kClearSuccess, Severity::kNearMiss, Severity::kGrossFailure}) {
    const Class& c = classes[static_cast<int>(sev) - 1];
    out["classes"][to_string(sev)] = {
        {"trials", c.trials},
        {"camera_success", c.camera_success},
        {"handed_over_by_step_1", c.by_step_1},
        {"handed_over_by_step_2", c.by_step_2},
        {"handed_over", c.handed_over},
        {"by_step_2_rate", c.trials ? json(rate(c.by_step_2, c.trials)) : json(nullptr)},
        {"representative", representative(members[static_cast<int>(sev) - 1])}};
  }
  int ok = 0;
  for (const auto& r : rs)
    if (const auto s = node_system_success(r, max_steps)) ok += *s ? 1 : 0;
  out["node_system_success"] = rate(ok, static_cast<std::size_t>(known));
  out["node_system_success_ci95"] = interval_json(wilson_interval(ok, known));
  // The paper's autonomy, TN / (TN + FP), with "not needed" judged on the nodes: the clear
  // successes left to the robot.
  const Class& clear = classes[static_cast<int>(Severity::kClearSuccess) - 1];
  out["autonomy"] =
      clear.trials
          ? json(rate(clear.trials - clear.handed_over, static_cast<std::size_t>(clear.trials)))
          : json(nullptr);
  json deadline = json::array();
  for (int k = 1; k <= max_steps; ++k) {
    int in_time = 0;
    for (const auto& r : rs)
      if (const auto s = node_system_success(r, k)) in_time += *s ? 1 : 0;
    deadline.push_back(
        {{"by_step", k}, {"node_system_success", rate(in_time, static_cast<std::size_t>(known))}});
  }
  out["deadline"] = deadline;
  return out;
}

std::vector<std::optional<double>> detection_goal_values(const json& severity) {
  std::vector<std::optional<double>> v(kDetectionGoalCount);
  if (!severity.is_object()) return v;
  const json& gross = severity["classes"]["gross_failure"];
  const json& clear = severity["classes"]["clear_success"];
  auto share = [](const json& c, const char* key) -> std::optional<double> {
    const int n = c["trials"].get<int>();
    if (n == 0) return std::nullopt;
    return static_cast<double>(c[key].get<int>()) / n;
  };
  v[0] = share(gross, "handed_over_by_step_2");
  v[1] = share(clear, "handed_over_by_step_2");
  if (severity["node_system_success"].is_number())
    v[2] = severity["node_system_success"].get<double>();
  if (severity["autonomy"].is_number()) v[3] = severity["autonomy"].get<double>();
  return v;
}

bool detection_goal_met(const DetectionGoal& g, double value) {
  return g.at_least ? value >= g.goal : value <= g.goal;
}

json lead_time_json(const std::vector<TrialResult>& rs) {
  int gross = 0, known = 0, not_recorded = 0, with_step = 0, before = 0, at = 0, after = 0,
      not_requested = 0, without_step = 0, without_step_requested = 0, misfired = 0;
  std::vector<double> leads;
  json trials = json::array();
  for (const auto& r : rs) {
    const Severity sev = severity(r);
    if (sev == Severity::kUnknown) continue;
    ++known;
    if (sev != Severity::kGrossFailure) {
      misfired += r.irreversible_step ? 1 : 0;
      continue;
    }
    ++gross;
    const bool asked = r.requested && r.requested_at_step.has_value();
    const int req = asked ? *r.requested_at_step : 0;
    json row = {{"group", r.group},
                {"seed", r.seed},
                {"irreversible_step", nullptr},
                {"requested_at_step", asked ? json(req) : json(nullptr)},
                {"lead_steps", nullptr},
                {"recorded", r.irreversible_recorded}};
    if (!r.irreversible_recorded) {
      ++not_recorded;
    } else if (!r.irreversible_step) {
      ++without_step;
      without_step_requested += asked ? 1 : 0;
    } else {
      ++with_step;
      const int irr = *r.irreversible_step;
      row["irreversible_step"] = irr;
      if (!asked) {
        ++not_requested;
      } else {
        const int lead = irr - req;
        row["lead_steps"] = lead;
        leads.push_back(lead);
        (lead > 0 ? before : lead == 0 ? at : after) += 1;
      }
    }
    trials.push_back(row);
  }
  if (known == 0) return nullptr;
  return {{"rule",
           {{"rise_mm", kIrreversibleRiseMm},
            {"gross_failure_node_mm", kGrossFailureNodeMm},
            {"what",
             "the first step the tissue tore, or whose surface-node distance is beyond "
             "gross_failure_node_mm and more than rise_mm above the least of the steps before "
             "it; lead = irreversible step - request step"}}},
          {"gross_failures", gross},
          {"not_recorded", not_recorded},
          {"with_irreversible_step", with_step},
          {"requested_before", before},
          {"requested_at", at},
          {"requested_after", after},
          {"not_requested", not_requested},
          {"without_irreversible_step", without_step},
          {"without_irreversible_step_requested", without_step_requested},
          {"other_classes_with_irreversible_step", misfired},
          {"lead_steps", spread_json(leads)},
          {"trials", trials}};
}

namespace {

// Whether trial `r` is a failure for a label: the gross failures against every other trial
// with ground truth, or the camera's failures against its successes (none: not labelled).
std::optional<bool> failed_for(const TrialResult& r, bool gross) {
  if (!gross) return !r.alone_success;
  const Severity s = severity(r);
  if (s == Severity::kUnknown) return std::nullopt;
  return s == Severity::kGrossFailure;
}

// The AUROC difference of score a over score b on the trials both score (DeLong's paired
// variance: the covariance of the two scores' placement values), with its 95 % interval.
struct PairedDifference {
  double difference{NAN};
  Interval ci{NAN, NAN};
};
PairedDifference paired_difference(const std::vector<std::array<double, 2>>& scores,
                                   const std::vector<bool>& failed) {
  std::vector<std::array<double, 2>> pos, neg;
  for (std::size_t i = 0; i < scores.size(); ++i) (failed[i] ? pos : neg).push_back(scores[i]);
  PairedDifference out;
  if (pos.size() < 2 || neg.size() < 2) return out;
  auto psi = [](double x, double y) { return x > y ? 1.0 : x == y ? 0.5 : 0.0; };
  const std::size_t m = pos.size(), n = neg.size();
  std::vector<std::array<double, 2>> v10(m, {0, 0}), v01(n, {0, 0});
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = 0; j < n; ++j)
      for (std::size_t c = 0; c < 2; ++c) {
        const double p = psi(pos[i][c], neg[j][c]);
        v10[i][c] += p / static_cast<double>(n);
        v01[j][c] += p / static_cast<double>(m);
      }
  // The variance of the per-trial difference of placement values, over each class.
  auto var_of_difference = [](const std::vector<std::array<double, 2>>& v) {
    double mean = 0;
    for (const auto& x : v) mean += x[0] - x[1];
    mean /= static_cast<double>(v.size());
    double ss = 0;
    for (const auto& x : v) ss += (x[0] - x[1] - mean) * (x[0] - x[1] - mean);
    return ss / static_cast<double>(v.size() - 1);
  };
  double auc_a = 0, auc_b = 0;
  for (const auto& x : v10) auc_a += x[0], auc_b += x[1];
  out.difference = (auc_a - auc_b) / static_cast<double>(m);
  const double se = std::sqrt(var_of_difference(v10) / static_cast<double>(m) +
                              var_of_difference(v01) / static_cast<double>(n));
  out.ci = {out.difference - 1.96 * se, out.difference + 1.96 * se};
  return out;
}

struct Lever {
  const char* name;
  const char* what;
  std::optional<int> known_at;  ///< the step it is known at; none: only at the end
  bool trivial;
  std::function<std::optional<double>(const TrialResult&)> score;
};

std::vector<Lever> levers() {
  using R = const TrialResult&;
  using O = std::optional<double>;
  const double min_view = MetaPolicyConfig{}.view_min_distance_mm;
  auto view = [min_view](R r, int t) -> O {
    const std::optional<double>& v = t == 1 ? r.view_progress1 : r.view_progress2;
    if (!v || !r.view_distance0_mm || *r.view_distance0_mm < min_view) return std::nullopt;
    return -*v;
  };
  return {
      {"u_p1", "u_p(1), the paper's slope [mm²/step]", 1, false,
       [](R r) { return r.u1_position_mm2; }},
      {"slope_ls2", "least-squares slope of Var_p over t = 0..2", 2, false,
       [](R r) { return variance_ls_slope(r, 2); }},
      {"slope_ls3", "least-squares slope of Var_p over t = 0..3", 3, false,
       [](R r) { return variance_ls_slope(r, 3); }},
      {"u_p1_over_var0", "u_p(1) / Var_p(0)", 1, false, [](R r) { return normalised_slope(r, 1); }},
      {"u_p2_over_var1", "u_p(2) / Var_p(1)", 2, false, [](R r) { return normalised_slope(r, 2); }},
      {"var0_position", "raw Var_p(0)", 0, false, [](R r) { return r.var0_position_mm2; }},
      {"var1_position", "raw Var_p(1)", 1, false,
       [](R r) -> O {
         const std::vector<double> v = position_variances(r);
         return v.size() > 1 ? O(v[1]) : std::nullopt;
       }},
      {"p_hat0_norm", "‖p̂(0)‖, the predicted distance to the goal at t = 0", 0, false,
       [](R r) { return r.p_hat0_mm; }},
      {"progress1_shortfall", "the first step's shortfall, −progress ratio", 1, false,
       [](R r) -> O { return r.progress1 ? O(-*r.progress1) : std::nullopt; }},
      {"view_shortfall1", "the view check's shortfall at t = 1", 1, false,
       [view](R r) { return view(r, 1); }},
      {"view_shortfall2", "the view check's shortfall at t = 2", 2, false,
       [view](R r) { return view(r, 2); }},
      {"steps_taken", "steps taken (known only at the end)", std::nullopt, true,
       [](R r) -> O { return static_cast<double>(r.alone_steps); }},
      {"view_distance0", "view-goal distance at t = 0", 0, true,
       [](R r) { return r.view_distance0_mm; }},
      {"random", "random (every trial the same score)", 0, true, [](R) -> O { return 0.0; }},
  };
}

}  // namespace

json levers_json(const std::vector<TrialResult>& rs) {
  const std::vector<Lever> ls = levers();
  // Each lever's AUROC per label, kept to pick the best trivial baseline by step.
  std::map<std::string, double> auc[2];
  json rows = json::array();
  for (const Lever& l : ls) {
    json row = {{"score", l.name},
                {"what", l.what},
                {"known_at_step", l.known_at ? json(*l.known_at) : json(nullptr)},
                {"trivial", l.trivial}};
    for (bool gross : {true, false}) {
      std::vector<ScoredTrial> sample;
      for (const auto& r : rs) {
        const auto f = failed_for(r, gross);
        const auto v = l.score(r);
        if (f && v && std::isfinite(*v)) sample.push_back({*v, *f});
      }
      int failures = 0;
      for (const auto& t : sample) failures += t.failed ? 1 : 0;
      const double a = roc_auc(sample);
      auc[gross ? 0 : 1][l.name] = a;
      row[gross ? "gross" : "camera"] = {{"trials", sample.size()},
                                         {"failures", failures},
                                         {"auroc", std::isfinite(a) ? json(a) : json(nullptr)},
                                         {"auroc_ci95", interval_json(roc_auc_interval(sample))}};
    }
    rows.push_back(row);
  }
  // Against the best trivial score known by the same step.
  for (std::size_t i = 0; i < ls.size(); ++i) {
    const Lever& l = ls[i];
    if (l.trivial || !l.known_at) continue;
    for (bool gross : {true, false}) {
      const Lever* best = nullptr;
      for (const Lever& b : ls) {
        if (!b.trivial || !b.known_at || *b.known_at > *l.known_at) continue;
        const double ab = auc[gross ? 0 : 1][b.name];
        if (std::isfinite(ab) && (!best || ab > auc[gross ? 0 : 1][best->name])) best = &b;
      }
      json& cell = rows[i][gross ? "gross" : "camera"];
      if (!best) {
        cell["baseline"] = nullptr;
        cell["difference"] = nullptr;
        cell["difference_ci95"] = nullptr;
        cell["beats_baseline"] = false;
        continue;
      }
      std::vector<std::array<double, 2>> both;
      std::vector<bool> failed;
      for (const auto& r : rs) {
        const auto f = failed_for(r, gross);
        const auto a = l.score(r), b = best->score(r);
        if (f && a && b && std::isfinite(*a) && std::isfinite(*b)) {
          both.push_back({*a, *b});
          failed.push_back(*f);
        }
      }
      const PairedDifference d = paired_difference(both, failed);
      cell["baseline"] = best->name;
      cell["difference"] = std::isfinite(d.difference) ? json(d.difference) : json(nullptr);
      cell["difference_ci95"] = interval_json(d.ci);
      cell["beats_baseline"] = std::isfinite(d.ci.lo) && d.ci.lo > 0;
    }
  }
  return {{"rule",
           "AUROC [DeLong 95 %] against the gross failures (every other trial with ground truth "
           "the negatives) and against the camera's failures; beats_baseline: the paired DeLong "
           "interval of the AUROC difference to the best trivial score known by the same step "
           "lies above zero"},
          {"levers", rows}};
}

json detection_by_policy_json(const std::vector<TrialResult>& results) {
  std::vector<std::string> groups;  // the comparison's groups, as its runs name them
  std::vector<double> rates;        // in the order they appear
  for (const auto& r : results) {
    if (r.kind != "mc_dropout" || !r.mc_rate) continue;
    if (std::find(groups.begin(), groups.end(), r.mc_of_group) == groups.end())
      groups.push_back(r.mc_of_group);
    if (std::find(rates.begin(), rates.end(), *r.mc_rate) == rates.end())
      rates.push_back(*r.mc_rate);
  }
  json out = json::array();
  if (rates.empty()) return out;
  auto in_groups = [&](const std::string& g) {
    return std::find(groups.begin(), groups.end(), g) != groups.end();
  };
  auto row = [&](const char* policy, std::optional<double> rate,
                 const std::vector<TrialResult>& rs) {
    int failures = 0;
    for (const auto& r : rs) failures += r.alone_success ? 0 : 1;
    return json{{"policy", policy},
                {"rate", rate ? json(*rate) : json(nullptr)},
                {"trials", rs.size()},
                {"failures", failures},
                {"auroc", auroc_json(rs)}};
  };
  std::vector<TrialResult> ensemble;
  for (const auto& r : results)
    if (r.kind == "ensemble" && in_groups(r.group)) ensemble.push_back(r);
  out.push_back(row("ensemble", std::nullopt, ensemble));
  for (double rate : rates) {
    std::vector<TrialResult> mc;
    for (const auto& r : results)
      if (r.kind == "mc_dropout" && r.mc_rate == rate) mc.push_back(r);
    out.push_back(row("mc_dropout", rate, mc));
  }
  return out;
}

json detector_noise_json(const std::vector<TrialResult>& results) {
  // Each world: its draws (the trial, kind ensemble, and its repeats), keyed by group + seed.
  std::map<std::pair<std::string, long>, std::vector<const TrialResult*>> worlds;
  bool repeats = false;
  for (const auto& r : results) {
    if (r.kind != "ensemble" && r.kind != "repeat") continue;
    repeats = repeats || r.kind == "repeat";
    worlds[{r.group, r.seed}].push_back(&r);
  }
  if (!repeats) return nullptr;
  struct Metric {
    const char* name;
    std::function<std::optional<double>(const TrialResult&)> of;
  };
  const std::vector<Metric> metrics = {
      {"var0_position_mm2", [](const TrialResult& r) { return r.var0_position_mm2; }},
      {"var1_position_mm2",
       [](const TrialResult& r) -> std::optional<double> {
         if (!r.var0_position_mm2 || !r.u1_position_mm2) return std::nullopt;
         return *r.var0_position_mm2 + *r.u1_position_mm2;
       }},
      {"u1_position_mm2", [](const TrialResult& r) { return r.u1_position_mm2; }},
      {"var0_rotation_rad", [](const TrialResult& r) { return r.var0_rotation_rad; }},
      {"u1_rotation_rad", [](const TrialResult& r) { return r.u1_rotation_rad; }},
      // The view check's scores: the camera's own progress, no spread of the members.
      {"view_progress1", [](const TrialResult& r) { return r.view_progress1; }},
      {"view_progress2", [](const TrialResult& r) { return r.view_progress2; }},
      {"alone_distance_mm",
       [](const TrialResult& r) -> std::optional<double> {
         if (!std::isfinite(r.alone_distance_mm)) return std::nullopt;
         return r.alone_distance_mm;
       }},
  };
  int used = 0, disagree = 0, draws = 0;
  for (const auto& [key, ds] : worlds) {
    if (ds.size() < 2) continue;
    ++used;
    draws += static_cast<int>(ds.size());
    bool any_ok = false, any_fail = false;
    for (const TrialResult* r : ds) (r->alone_success ? any_ok : any_fail) = true;
    disagree += any_ok && any_fail ? 1 : 0;
  }
  json out = {{"worlds", used},
              {"draws", draws},
              {"outcome_disagreements", disagree},
              {"rule",
               "within: pooled standard deviation of a world's draws (camera noise and sampling "
               "only); between: mean over failed worlds minus mean over finished worlds of the "
               "per-world means (outcome of the world's first draw); snr = |between| / within"}};
  json per = json::object();
  for (const Metric& m : metrics) {
    double ss = 0;
    int dof = 0;
    std::vector<double> ok_means, fail_means;
    for (const auto& [key, ds] : worlds) {
      if (ds.size() < 2) continue;
      std::vector<double> v;
      for (const TrialResult* r : ds)
        if (auto x = m.of(*r); x && std::isfinite(*x)) v.push_back(*x);
      if (v.size() < 2) continue;
      double mean = 0;
      for (double x : v) mean += x;
      mean /= static_cast<double>(v.size());
      for (double x : v) ss += (x - mean) * (x - mean);
      dof += static_cast<int>(v.size()) - 1;
      const TrialResult* first = ds.front();
      for (const TrialResult* r : ds)
        if (r->noise_draw == 0) first = r;
      (first->alone_success ? ok_means : fail_means).push_back(mean);
    }
    auto avg = [](const std::vector<double>& v) {
      double s = 0;
      for (double x : v) s += x;
      return v.empty() ? NAN : s / static_cast<double>(v.size());
    };
    const double within = dof > 0 ? std::sqrt(ss / dof) : NAN;
    const double between = avg(fail_means) - avg(ok_means);
    auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    per[m.name] = {{"within_world_sd", num(within)},
                   {"between_outcomes", num(between)},
                   {"snr", num(std::abs(between) / within)},
                   {"finished_worlds", ok_means.size()},
                   {"failed_worlds", fail_means.size()}};
  }
  out["metrics"] = per;
  return out;
}

json metrics_json(const Confusion& c) {
  const Metrics m = compute_metrics(c);
  const MetricIntervals ci = metric_intervals(c);
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"tp", c.tp},
          {"fp", c.fp},
          {"fn", c.fn},
          {"tn", c.tn},
          {"accuracy", num(m.accuracy)},
          {"fpr", num(m.fpr)},
          {"fnr", num(m.fnr)},
          {"system_success", num(m.system_success)},
          {"autonomy", num(m.autonomy)},
          {"baseline_success", num(m.baseline_success)},
          {"system_success_ci95", interval_json(ci.system_success)},
          {"autonomy_ci95", interval_json(ci.autonomy)},
          {"baseline_success_ci95", interval_json(ci.baseline_success)}};
}

}  // namespace tissueguard::run

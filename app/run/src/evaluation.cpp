#include "tissueguard/run/evaluation.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "tissueguard/config/app_config.h"
#include "tissueguard/config/section.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_record.h"
#include "tissueguard/io/output.h"
#include "tissueguard/loop/session.h"
#include "tissueguard/run/headless.h"
#include "tissueguard/run/open_session.h"
#ifdef HAVE_TG_RENDER
#include "tissueguard/render/figures.h"
#include "tissueguard/render/plot.h"
#endif

namespace tissueguard::run {

// The session, its backends and goal capture are the loop's (tg_ui); run modes drive them.
using namespace loop;

using nlohmann::json;
namespace fs = std::filesystem;

namespace {
json opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }
std::optional<double> opt_from(const json& j) {
  if (j.is_null()) return std::nullopt;
  return j.get<double>();
}

json to_json(const TrialResult& r) {
  json j = {{"group", r.group},
            {"kind", r.kind},
            {"calibration", r.calibration},
            {"scenario", r.scenario},
            {"seed", r.seed},
            {"alone_success", r.alone_success},
            {"alone_distance_mm", r.alone_distance_mm},
            {"alone_distance_sampled_mm", opt(r.alone_distance_sampled_mm)},
            {"alone_node_distance_mm", opt(r.alone_node_distance_mm)},
            {"camera_floor_mm", opt(r.camera_floor_mm)},
            {"camera_floor_sampled_mm", opt(r.camera_floor_sampled_mm)},
            {"surgeon_distance_sampled_mm", opt(r.surgeon_distance_sampled_mm)},
            {"surgeon_node_distance_mm", opt(r.surgeon_node_distance_mm)},
            {"alone_steps", r.alone_steps},
            {"alone_torn", r.alone_torn},
            {"alone_converged", r.alone_converged},
            {"alone_step_limited", r.alone_step_limited},
            {"u1_position_mm2", opt(r.u1_position_mm2)},
            {"u1_rotation_rad", opt(r.u1_rotation_rad)},
            {"slopes_position_mm2", r.slopes_position_mm2},
            {"slopes_rotation_rad", r.slopes_rotation_rad},
            {"var0_position_mm2", opt(r.var0_position_mm2)},
            {"var0_rotation_rad", opt(r.var0_rotation_rad)},
            {"var_final_position_mm2", opt(r.var_final_position_mm2)},
            {"progress1", opt(r.progress1)},
            {"requested", r.requested},
            {"requested_at_step", r.requested_at_step ? json(*r.requested_at_step) : json(nullptr)},
            {"system_success", r.system_success},
            {"system_distance_mm", r.system_distance_mm},
            {"surgeon_success", r.surgeon_success ? json(*r.surgeon_success) : json(nullptr)},
            {"surgeon_handover_step",
             r.surgeon_handover_step ? json(*r.surgeon_handover_step) : json(nullptr)},
            {"surgeon_distance_mm", opt(r.surgeon_distance_mm)},
            {"stop_surgeon_success",
             r.stop_surgeon_success ? json(*r.stop_surgeon_success) : json(nullptr)},
            {"stop_surgeon_distance_mm", opt(r.stop_surgeon_distance_mm)},
            {"stop_surgeon_node_distance_mm", opt(r.stop_surgeon_node_distance_mm)},
            {"run_dir", r.run_dir}};
  if (r.noise_draw > 0) j["noise_draw"] = r.noise_draw;
  if (!r.phase.empty()) {
    j["phase"] = r.phase;
    j["goal_file"] = r.goal_file;
    j["label"] = r.label;
    j["camera_success"] = r.camera_success ? json(*r.camera_success) : json(nullptr);
    j["operator_success"] = r.operator_success ? json(*r.operator_success) : json(nullptr);
  }
  if (r.mc_rate) {
    j["mc_dropout_rate"] = *r.mc_rate;
    j["mc_of_group"] = r.mc_of_group;
  }
  return j;
}

TrialResult from_json(const json& j) {
  TrialResult r;
  r.group = j.at("group");
  r.kind =
      j.at("kind");  // ensemble | mc_dropout: an explicit field, never read from the group's name
  r.calibration = j.value("calibration", false);
  r.scenario = j.at("scenario");
  r.seed = j.at("seed");
  if (j.contains("mc_dropout_rate") && j["mc_dropout_rate"].is_number())  // absent before
    r.mc_rate = j["mc_dropout_rate"].get<double>();
  r.mc_of_group = j.value("mc_of_group", "");
  r.alone_success = j.at("alone_success");
  // A distance the run could not measure (no final view) is written as null: read back as NaN.
  auto distance = [&j](const char* k) {
    return j.contains(k) && j[k].is_number() ? j[k].get<double>() : std::nan("");
  };
  r.alone_distance_mm = j.contains("alone_distance_mm") ? distance("alone_distance_mm") : 0.0;
  auto opt_key = [&j](const char* k) { return j.contains(k) ? opt_from(j[k]) : std::nullopt; };
  r.alone_distance_sampled_mm = opt_key("alone_distance_sampled_mm");
  r.alone_node_distance_mm = opt_key("alone_node_distance_mm");
  r.camera_floor_mm = opt_key("camera_floor_mm");
  r.camera_floor_sampled_mm = opt_key("camera_floor_sampled_mm");
  r.surgeon_distance_sampled_mm = opt_key("surgeon_distance_sampled_mm");
  r.surgeon_node_distance_mm = opt_key("surgeon_node_distance_mm");
  r.alone_steps = j.value("alone_steps", 0);
  r.alone_torn = j.value("alone_torn", false);
  r.alone_converged = j.value("alone_converged", false);
  r.alone_step_limited = j.value("alone_step_limited", false);  // absent before the check
  r.u1_position_mm2 = opt_from(j.at("u1_position_mm2"));
  r.u1_rotation_rad = opt_from(j.at("u1_rotation_rad"));
  if (j.contains("slopes_position_mm2") && j.contains("slopes_rotation_rad")) {  // absent before
    r.slopes_position_mm2 = j["slopes_position_mm2"].get<std::vector<double>>();
    r.slopes_rotation_rad = j["slopes_rotation_rad"].get<std::vector<double>>();
  }
  r.var0_position_mm2 = opt_from(j.at("var0_position_mm2"));
  r.var0_rotation_rad = opt_from(j.at("var0_rotation_rad"));
  r.var_final_position_mm2 = opt_key("var_final_position_mm2");  // absent before the check
  r.progress1 = opt_key("progress1");                            // absent before the check
  r.requested = j.at("requested");
  if (j.contains("requested_at_step") && j["requested_at_step"].is_number_integer())
    r.requested_at_step = j["requested_at_step"].get<int>();
  else if (r.requested)
    r.requested_at_step = 1;  // runs from before the completion check requested at t = 1 only
  r.system_success = j.at("system_success");
  r.system_distance_mm = j.contains("system_distance_mm") ? distance("system_distance_mm") : 0.0;
  if (j.contains("surgeon_success") && j["surgeon_success"].is_boolean())
    r.surgeon_success = j["surgeon_success"].get<bool>();
  if (j.contains("surgeon_handover_step") && j["surgeon_handover_step"].is_number_integer())
    r.surgeon_handover_step = j["surgeon_handover_step"].get<int>();
  else if (r.surgeon_success)
    r.surgeon_handover_step = 1;  // before it was recorded, that run was handed over at t = 1
  if (j.contains("surgeon_distance_mm")) r.surgeon_distance_mm = opt_from(j["surgeon_distance_mm"]);
  if (j.contains("stop_surgeon_success") && j["stop_surgeon_success"].is_boolean())
    r.stop_surgeon_success = j["stop_surgeon_success"].get<bool>();
  r.stop_surgeon_distance_mm = opt_key("stop_surgeon_distance_mm");
  r.stop_surgeon_node_distance_mm = opt_key("stop_surgeon_node_distance_mm");
  r.run_dir = j.value("run_dir", "");
  r.noise_draw = j.value("noise_draw", 0);
  if (j.contains("phase")) {  // a protocol trial (headless goals: with protocol:)
    r.phase = j.at("phase");
    if (r.phase != "calibration" && r.phase != "supervised")
      throw FormatError("phase: '" + r.phase + "' is not calibration or supervised");
    r.goal_file = j.at("goal_file");
    r.label = j.at("label");
    if (r.label != "camera" && r.label != "operator" && r.label != "none")
      throw FormatError("label: '" + r.label + "' is not camera, operator or none");
    if (j.at("camera_success").is_boolean()) r.camera_success = j["camera_success"].get<bool>();
    if (j.at("operator_success").is_boolean())
      r.operator_success = j["operator_success"].get<bool>();
  }
  return r;
}

std::string mc_group_name(const std::string& group, double rate) {
  return group + " (MC dropout " + std::to_string(static_cast<int>(rate * 100 + 0.5)) + "%)";
}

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

// A meta-policy that requests only where the loop stops (on its rule or at the step limit):
// the completion check's hand-over for a trial whose configured check would not request.
MetaPolicyConfig request_at_stop(MetaPolicyConfig meta) {
  meta.requests = RequestRule::kThresholds;
  meta.mode = ThresholdMode::kPosition;
  meta.position_threshold_mm2 = std::numeric_limits<double>::infinity();
  meta.completion_check = true;
  meta.completion_threshold_mm2 = -1.0;  // every spread is above it
  return meta;
}

struct EpisodeFacts {
  bool success{false};
  double distance_mm{0};
  std::optional<double> sampled_mm, node_mm, floor_mm, floor_sampled_mm;
  int steps{0};
  bool torn{false};
  bool converged{false};
  bool step_limited{false};
  std::optional<double> var0_p, var0_r, u1_p, u1_r, var_final_p, progress1;
  std::optional<int> requested_at_step;
};

// u(t), t = 1, 2, ..., of a record's first autonomous segment (a hand-over restarts t): what
// a check at later steps decides on. Read for the alone run only, the one it is needed of.
void read_slopes(const std::string& record_path, TrialResult& r) {
  bool started = false;
  for (const auto& l : io::read_episode_record(record_path)) {
    if (l.value("kind", "") != "step" || !l.contains("t")) continue;
    const int t = l["t"].get<int>();
    if (t == 0 && started) break;
    started = true;
    if (t >= 1 && l["u_p_mm2"].is_number() && l["u_r_rad"].is_number()) {
      r.slopes_position_mm2.push_back(l["u_p_mm2"].get<double>());
      r.slopes_rotation_rad.push_back(l["u_r_rad"].get<double>());
    }
  }
}

EpisodeFacts read_facts(const HeadlessResult& h) {
  const io::EpisodeSummary& s = h.summary;
  auto opt = [](double v) { return std::isfinite(v) ? std::optional<double>(v) : std::nullopt; };
  EpisodeFacts f;
  f.success = s.success.value_or(false);
  f.distance_mm = s.final_distance_mm;
  f.sampled_mm = opt(s.final_distance_sampled_mm);
  f.node_mm = opt(s.final_node_distance_mm);
  f.floor_mm = opt(s.camera_floor_mm);
  f.floor_sampled_mm = opt(s.camera_floor_sampled_mm);
  f.steps = s.steps;
  f.torn = s.tissue_torn;
  f.converged = s.converged();
  f.step_limited = s.step_limited();
  f.var0_p = opt(s.var0_p_mm2);
  f.var0_r = opt(s.var0_r_rad);
  f.u1_p = opt(s.u1_p_mm2);
  f.u1_r = opt(s.u1_r_rad);
  f.var_final_p = opt(s.var_final_p_mm2);
  f.progress1 = opt(s.progress1);
  f.requested_at_step = s.requested_at_step;
  return f;
}

HeadlessScript trial_script(long seed, bool with_meta) {
  HeadlessScript s;
  s.file = "suite";
  s.backend = "sim";
  s.trial_seed = seed;
  s.surgeon = with_meta ? "simulated" : "none";
  s.acknowledge_after_s = 0.5;
  s.max_ticks = 400;
  return s;
}

config::AppConfig alone_config(config::AppConfig cfg) {
  // The policy alone: the meta-policy checks and records, and never requests.
  cfg.servo.meta.requests = RequestRule::kNever;
  return cfg;
}

}  // namespace

Suite load_suite(const std::string& path) {
  YAML::Node root = config::load_yaml_file(path);
  config::Section s(root, path, "");
  Suite suite;
  suite.file = path;
  s.require("name");
  s.field("name", suite.name);
  s.path_field("config", suite.config);
  s.path_field("thresholds", suite.thresholds);
  s.field("workers", suite.workers, {0, 64});
  s.choice("system_runs", suite.system_runs, {"requested", "all"});
  s.list("mc_dropout_rates", suite.mc_dropout_rates, 0, 10, {0.0, 0.95});
  s.string_list("mc_dropout_models", suite.mc_dropout_models);
  if (!suite.mc_dropout_models.empty() &&
      suite.mc_dropout_models.size() != suite.mc_dropout_rates.size())
    s.fail("mc_dropout_models", "needs one model per entry of mc_dropout_rates (" +
                                    std::to_string(suite.mc_dropout_rates.size()) + "), has " +
                                    std::to_string(suite.mc_dropout_models.size()));
  for (auto& m : suite.mc_dropout_models) {
    m = resolve_beside(path, m);
    if (!fs::exists(fs::path(m) / "manifest.yaml"))
      s.fail("mc_dropout_models", m + ": no model directory (manifest.yaml) here");
  }
  s.string_list("mc_groups", suite.mc_groups);
  SuiteGroup defaults;
  s.choice("policy", defaults.policy, {"ensemble", "oracle"});
  auto bind_noise = [](config::Section& sec, SuiteGroup& g) {
    auto n = sec.child("oracle_noise");
    n.field("translation_mm", g.oracle_noise_translation_mm, {0.0, 1000.0});
    n.field("rotation_deg", g.oracle_noise_rotation_deg, {0.0, 180.0});
    n.field("translation_only", g.oracle_translation_only);
    n.finish();
  };
  bind_noise(s, defaults);
  for (auto& g : s.children("groups")) {
    SuiteGroup grp = defaults;
    g.require("name");
    g.require("scenario");
    g.field("name", grp.name);
    // The name is part of every trial directory's (trials/<name>_<seed>) and of the
    // records': one plain file name, one group's, not one kept for the MC-dropout runs.
    if (const std::string why = io::unsafe_name_problem(grp.name); !why.empty())
      g.fail("name", "cannot name the group's trial directories: the name " + why);
    std::size_t digits = 2;
    while (grp.name.rfind("mc", 0) == 0 && digits < grp.name.size() &&
           std::isdigit(static_cast<unsigned char>(grp.name[digits])))
      ++digits;
    if (digits > 2 && digits < grp.name.size() && grp.name[digits] == '_')
      g.fail("name", "'" + grp.name + "': names mcN_... are the MC-dropout runs' directories");
    if (grp.name.find(" (MC dropout ") != std::string::npos)
      g.fail("name", "'" + grp.name + "': names '... (MC dropout N%)' are the MC-dropout runs'");
    for (const auto& other : suite.groups)
      if (other.name == grp.name)
        g.fail("name", "'" + grp.name +
                           "' is the name of an earlier group too (its trials and "
                           "records would be mixed); give each group its own name");
    g.path_field("scenario", grp.scenario);
    g.field("trials", grp.trials, {1, 10000});
    g.field("first_seed", grp.first_seed, {0, 4294967295.0});
    g.field("calibration", grp.calibration);
    g.choice("policy", grp.policy, {"ensemble", "oracle"});
    g.field("noise_draws", grp.noise_draws, {1, 100});
    bind_noise(g, grp);
    g.finish();
    if (grp.policy == "oracle" && grp.calibration)
      g.fail("calibration", "an oracle group cannot calibrate the meta-policy (it has no spread)");
    grp.scenario = resolve_beside(path, grp.scenario);
    if (!fs::exists(grp.scenario)) g.fail("scenario", "file not found: " + grp.scenario);
    suite.groups.push_back(grp);
  }
  if (suite.groups.empty()) s.fail("groups", "a suite needs at least one group");
  for (const auto& m : suite.mc_groups)
    if (std::none_of(suite.groups.begin(), suite.groups.end(),
                     [&](const SuiteGroup& x) { return x.name == m; }))
      s.fail("mc_groups", "no group named '" + m + "' (a typo would leave it out silently)");
  {
    auto t = s.child("targets");
    t.field("system_success", suite.targets.system_success, {0.0, 1.0});
    t.field("autonomy", suite.targets.autonomy, {0.0, 1.0});
    t.field("auroc_u1", suite.targets.auroc_u1, {0.0, 1.0});
    t.field("alone_group", suite.targets.alone_group);
    t.field("alone_success", suite.targets.alone_success, {0.0, 1.0});
    t.finish();
    const auto& g = suite.groups;
    if (!suite.targets.alone_group.empty() &&
        std::none_of(g.begin(), g.end(),
                     [&](const SuiteGroup& x) { return x.name == suite.targets.alone_group; }))
      t.fail("alone_group", "no group named " + suite.targets.alone_group);
    if (suite.targets.alone_group.empty() != (suite.targets.alone_success < 0))
      t.fail("alone_success", "alone_group and alone_success go together");
  }
  s.finish();
  if (!suite.config.empty()) suite.config = resolve_beside(path, suite.config);
  if (!suite.thresholds.empty()) suite.thresholds = resolve_beside(path, suite.thresholds);
  return suite;
}

void fill_alone(TrialResult& r, const HeadlessResult& alone) {
  const EpisodeFacts fa = read_facts(alone);
  r.alone_success = fa.success;
  r.alone_distance_mm = fa.distance_mm;
  r.alone_distance_sampled_mm = fa.sampled_mm;
  r.alone_node_distance_mm = fa.node_mm;
  r.camera_floor_mm = fa.floor_mm;
  r.camera_floor_sampled_mm = fa.floor_sampled_mm;
  r.alone_steps = fa.steps;
  r.alone_torn = fa.torn;
  r.alone_converged = fa.converged;
  r.alone_step_limited = fa.step_limited;
  r.u1_position_mm2 = fa.u1_p;
  r.u1_rotation_rad = fa.u1_r;
  r.var0_position_mm2 = fa.var0_p;
  r.var0_rotation_rad = fa.var0_r;
  r.var_final_position_mm2 = fa.var_final_p;
  r.progress1 = fa.progress1;
  r.slopes_position_mm2.clear();
  r.slopes_rotation_rad.clear();
  read_slopes(alone.record_path, r);
}

void fill_surgeon(TrialResult& r, const HeadlessResult& system) {
  const EpisodeFacts f = read_facts(system);
  r.surgeon_handover_step = f.requested_at_step;
  r.surgeon_success = f.success;
  r.surgeon_distance_mm = f.distance_mm;
  r.surgeon_distance_sampled_mm = f.sampled_mm;
  r.surgeon_node_distance_mm = f.node_mm;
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
  for (std::size_t i = 0; i < std::max<std::size_t>(u.size(), 1); ++i) {
    const int t = static_cast<int>(i) + 1;
    if (i < u.size() && decide(meta, t, u[i]).request) return t;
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

std::vector<TrialResult> read_trials(const std::string& run_dir) {
  const std::string path = (fs::path(run_dir) / "trials.jsonl").string();
  std::vector<TrialResult> out;
  for (const auto& l : io::read_episode_record(path)) {
    try {
      out.push_back(from_json(l));
    } catch (const json::exception& e) {
      throw FormatError(path + ": trial " + std::to_string(out.size() + 1) + ": " + e.what());
    }
  }
  return out;
}

namespace {

// A 95 % interval as [lo, hi], or null where it is undefined.
json interval_json(const Interval& i) {
  return std::isfinite(i.lo) && std::isfinite(i.hi) ? json::array({i.lo, i.hi}) : json(nullptr);
}

std::vector<ScoredTrial> scored(const std::vector<TrialResult>& rs, bool position, bool slope) {
  std::vector<ScoredTrial> out;
  for (const auto& r : rs) {
    auto v = slope ? (position ? r.u1_position_mm2 : r.u1_rotation_rad)
                   : (position ? r.var0_position_mm2 : r.var0_rotation_rad);
    if (v) out.push_back({*v, !r.alone_success});
  }
  return out;
}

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

}  // namespace

// The AUROCs of the detection scores (failure = the policy alone failed) over one set of
// trials: u(1) and raw Var(0) per component, and Var_p at the stop (the completion check's).
json auroc_json(const std::vector<TrialResult>& rs) {
  auto finite = [](double a) { return std::isfinite(a) ? json(a) : json(nullptr); };
  json a;
  for (bool position : {true, false}) {
    const std::string comp = position ? "position" : "rotation";
    for (bool is_slope : {true, false}) {
      const auto sample = scored(rs, position, is_slope);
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
  // Trivial scores beside the detectors: an uncertainty score is useful only where it beats
  // them. Steps taken is known only at the end; the raw variance after the first step is
  // what u(1) is made of; random ranks at 0.5 by construction.
  std::vector<ScoredTrial> steps, var1;
  for (const auto& r : rs) {
    steps.push_back({static_cast<double>(r.alone_steps), !r.alone_success});
    if (r.var0_position_mm2 && r.u1_position_mm2)
      var1.push_back({*r.var0_position_mm2 + *r.u1_position_mm2, !r.alone_success});
  }
  a["baselines"] = {{"steps_taken", finite(roc_auc(steps))},
                    {"steps_taken_ci95", interval_json(roc_auc_interval(steps))},
                    {"raw_var1_position", finite(roc_auc(var1))},
                    {"raw_var1_position_ci95", interval_json(roc_auc_interval(var1))},
                    {"random", 0.5}};
  a["trials"] = rs.size();
  return a;
}

namespace {

// The figures and KL divergences of the trials `rs` (the held-out ones where there are).
void write_figures(const std::vector<TrialResult>& rs, const MetaPolicyConfig& meta,
                   const std::string& dir, json& summary) {
#ifdef HAVE_TG_RENDER
  json figs = json::array();
  for (bool position : {true, false}) {
    const std::string comp = position ? "position" : "rotation";
    auto slope = scored(rs, position, true);
    auto raw = scored(rs, position, false);
    if (slope.size() < 2) continue;
    // Threshold sweep of u(1).
    auto sweep = sweep_thresholds(slope, 0.5);
    std::vector<double> th, fpr, fnr;
    for (const auto& p : sweep) {
      th.push_back(p.threshold);
      fpr.push_back(std::isfinite(p.fpr) ? p.fpr : 0);
      fnr.push_back(std::isfinite(p.fnr) ? p.fnr : 0);
    }
    const double chosen = position ? meta.position_threshold_mm2 : meta.rotation_threshold_rad;
    const std::string unit = position ? "u_p(1) [mm^2]" : "u_R(1) [rad]";
    const std::string f1 = "threshold_sweep_" + comp + ".png";
    render::write_figure_png(render::threshold_sweep_figure(th, fpr, fnr, chosen, unit), 900, 600,
                             (fs::path(dir) / f1).string());
    figs.push_back(f1);
    // Distributions with KL, raw variance and slope, successes vs failures.
    for (bool is_slope : {false, true}) {
      const auto& sample = is_slope ? slope : raw;
      std::vector<double> ok, bad;
      for (const auto& s : sample) (s.failed ? bad : ok).push_back(s.score);
      if (ok.empty() || bad.empty()) continue;
      const double kl = kl_divergence(ok, bad);
      summary["kl"][comp][is_slope ? "slope_u1" : "raw_var0"] = kl;
      const std::string f2 =
          std::string("distribution_") + comp + (is_slope ? "_slope" : "_raw") + ".png";
      render::write_figure_png(
          render::distribution_figure(
              ok, bad, kl,
              is_slope ? unit : (position ? "Var(p) at t=0 [mm^2]" : "Var(R) at t=0 [rad]")),
          900, 600, (fs::path(dir) / f2).string());
      figs.push_back(f2);
    }
    // ROC of the slope and of the raw variance.
    std::vector<render::RocCurve> curves;
    for (bool is_slope : {true, false}) {
      const auto& sample = is_slope ? slope : raw;
      render::RocCurve c;
      c.label = is_slope ? "slope u(1)" : "raw Var(0)";
      for (const auto& p : roc_curve(sample)) {
        c.fpr.push_back(std::isfinite(p.fpr) ? p.fpr : 0);
        c.tpr.push_back(std::isfinite(p.tpr) ? p.tpr : 0);
      }
      curves.push_back(c);
    }
    const std::string f3 = "roc_" + comp + ".png";
    render::write_figure_png(render::roc_figure(curves, "ROC, " + comp), 700, 700,
                             (fs::path(dir) / f3).string());
    figs.push_back(f3);
  }
  summary["figures"] = figs;
#else
  (void)rs;
  (void)meta;
  (void)dir;
  (void)summary;
#endif
}

std::string table_markdown(const std::vector<TrialResult>& rs, const MetaPolicyConfig& base,
                           const std::vector<std::string>& groups, json& tables) {
  std::ostringstream md;
  const std::pair<const char*, ThresholdMode> modes[] = {
      {"Positional", ThresholdMode::kPosition},
      {"Rotational", ThresholdMode::kRotation},
      {"Both (either violates)", ThresholdMode::kEither}};
  md << "| group | mode | needed & requested | needed & not requested | not needed & requested | "
        "not needed & not requested | accuracy | FPR | FNR | system success | autonomy | baseline "
        "success |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto fmt = [](double v) {
    if (!std::isfinite(v)) return std::string("–");
    char b[32];
    std::snprintf(b, sizeof b, "%.3f", v);
    return std::string(b);
  };
  std::vector<std::string> all = groups;
  all.push_back("all held-out");
  for (const auto& g : all) {
    std::vector<TrialResult> sel;
    for (const auto& r : rs)
      if ((g == "all held-out" && !r.calibration) || r.group == g) sel.push_back(r);
    if (sel.empty()) continue;
    for (const auto& [label, mode] : modes) {
      MetaPolicyConfig m = base;
      m.mode = mode;
      const Confusion c = confusion_for(sel, m);
      const Metrics x = compute_metrics(c);
      tables[g][label] = metrics_json(c);
      md << "| " << g << " | " << label << " | **" << c.tp << "** | " << c.fn << " | " << c.fp
         << " | **" << c.tn << "** | " << fmt(x.accuracy) << " | " << fmt(x.fpr) << " | "
         << fmt(x.fnr) << " | " << fmt(x.system_success) << " | " << fmt(x.autonomy) << " | "
         << fmt(x.baseline_success) << " |\n";
    }
  }
  return md.str();
}

// The success test before the full-resolution measure: 256-point samples against 4 mm.
constexpr double kOldSampledThresholdMm = 4.0;

// Median, 95th percentile, min, max and count of the finite values.
json spread(std::vector<double> v) {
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

double rate(int k, std::size_t n) {
  return n == 0 ? NAN : static_cast<double>(k) / static_cast<double>(n);
}

json group_stats(const std::string& name, const std::vector<const TrialResult*>& sel,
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
          {"final_distance_mm", spread(full)},
          {"final_distance_sampled_mm", spread(sampled)},
          {"final_node_distance_mm", spread(node)}};
}

// What the measure itself scores: two captures of the same goal state (camera noise), and
// where the simulated surgeon ends (it drives the exact goal waypoints from t = 1).
json floor_stats(const std::vector<TrialResult>& results) {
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
  return {{"camera_noise_mm", spread(cam)},
          {"camera_noise_sampled_mm", spread(cam_s)},
          {"surgeon_mm", spread(sur)},
          {"surgeon_sampled_mm", spread(sur_s)},
          {"surgeon_node_mm", spread(sur_n)}};
}

}  // namespace

void write_run(const std::vector<TrialResult>& results, const RunInfo& info,
               const std::string& out_dir) {
  fs::create_directories(out_dir);
  std::string trials;
  std::vector<TrialResult> main_results;
  for (const auto& r : results) {
    trials += to_json(r).dump() + "\n";
    if (r.detection_trial()) main_results.push_back(r);
  }
  io::write_file((fs::path(out_dir) / "trials.jsonl").string(), trials);
  json summary = {{"suite", info.suite},
                  {"suite_file", info.suite_file},
                  {"trials", main_results.size()},
                  {"meta_policy",
                   {{"mode", to_string(info.meta.mode)},
                    {"position_threshold_mm2", info.meta.position_threshold_mm2},
                    {"rotation_threshold_rad", info.meta.rotation_threshold_rad},
                    {"steps", to_string(info.meta.steps)},
                    {"completion_check", info.meta.completion_check},
                    {"completion_threshold_mm2", info.meta.completion_threshold_mm2},
                    {"progress_check", info.meta.progress_check},
                    {"progress_min_ratio", info.meta.progress_min_ratio}}},
                  {"thresholds_file", info.thresholds_file}};
  if (!info.rescored_from.empty()) summary["rescored_from"] = info.rescored_from;
  if (!info.protocol.is_null()) summary["protocol"] = info.protocol;
  summary["groups"] = info.groups;
  summary["group_info"] = info.group_info;
  summary["success_chamfer_mm"] = info.success_chamfer_mm;
  summary["success_measure"] =
      "camera, full resolution: mean symmetric Chamfer distance between every kept (pre-processed) "
      "point of the final view and of the goal view, below success_chamfer_mm";
  json episodes = json::array();
  for (const auto& r : results) {
    json e = to_json(r);
    e["success"] = r.system_success;
    e["final_distance_mm"] = r.system_distance_mm;
    // The ground truth of the same outcome (the surgeon's run when it was requested).
    const bool at_stop = handed_over_at_stop(r);
    const bool by_surgeon = r.requested && has_surgeon_run(r);
    e["final_node_distance_mm"] = opt(!by_surgeon ? r.alone_node_distance_mm
                                      : at_stop   ? r.stop_surgeon_node_distance_mm
                                                  : r.surgeon_node_distance_mm);
    e["requested_at_step"] = r.requested_at_step ? json(*r.requested_at_step) : json(nullptr);
    episodes.push_back(e);
  }
  summary["episodes"] = episodes;
  // Every detection figure is of the held-out trials (all trials when none is held out); the
  // calibration trials' AUROCs are reported apart, never mixed in.
  std::vector<TrialResult> held_out, calibration;
  for (const auto& r : main_results) (r.calibration ? calibration : held_out).push_back(r);
  const std::vector<TrialResult>& scored_set = held_out.empty() ? main_results : held_out;
  summary["auroc"] = auroc_json(scored_set);
  if (!held_out.empty() && !calibration.empty())
    summary["auroc_calibration"] = auroc_json(calibration);
  const Confusion c = confusion_for(scored_set, info.meta);
  summary["confusion"] = metrics_json(c);
  summary["failure_hand_overs"] = failure_hand_overs_json(scored_set);
  summary["detection_by_policy"] = detection_by_policy_json(results);
  // Measured, not assumed: the system success counts the simulated surgeon's own outcome
  // on requested trials (the paper's metric assumes every hand-over succeeds).
  int measured = 0;
  for (const auto& r : scored_set) measured += r.system_success ? 1 : 0;
  summary["measured_system_success"] =
      scored_set.empty()
          ? json(nullptr)
          : json(static_cast<double>(measured) / static_cast<double>(scored_set.size()));
  summary["measured_system_success_ci95"] =
      interval_json(wilson_interval(measured, static_cast<int>(scored_set.size())));
  // How the policy-alone success depends on the success threshold (a property of the
  // policy, not of the meta-policy): the fraction of trials ending below each distance.
  json sensitivity = json::array();
  for (double mm : {0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0}) {
    json row = {{"chamfer_mm", mm}};
    for (const auto& g : info.groups) {
      int n = 0, ok = 0;
      for (const auto& r : results)
        if (r.group == g && r.kind != "repeat")
          ++n, ok += (std::isfinite(r.alone_distance_mm) && r.alone_distance_mm < mm) ? 1 : 0;
      if (n > 0) row[g] = static_cast<double>(ok) / n;
    }
    sensitivity.push_back(row);
  }
  summary["alone_success_vs_chamfer_mm"] = sensitivity;
  json tables;
  const std::string md = table_markdown(main_results, info.meta, info.groups, tables);
  summary["tables"] = tables;
  // The policy alone per group, in suite order (ensemble, MC dropout and oracle groups).
  json by_group = json::array();
  for (const auto& g : info.groups) {
    std::vector<const TrialResult*> sel;
    for (const auto& r : results)
      if (r.group == g && r.kind != "repeat") sel.push_back(&r);
    if (!sel.empty()) by_group.push_back(group_stats(g, sel, info.success_chamfer_mm));
  }
  summary["alone_success_by_group"] = by_group;
  summary["floor"] = floor_stats(results);
  summary["detector_noise"] = detector_noise_json(results);
  summary["mc_dropout_models"] = info.mc_dropout_models;
  summary["targets"] = info.targets;
  write_figures(scored_set, info.meta, out_dir, summary);
  io::write_file((fs::path(out_dir) / "table.md").string(), md);
  io::write_file((fs::path(out_dir) / "summary.json").string(), summary.dump(2) + "\n");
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
  const json median = spread(steps).value("median", json(nullptr));
  return {{"failures", failures},         {"at_first_step", first},    {"at_later_step", later},
          {"at_stop", at_stop},           {"at_step_limit", at_limit}, {"missed", missed},
          {"median_request_step", median}};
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

std::vector<TrialResult> rescore_run(const std::string& run_dir, const std::string& thresholds_file,
                                     const std::string& out_dir) {
  std::ifstream in(fs::path(run_dir) / "summary.json");
  if (!in) throw FormatError(run_dir + "/summary.json: not an eval run directory");
  const json old = json::parse(in);
  std::vector<TrialResult> results = read_trials(run_dir);
  RunInfo info;
  info.suite = old.value("suite", "");
  info.suite_file = old.value("suite_file", "");
  info.thresholds_file = thresholds_file;
  info.rescored_from = run_dir;
  const config::AppConfig defaults = config::load_app_config(config::default_config_path());
  info.meta = defaults.servo.meta;
  info.success_chamfer_mm = old.value("success_chamfer_mm", defaults.servo.success_chamfer_mm);
  // The file's meta-policy alone: a check it leaves out (a file from before that check) is
  // off, and its slope check is made at t = 1 unless it says otherwise, whatever the default
  // configuration names.
  info.meta.completion_check = false;
  info.meta.progress_check = false;
  info.meta.steps = CheckSteps::kFirst;
  config::apply_thresholds_file(thresholds_file, info.meta);
  if (old.contains("mc_dropout_models")) info.mc_dropout_models = old["mc_dropout_models"];
  if (old.contains("group_info")) info.group_info = old["group_info"];
  if (old.contains("targets")) info.targets = old["targets"];
  if (old.contains("groups"))
    for (const auto& g : old["groups"]) info.groups.push_back(g.get<std::string>());
  for (const auto& r : results)
    if (std::find(info.groups.begin(), info.groups.end(), r.group) == info.groups.end())
      info.groups.push_back(r.group);
  for (auto& r : results) {
    if (!r.detection_trial()) continue;
    if (info.meta.steps != CheckSteps::kFirst && r.slopes_position_mm2.empty() && r.alone_steps > 1)
      throw FormatError(run_dir + "/trials.jsonl: trial " + r.group + " seed " +
                        std::to_string(r.seed) +
                        " has no u(t) after t = 1 (a run from before they were recorded), and " +
                        thresholds_file + " checks later steps (steps: every)");
    r.requested_at_step = request_step(r, info.meta);
    r.requested = r.requested_at_step.has_value();
    if (!has_surgeon_run(r))
      throw FormatError(run_dir + "/trials.jsonl: trial " + r.group + " seed " +
                        std::to_string(r.seed) + " is requested at step " +
                        std::to_string(r.requested_at_step.value_or(1)) + " with " +
                        thresholds_file +
                        " but has no surgeon run handed over there: run the "
                        "suite with `system_runs: all` (this version) to rescore it");
    set_system_outcome(r);
  }
  write_run(results, info, out_dir);
  return results;
}

std::vector<TrialResult> run_suite(const Suite& suite, const EvalOptions& options) {
  fs::create_directories(options.out_dir);
  config::AppConfig base =
      config::load_app_config(suite.config.empty() ? config::default_config_path() : suite.config);
  if (!suite.thresholds.empty()) config::apply_thresholds_file(suite.thresholds, base.servo.meta);

  struct Job {
    SuiteGroup group;
    long seed;
    std::optional<double> mc_rate;  // MC-dropout comparison run (alone only)
    std::string mc_model;           // its model directory; empty: the ensemble's member 0
    int draw{0};                    // > 0: a repeat of the trial under other noise (alone only)
  };
  std::vector<Job> jobs;
  for (const auto& g : suite.groups)
    for (int i = 0; i < g.trials; ++i) jobs.push_back({g, g.first_seed + i, std::nullopt, {}, 0});
  for (const auto& g : suite.groups)
    for (int d = 1; d < g.noise_draws; ++d)
      for (int i = 0; i < g.trials; ++i) jobs.push_back({g, g.first_seed + i, std::nullopt, {}, d});
  for (std::size_t k = 0; k < suite.mc_dropout_rates.size(); ++k)
    for (const auto& g : suite.groups)
      if (g.policy == "ensemble" && std::find(suite.mc_groups.begin(), suite.mc_groups.end(),
                                              g.name) != suite.mc_groups.end())
        for (int i = 0; i < g.trials; ++i)
          jobs.push_back(
              {g, g.first_seed + i, suite.mc_dropout_rates[k],
               suite.mc_dropout_models.empty() ? std::string() : suite.mc_dropout_models[k], 0});

  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int workers = std::max(
      1, std::min(suite.workers > 0 ? suite.workers : cores, static_cast<int>(jobs.size())));
  std::vector<TrialResult> results(jobs.size());
  std::vector<std::string> errors(jobs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  // A trial that fails (a bad config, a broken scenario) fails the run: the jobs not yet
  // started are not started, so the error shows once instead of once per trial.
  std::atomic<bool> failed{false};
  std::mutex progress_mutex;
  auto work = [&] {
    for (std::size_t i = next++; i < jobs.size() && !failed; i = next++) {
      const Job& job = jobs[i];
      TrialResult r;
      r.group = job.mc_rate ? mc_group_name(job.group.name, *job.mc_rate) : job.group.name;
      r.scenario = job.group.scenario;
      r.kind = job.mc_rate ? "mc_dropout" : job.draw > 0 ? "repeat" : job.group.policy;
      r.noise_draw = job.draw;
      if (job.mc_rate) {
        r.mc_rate = job.mc_rate;
        r.mc_of_group = job.group.name;
      }
      r.calibration = job.group.calibration;
      r.seed = job.seed;
      const std::string tag =
          (job.mc_rate ? "mc" + std::to_string(static_cast<int>(*job.mc_rate * 100 + 0.5)) + "_"
                       : std::string()) +
          job.group.name + "_" + std::to_string(job.seed) +
          (job.draw > 0 ? "_draw" + std::to_string(job.draw) : std::string());
      r.run_dir = (fs::path(options.out_dir) / "trials" / tag).string();
      try {
        config::AppConfig cfg = base;
        cfg.scenario = job.group.scenario;
        cfg.policy.threads = std::max(1, cores / workers);
        if (job.group.policy == "oracle") {
          cfg.policy.kind = "oracle";
          cfg.policy.oracle_noise_translation_mm = job.group.oracle_noise_translation_mm;
          cfg.policy.oracle_noise_rotation_deg = job.group.oracle_noise_rotation_deg;
          cfg.policy.oracle_translation_only = job.group.oracle_translation_only;
          cfg.policy.seed = job.seed;  // the noise of each trial its own
        }
        if (job.draw > 0) {
          // The same world (trial seed), another camera-noise and sampling draw.
          cfg.sim.seed = (cfg.sim.seed + 1000003L * job.draw) % 4294967296L;
          cfg.policy.seed = (cfg.policy.seed + 7919L * job.draw) % 4294967296L;
        }
        if (job.mc_rate) {
          cfg.policy.kind = "mc_dropout";
          cfg.policy.mc_dropout_rate = *job.mc_rate;
          if (!job.mc_model.empty()) cfg.policy.ensemble_dir = job.mc_model;
        }
        auto alone =
            run_headless(trial_script(job.seed, false), alone_config(cfg), r.run_dir + "/alone");
        fill_alone(r, alone);
        r.requested_at_step = request_step(r, cfg.servo.meta);
        r.requested = r.requested_at_step.has_value();
        if (r.detection_trial()) {
          // The simulation is deterministic: up to the request a system run is the alone run
          // above; from there the simulated surgeon finishes the task. With `system_runs: all`
          // every trial is also handed over at t = 1 (a request-everything meta-policy makes
          // the run) and every stopped trial where it stopped, so that a rescore with other
          // thresholds finds the run its requests need.
          const bool all = suite.system_runs == "all";
          const bool at_stop = handed_over_at_stop(r);
          if ((r.requested && !at_stop) || all) {
            config::AppConfig sys_cfg = cfg;
            if (!r.requested || at_stop) sys_cfg.servo.meta.requests = RequestRule::kAlways;
            auto sys = run_headless(trial_script(job.seed, true), sys_cfg, r.run_dir + "/system");
            auto fs_ = read_facts(sys);
            // Deterministic up to the request: the live meta-policy must hand over where eval
            // says it does, or the two disagree on what the loop does.
            if (r.requested && sys_cfg.servo.meta.requests == RequestRule::kThresholds &&
                fs_.requested_at_step != r.requested_at_step)
              throw Error("trial " + r.group + " seed " + std::to_string(job.seed) +
                          ": the system run handed over at step " +
                          std::to_string(fs_.requested_at_step.value_or(-1)) +
                          ", eval's reading of the alone run at step " +
                          std::to_string(r.requested_at_step.value_or(-1)));
            fill_surgeon(r, sys);
          }
          if ((r.requested && at_stop) || (all && (r.alone_converged || r.alone_step_limited))) {
            config::AppConfig stop_cfg = cfg;
            if (!(r.requested && at_stop)) stop_cfg.servo.meta = request_at_stop(cfg.servo.meta);
            auto st =
                run_headless(trial_script(job.seed, true), stop_cfg, r.run_dir + "/system-at-stop");
            auto fst = read_facts(st);
            r.stop_surgeon_success = fst.success;
            r.stop_surgeon_distance_mm = fst.distance_mm;
            r.stop_surgeon_node_distance_mm = fst.node_mm;
          }
        }
        set_system_outcome(r);
      } catch (const std::exception& e) {
        errors[i] = e.what();
        failed = true;
      }
      results[i] = r;
      const int d = ++done;
      if (options.progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        options.progress(d, static_cast<int>(jobs.size()),
                         tag + (errors[i].empty() ? "" : " ERROR: " + errors[i]));
      }
    }
  };
  std::vector<std::thread> pool;
  for (int w = 0; w < workers; ++w) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  for (std::size_t i = 0; i < errors.size(); ++i)
    if (!errors[i].empty()) throw Error("trial " + results[i].run_dir + " failed: " + errors[i]);

  RunInfo info;
  info.suite = suite.name;
  info.suite_file = suite.file;
  info.thresholds_file = suite.thresholds;
  info.meta = base.servo.meta;
  const SuiteTargets& tg = suite.targets;
  for (const auto& [key, v] : {std::pair<const char*, double>{"system_success", tg.system_success},
                               {"autonomy", tg.autonomy},
                               {"auroc_u1", tg.auroc_u1},
                               {"alone_success", tg.alone_success}})
    if (v >= 0) info.targets[key] = v;
  if (!tg.alone_group.empty()) info.targets["alone_group"] = tg.alone_group;
  for (const auto& g : suite.groups) {
    info.groups.push_back(g.name);
    info.group_info[g.name] = {
        {"policy", g.policy}, {"scenario", g.scenario}, {"calibration", g.calibration}};
    if (g.policy == "oracle")
      info.group_info[g.name]["oracle_noise"] = {{"translation_mm", g.oracle_noise_translation_mm},
                                                 {"rotation_deg", g.oracle_noise_rotation_deg},
                                                 {"translation_only", g.oracle_translation_only}};
  }
  for (std::size_t k = 0; k < suite.mc_dropout_rates.size(); ++k)
    for (const auto& g : suite.groups)
      if (g.policy == "ensemble" && std::find(suite.mc_groups.begin(), suite.mc_groups.end(),
                                              g.name) != suite.mc_groups.end())
        info.groups.push_back(mc_group_name(g.name, suite.mc_dropout_rates[k]));
  info.success_chamfer_mm = base.servo.success_chamfer_mm;
  for (std::size_t k = 0; k < suite.mc_dropout_rates.size(); ++k)
    info.mc_dropout_models.push_back(
        {{"rate", suite.mc_dropout_rates[k]},
         {"model", suite.mc_dropout_models.empty()
                       ? base.policy.ensemble_dir + " member 0, dropout at test time only"
                       : suite.mc_dropout_models[k]}});
  write_run(results, info, options.out_dir);
  return results;
}

}  // namespace tissueguard::run

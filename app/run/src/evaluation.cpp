#include "tissueguard/run/evaluation.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "tissueguard/config/app_config.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_record.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/io/output.h"
#include "tissueguard/run/headless.h"
#include "tissueguard/run/json_reader.h"
#ifdef HAVE_TG_RENDER
#include "tissueguard/render/figures.h"
#include "tissueguard/render/plot.h"
#endif

namespace tissueguard::run {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct EpisodeFacts {
  bool success{false};
  double distance_mm{0};
  std::optional<double> sampled_mm, node_mm, floor_mm, floor_sampled_mm;
  int steps{0};
  bool torn{false};
  bool converged{false};
  bool step_limited{false};
  std::optional<double> var0_p, var0_r, u1_p, u1_r, var_final_p, progress1;
  std::optional<double> view_distance0, view_progress1, view_progress2;
  std::optional<int> requested_at_step;
};

}  // namespace

// What the alone run's record says beyond its summary, from its first autonomous segment (a
// hand-over restarts t): u(t), t = 1, 2, ..., what a check at later steps decides on; |p-hat(0)|;
// and the ground truth at each step (the nodes, the tear), when its failure became
// irreversible. Read for the alone run only, the one it is needed of.
void read_alone_record(const std::string& record_path, TrialResult& r) {
  r.slopes_position_mm2.clear();
  r.slopes_rotation_rad.clear();
  r.p_hat0_mm.reset();
  std::vector<NodeSample> nodes;
  std::optional<int> torn_at;
  bool started = false, segment_over = false, ground_truth = false;
  int line = 0;
  for (const auto& l : io::read_episode_record(record_path)) {
    ++line;
    const std::string kind = l.value("kind", "");
    const std::string where = record_path + ": line " + std::to_string(line);
    if (kind == "summary") {
      if (!l.contains("summary") || !l["summary"].is_object())
        throw FormatError(where + ": summary line without its summary object");
      const io::EpisodeSummary sum = io::summary_from_json(l["summary"], where + ": summary");
      torn_at = sum.tissue_torn_at_step;
      // The state after the last command, when no step line was read on it (the step limit).
      if (!segment_over && std::isfinite(sum.final_node_distance_mm) &&
          (nodes.empty() || nodes.back().step < sum.steps))
        nodes.push_back({sum.steps, sum.final_node_distance_mm});
      continue;
    }
    if (kind != "step" || segment_over) continue;
    const io::StepRecord st = io::step_from_json(l, where);
    if (st.t == 0 && started) {
      segment_over = true;  // a second segment: the alone run has one; the rest is another's
      continue;
    }
    started = true;
    if (st.t == 0) r.p_hat0_mm = st.p_hat_mm.norm();
    if (st.t >= 1 && st.u_p_mm2 && st.u_r_rad) {
      r.slopes_position_mm2.push_back(*st.u_p_mm2);
      r.slopes_rotation_rad.push_back(*st.u_r_rad);
    }
    if (st.node_distance_mm) {
      ground_truth = true;
      nodes.push_back({st.step, *st.node_distance_mm});
    }
  }
  r.irreversible_recorded = true;
  r.irreversible_step = ground_truth || torn_at ? irreversible_step(nodes, torn_at) : std::nullopt;
}

namespace {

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
  f.view_distance0 = opt(s.view_distance0_mm);
  f.view_progress1 = opt(s.view_progress1);
  f.view_progress2 = opt(s.view_progress2);
  f.requested_at_step = s.requested_at_step;
  return f;
}

}  // namespace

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
  r.view_distance0_mm = fa.view_distance0;
  r.view_progress1 = fa.view_progress1;
  r.view_progress2 = fa.view_progress2;
  read_alone_record(alone.record_path, r);
}

void fill_surgeon(TrialResult& r, const HeadlessResult& system) {
  const EpisodeFacts f = read_facts(system);
  r.surgeon_handover_step = f.requested_at_step;
  r.surgeon_success = f.success;
  r.surgeon_distance_mm = f.distance_mm;
  r.surgeon_distance_sampled_mm = f.sampled_mm;
  r.surgeon_node_distance_mm = f.node_mm;
}

void fill_stop_surgeon(TrialResult& r, const HeadlessResult& at_stop) {
  const EpisodeFacts f = read_facts(at_stop);
  r.stop_surgeon_success = f.success;
  r.stop_surgeon_distance_mm = f.distance_mm;
  r.stop_surgeon_node_distance_mm = f.node_mm;
}

namespace {

// The figures and KL divergences of the trials `rs` (the held-out ones where there are).
void write_figures(const std::vector<TrialResult>& rs, const MetaPolicyConfig& meta,
                   const std::string& dir, json& summary) {
#ifdef HAVE_TG_RENDER
  json figs = json::array();
  for (bool position : {true, false}) {
    const std::string comp = position ? "position" : "rotation";
    auto slope = scored_trials(rs, position, true);
    auto raw = scored_trials(rs, position, false);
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

}  // namespace

json pooled_samples_json(
    const std::vector<std::pair<std::string, std::vector<TrialResult>>>& parts) {
  json out = json::array();
  for (const auto& [run, rows] : parts) {
    const std::vector<TrialResult> held_out = held_out_detection_trials(rows);
    const json sev = severity_json(held_out);
    json goals = json::array();
    for (const auto& v : detection_goal_values(sev)) goals.push_back(v ? json(*v) : json(nullptr));
    json classes = json::object();
    if (sev.is_object())
      for (const char* c : {"clear_success", "near_miss", "gross_failure"})
        classes[c] = {{"trials", sev["classes"][c]["trials"]},
                      {"handed_over_by_step_2", sev["classes"][c]["handed_over_by_step_2"]}};
    out.push_back(
        {{"run", run}, {"trials", held_out.size()}, {"goals", goals}, {"classes", classes}});
  }
  return out;
}

json loop_levers_json(const loop::ServoSettings& servo) {
  return {{"max_translation_m", servo.limits.max_translation_m},
          {"max_rotation_rad", servo.limits.max_rotation_rad},
          {"step_gain", servo.step_gain},
          {"input_draws", servo.cloud.input_draws},
          {"max_steps", servo.max_steps},
          {"termination_mm", servo.termination_mm}};
}

namespace {

// summary.json's head: where the run came from and what it was scored with.
json summary_head(const RunInfo& info, std::size_t trials) {
  json summary = {{"suite", info.suite},
                  {"suite_file", info.suite_file},
                  {"trials", trials},
                  {"meta_policy",
                   {{"mode", to_string(info.meta.mode)},
                    {"position_threshold_mm2", info.meta.position_threshold_mm2},
                    {"rotation_threshold_rad", info.meta.rotation_threshold_rad},
                    {"steps", to_string(info.meta.steps)},
                    {"completion_check", info.meta.completion_check},
                    {"completion_threshold_mm2", info.meta.completion_threshold_mm2},
                    {"progress_check", info.meta.progress_check},
                    {"progress_min_ratio", info.meta.progress_min_ratio},
                    {"view_check", info.meta.view_check},
                    {"view_min_ratio", info.meta.view_min_ratio},
                    {"view_min_distance_mm", info.meta.view_min_distance_mm},
                    {"view_last_step", info.meta.view_last_step}}},
                  {"thresholds_file", info.thresholds_file}};
  if (!info.loop.is_null()) summary["loop"] = info.loop;
  if (!info.rescored_from.empty()) summary["rescored_from"] = info.rescored_from;
  if (!info.samples.is_null()) summary["samples"] = info.samples;
  if (!info.protocol.is_null()) summary["protocol"] = info.protocol;
  summary["groups"] = info.groups;
  summary["group_info"] = info.group_info;
  summary["success_chamfer_mm"] = info.success_chamfer_mm;
  summary["success_measure"] =
      "camera, full resolution: mean symmetric Chamfer distance between every kept (pre-processed) "
      "point of the final view and of the goal view, below success_chamfer_mm";
  return summary;
}

// Every trial's row with its system outcome and the ground truth of that outcome.
json episodes_json(const std::vector<TrialResult>& results) {
  json episodes = json::array();
  for (const auto& r : results) {
    json e = trial_to_json(r);
    e["success"] = r.system_success;
    e["final_distance_mm"] = r.system_distance_mm;
    // The ground truth of the same outcome (the surgeon's run when it was requested).
    const bool at_stop = handed_over_at_stop(r);
    const bool by_surgeon = r.requested && has_surgeon_run(r);
    const std::optional<double>& node = !by_surgeon ? r.alone_node_distance_mm
                                        : at_stop   ? r.stop_surgeon_node_distance_mm
                                                    : r.surgeon_node_distance_mm;
    e["final_node_distance_mm"] = node ? json(*node) : json(nullptr);
    e["requested_at_step"] = r.requested_at_step ? json(*r.requested_at_step) : json(nullptr);
    episodes.push_back(e);
  }
  return episodes;
}

// The detection figures of the scored trials (the held-out ones where there are): AUROCs,
// confusion, hand-overs and the measured system success.
void add_detection(json& summary, const std::vector<TrialResult>& main_results,
                   const std::vector<TrialResult>& results, const RunInfo& info) {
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
  summary["severity"] = severity_json(scored_set);
  summary["lead_time"] = lead_time_json(scored_set);
  summary["levers"] = levers_json(scored_set);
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
}

// How the policy-alone success depends on the success threshold (a property of the policy,
// not of the meta-policy): the fraction of trials ending below each distance, per group.
json alone_vs_chamfer_json(const std::vector<TrialResult>& results,
                           const std::vector<std::string>& groups) {
  json sensitivity = json::array();
  for (double mm : {0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0}) {
    json row = {{"chamfer_mm", mm}};
    for (const auto& g : groups) {
      int n = 0, ok = 0;
      for (const auto& r : results)
        if (r.group == g && r.kind != "repeat")
          ++n, ok += (std::isfinite(r.alone_distance_mm) && r.alone_distance_mm < mm) ? 1 : 0;
      if (n > 0) row[g] = static_cast<double>(ok) / n;
    }
    sensitivity.push_back(row);
  }
  return sensitivity;
}

// The policy alone per group, in suite order (ensemble, MC dropout and oracle groups).
json alone_by_group_json(const std::vector<TrialResult>& results, const RunInfo& info) {
  json by_group = json::array();
  for (const auto& g : info.groups) {
    std::vector<const TrialResult*> sel;
    for (const auto& r : results)
      if (r.group == g && r.kind != "repeat") sel.push_back(&r);
    if (!sel.empty()) by_group.push_back(group_stats_json(g, sel, info.success_chamfer_mm));
  }
  return by_group;
}

}  // namespace

void write_run(const std::vector<TrialResult>& results, const RunInfo& info,
               const std::string& out_dir) {
  fs::create_directories(out_dir);
  std::string trials;
  std::vector<TrialResult> main_results;
  for (const auto& r : results) {
    trials += trial_to_json(r).dump() + "\n";
    if (r.detection_trial()) main_results.push_back(r);
  }
  io::write_file((fs::path(out_dir) / "trials.jsonl").string(), trials);
  json summary = summary_head(info, main_results.size());
  summary["episodes"] = episodes_json(results);
  add_detection(summary, main_results, results, info);
  summary["alone_success_vs_chamfer_mm"] = alone_vs_chamfer_json(results, info.groups);
  json tables;
  const std::string md = table_markdown(main_results, info.meta, info.groups, tables);
  summary["tables"] = tables;
  summary["alone_success_by_group"] = alone_by_group_json(results, info);
  summary["floor"] = floor_json(results);
  summary["detector_noise"] = detector_noise_json(results);
  summary["mc_dropout_models"] = info.mc_dropout_models;
  summary["targets"] = info.targets;
  std::vector<TrialResult> held_out;
  for (const auto& r : main_results)
    if (!r.calibration) held_out.push_back(r);
  write_figures(held_out.empty() ? main_results : held_out, info.meta, out_dir, summary);
  io::write_file((fs::path(out_dir) / "table.md").string(), md);
  io::write_file((fs::path(out_dir) / "summary.json").string(), summary.dump(2) + "\n");
}

namespace {

// What runs must share to be pooled: the ensemble that ran (its manifest's CRC, from the
// first detection trial's record header) and the loop's levers (summary.json's `loop`, or
// that header's for a run from before it was recorded).
struct RunIdentity {
  std::string ensemble;  ///< "" when no record says
  json loop;             ///< null when no record says
};

RunIdentity run_identity(const std::string& run_dir, const JsonReader& summary,
                         const std::vector<TrialResult>& results) {
  RunIdentity id;
  if (summary.has("loop")) id.loop = summary.object("loop").raw();
  for (const auto& r : results) {
    const fs::path record = fs::path(r.run_dir) / "alone" / "episode.jsonl";
    if (!r.detection_trial() || !fs::is_regular_file(record)) continue;
    const std::vector<json> lines = io::read_episode_record(record.string());
    if (lines.empty() || io::kind_of(lines.front()) != "header") continue;
    const io::EpisodeHeader h = io::header_from_json(lines.front(), record.string() + ": line 1");
    const std::size_t at = h.policy.find("manifest crc32 ");
    id.ensemble = at == std::string::npos ? h.policy : h.policy.substr(at);
    if (id.loop.is_null()) {
      loop::ServoSettings servo;
      servo.limits.max_translation_m = h.max_translation_m;
      servo.limits.max_rotation_rad = h.max_rotation_rad;
      servo.step_gain = h.step_gain;
      servo.cloud.input_draws = h.input_draws;
      servo.max_steps = h.max_steps;
      servo.termination_mm = h.termination_mm;
      id.loop = loop_levers_json(servo);
    }
    break;
  }
  if (id.ensemble.empty())
    throw FormatError(run_dir +
                      ": no detection trial's record says which ensemble ran, so it "
                      "cannot be pooled with another run");
  return id;
}

// Two runs' entries of one group name are the same group: the same policy and role, and the
// same scenario (by content where the runs were made from different checkouts).
bool same_group(json a, json b) {
  const std::string sa = a.value("scenario", ""), sb = b.value("scenario", "");
  a.erase("scenario");
  b.erase("scenario");
  if (a != b) return false;
  if (sa == sb) return true;
  const std::string ca = io::file_crc32(sa), cb = io::file_crc32(sb);
  return !ca.empty() && ca == cb;
}

}  // namespace

std::vector<TrialResult> rescore_run(const std::string& run_dir, const std::string& thresholds_file,
                                     const std::string& out_dir,
                                     const std::vector<std::string>& pooled) {
  const std::string summary_path = (fs::path(run_dir) / "summary.json").string();
  if (!fs::exists(summary_path)) throw FormatError(summary_path + ": not an eval run directory");
  const json doc = read_json_file(summary_path);
  const JsonReader old(doc, summary_path);
  std::vector<TrialResult> results = read_trials(run_dir);
  RunInfo info;
  info.suite = old.string("suite");
  info.suite_file = old.string("suite_file");
  info.thresholds_file = thresholds_file;
  info.rescored_from = run_dir;
  const config::AppConfig defaults = config::load_app_config(config::default_config_path());
  info.meta = defaults.servo.meta;
  info.success_chamfer_mm = old.number("success_chamfer_mm");
  // The file's meta-policy alone: a check it leaves out (a file from before that check) is
  // off, and its slope check is made at t = 1 unless it says otherwise, whatever the default
  // configuration names.
  info.meta.completion_check = false;
  info.meta.progress_check = false;
  info.meta.view_check = false;
  info.meta.steps = CheckSteps::kFirst;
  config::apply_thresholds_file(thresholds_file, info.meta);
  for (const auto& m : old.objects("mc_dropout_models"))
    info.mc_dropout_models.push_back(m.raw());  // carried over as they are
  info.group_info = old.object("group_info").raw();
  if (old.has("loop")) info.loop = old.object("loop").raw();
  info.targets = old.object("targets").raw();
  info.groups = old.strings("groups");
  std::vector<std::size_t> part_ends = {results.size()};  // where each pooled run's rows end
  if (!pooled.empty()) {
    const RunIdentity first = run_identity(run_dir, old, results);
    info.loop = first.loop;
    std::set<std::string> worlds;
    for (const auto& r : results) worlds.insert(world_name(r));
    for (const auto& other : pooled) {
      const std::string other_summary = (fs::path(other) / "summary.json").string();
      if (!fs::exists(other_summary))
        throw FormatError(other_summary + ": not an eval run directory");
      const json other_doc = read_json_file(other_summary);
      const JsonReader o(other_doc, other_summary);
      std::vector<TrialResult> rows = read_trials(other);
      const RunIdentity id = run_identity(other, o, rows);
      const std::string refusal = other + " cannot be pooled with " + run_dir + ": ";
      if (id.ensemble != first.ensemble)
        throw FormatError(refusal + "another ensemble ran (" + id.ensemble + " against " +
                          first.ensemble + ")");
      if (id.loop != first.loop)
        throw FormatError(refusal + "the loop ran with other settings (" + id.loop.dump() +
                          " against " + first.loop.dump() + ")");
      if (o.number("success_chamfer_mm") != info.success_chamfer_mm)
        throw FormatError(refusal + "success is judged at another Chamfer distance");
      for (const auto& [group, g] : o.object("group_info").raw().items()) {
        if (info.group_info.contains(group) && !same_group(info.group_info[group], g))
          throw FormatError(refusal + "its group '" + group + "' is another (" + g.dump() +
                            " against " + info.group_info[group].dump() + ")");
        info.group_info[group] = g;
      }
      for (const auto& r : rows)
        if (!worlds.insert(world_name(r)).second)
          throw FormatError(refusal + "both have the trial " + world_name(r) +
                            ": a pool counts each world once");
      for (const auto& g : o.strings("groups"))
        if (std::find(info.groups.begin(), info.groups.end(), g) == info.groups.end())
          info.groups.push_back(g);
      info.suite += " + " + o.string("suite");
      info.suite_file += " + " + o.string("suite_file");
      info.rescored_from += " + " + other;
      results.insert(results.end(), rows.begin(), rows.end());
      part_ends.push_back(results.size());
    }
  }
  for (const auto& r : results)
    if (std::find(info.groups.begin(), info.groups.end(), r.group) == info.groups.end())
      info.groups.push_back(r.group);
  for (auto& r : results) {
    if (!r.detection_trial()) continue;
    // A row from before the irreversible step was recorded: read it (and |p-hat(0)|) from the
    // alone run's record where the run directory still has it; otherwise it stays unknown.
    const fs::path alone_record = fs::path(r.run_dir) / "alone" / "episode.jsonl";
    if (!r.irreversible_recorded && fs::is_regular_file(alone_record))
      read_alone_record(alone_record.string(), r);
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
  if (!pooled.empty()) {
    std::vector<std::pair<std::string, std::vector<TrialResult>>> parts;
    std::size_t begin = 0;
    for (std::size_t k = 0; k < part_ends.size(); ++k) {
      parts.emplace_back(
          k == 0 ? run_dir : pooled[k - 1],
          std::vector<TrialResult>(results.begin() + static_cast<long>(begin),
                                   results.begin() + static_cast<long>(part_ends[k])));
      begin = part_ends[k];
    }
    info.samples = pooled_samples_json(parts);
  }
  write_run(results, info, out_dir);
  return results;
}

}  // namespace tissueguard::run

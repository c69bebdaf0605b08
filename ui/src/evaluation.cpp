#include "tissueguard/ui/evaluation.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "tissueguard/config/app_config.h"
#include "tissueguard/config/section.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_record.h"
#include "tissueguard/ui/headless.h"
#include "tissueguard/ui/session.h"
#ifdef HAVE_TG_RENDER
#include "tissueguard/render/figures.h"
#include "tissueguard/render/plot.h"
#endif

namespace tissueguard::ui {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {
std::string beside(const std::string& file, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute()) return path;
  fs::path b = fs::path(file).parent_path() / path;
  if (fs::exists(b)) return b.string();
  return resolve_path(path);
}

json opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }
std::optional<double> opt_from(const json& j) {
  if (j.is_null()) return std::nullopt;
  return j.get<double>();
}

json to_json(const TrialResult& r) {
  return {{"group", r.group}, {"calibration", r.calibration}, {"scenario", r.scenario}, {"seed", r.seed},
          {"alone_success", r.alone_success}, {"alone_distance_mm", r.alone_distance_mm},
          {"alone_steps", r.alone_steps}, {"alone_torn", r.alone_torn}, {"u1_position_mm2", opt(r.u1_position_mm2)},
          {"u1_rotation_rad", opt(r.u1_rotation_rad)}, {"var0_position_mm2", opt(r.var0_position_mm2)},
          {"var0_rotation_rad", opt(r.var0_rotation_rad)}, {"requested", r.requested},
          {"system_success", r.system_success}, {"system_distance_mm", r.system_distance_mm},
          {"surgeon_success", r.surgeon_success ? json(*r.surgeon_success) : json(nullptr)},
          {"surgeon_distance_mm", opt(r.surgeon_distance_mm)}, {"run_dir", r.run_dir}};
}

TrialResult from_json(const json& j) {
  TrialResult r;
  r.group = j.at("group");
  r.calibration = j.value("calibration", false);
  r.scenario = j.at("scenario");
  r.seed = j.at("seed");
  r.alone_success = j.at("alone_success");
  r.alone_distance_mm = j.value("alone_distance_mm", 0.0);
  r.alone_steps = j.value("alone_steps", 0);
  r.alone_torn = j.value("alone_torn", false);
  r.u1_position_mm2 = opt_from(j.at("u1_position_mm2"));
  r.u1_rotation_rad = opt_from(j.at("u1_rotation_rad"));
  r.var0_position_mm2 = opt_from(j.at("var0_position_mm2"));
  r.var0_rotation_rad = opt_from(j.at("var0_rotation_rad"));
  r.requested = j.at("requested");
  r.system_success = j.at("system_success");
  r.system_distance_mm = j.value("system_distance_mm", 0.0);
  if (j.contains("surgeon_success") && j["surgeon_success"].is_boolean()) r.surgeon_success = j["surgeon_success"].get<bool>();
  if (j.contains("surgeon_distance_mm")) r.surgeon_distance_mm = opt_from(j["surgeon_distance_mm"]);
  r.run_dir = j.value("run_dir", "");
  return r;
}

bool request_for(const TrialResult& r, const MetaPolicyConfig& meta) {
  if (!r.u1_position_mm2 || !r.u1_rotation_rad) return false;  // ended before t = 1
  return decide(meta, 1, VarianceSlope{*r.u1_position_mm2, *r.u1_rotation_rad}).request;
}

// The system outcome: the surgeon run's when requested, the policy alone's otherwise.
void set_system_outcome(TrialResult& r) {
  const bool surgeon = r.requested && r.surgeon_success;
  r.system_success = surgeon ? *r.surgeon_success : r.alone_success;
  r.system_distance_mm = surgeon && r.surgeon_distance_mm ? *r.surgeon_distance_mm : r.alone_distance_mm;
}

struct EpisodeFacts {
  bool success{false};
  double distance_mm{0};
  int steps{0};
  bool torn{false};
  std::optional<double> var0_p, var0_r, u1_p, u1_r;
};

EpisodeFacts read_facts(const HeadlessResult& h) {
  EpisodeFacts f;
  std::ifstream in(h.summary_path);
  json s = json::parse(in);
  f.success = s["success"].is_boolean() && s["success"].get<bool>();
  f.distance_mm = s["final_distance_mm"].is_number() ? s["final_distance_mm"].get<double>() : NAN;
  f.steps = s.value("steps", 0);
  f.torn = s.value("tissue_torn", false);
  for (const auto& l : io::read_episode_record(h.record_path)) {
    if (l.value("kind", "") != "step") continue;
    const int t = l.value("t", -1);
    if (t == 0 && !f.var0_p) {
      f.var0_p = l["var_p_mm2"].get<double>();
      f.var0_r = l["var_r_rad"].get<double>();
    }
    if (t == 1 && !f.u1_p && l["u_p_mm2"].is_number()) {
      f.u1_p = l["u_p_mm2"].get<double>();
      f.u1_r = l["u_r_rad"].get<double>();
    }
  }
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
  // The policy alone: a meta-policy that can never request (thresholds above any slope).
  cfg.servo.meta.mode = ThresholdMode::kBoth;
  cfg.servo.meta.position_threshold_mm2 = 1e6;
  cfg.servo.meta.rotation_threshold_rad = 10;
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
  s.field("config", suite.config);
  s.field("thresholds", suite.thresholds);
  s.field("workers", suite.workers, {0, 64});
  s.choice("system_runs", suite.system_runs, {"requested", "all"});
  s.list("mc_dropout_rates", suite.mc_dropout_rates, 0, 10, {0.0, 0.95});
  s.string_list("mc_dropout_models", suite.mc_dropout_models);
  if (!suite.mc_dropout_models.empty() && suite.mc_dropout_models.size() != suite.mc_dropout_rates.size())
    s.fail("mc_dropout_models", "needs one model per entry of mc_dropout_rates (" +
                                    std::to_string(suite.mc_dropout_rates.size()) + "), has " +
                                    std::to_string(suite.mc_dropout_models.size()));
  for (auto& m : suite.mc_dropout_models) {
    m = beside(path, m);
    if (!fs::exists(fs::path(m) / "manifest.yaml"))
      s.fail("mc_dropout_models", m + ": no model directory (manifest.yaml) here");
  }
  s.string_list("mc_groups", suite.mc_groups);
  for (auto& g : s.children("groups")) {
    SuiteGroup grp;
    g.require("name");
    g.require("scenario");
    g.field("name", grp.name);
    g.field("scenario", grp.scenario);
    g.field("trials", grp.trials, {1, 10000});
    g.field("first_seed", grp.first_seed, {0, 4294967295.0});
    g.field("calibration", grp.calibration);
    g.finish();
    grp.scenario = beside(path, grp.scenario);
    if (!fs::exists(grp.scenario)) g.fail("scenario", "file not found: " + grp.scenario);
    suite.groups.push_back(grp);
  }
  if (suite.groups.empty()) s.fail("groups", "a suite needs at least one group");
  s.finish();
  if (!suite.config.empty()) suite.config = beside(path, suite.config);
  if (!suite.thresholds.empty()) suite.thresholds = beside(path, suite.thresholds);
  return suite;
}

Confusion confusion_for(const std::vector<TrialResult>& results, const MetaPolicyConfig& meta) {
  Confusion c;
  for (const auto& r : results) {
    const bool req = request_for(r, meta);
    const bool needed = !r.alone_success;
    if (req && needed) ++c.tp;
    else if (req && !needed) ++c.fp;
    else if (!req && needed) ++c.fn;
    else ++c.tn;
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

json metrics_json(const Confusion& c) {
  const Metrics m = compute_metrics(c);
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"tp", c.tp}, {"fp", c.fp}, {"fn", c.fn}, {"tn", c.tn}, {"accuracy", num(m.accuracy)},
          {"fpr", num(m.fpr)}, {"fnr", num(m.fnr)}, {"system_success", num(m.system_success)},
          {"autonomy", num(m.autonomy)}, {"baseline_success", num(m.baseline_success)}};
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
      const std::string f2 = std::string("distribution_") + comp + (is_slope ? "_slope" : "_raw") + ".png";
      render::write_figure_png(
          render::distribution_figure(ok, bad, kl, is_slope ? unit : (position ? "Var(p) at t=0 [mm^2]" : "Var(R) at t=0 [rad]")),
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
      const double auc = roc_auc(sample);
      summary["auroc"][comp][is_slope ? "slope_u1" : "raw_var0"] = std::isfinite(auc) ? json(auc) : json(nullptr);
      curves.push_back(c);
    }
    const std::string f3 = "roc_" + comp + ".png";
    render::write_figure_png(render::roc_figure(curves, "ROC, " + comp), 700, 700, (fs::path(dir) / f3).string());
    figs.push_back(f3);
  }
  summary["figures"] = figs;
#else
  (void)rs;
  (void)meta;
  (void)dir;
  for (bool position : {true, false}) {
    const std::string comp = position ? "position" : "rotation";
    for (bool is_slope : {true, false}) {
      auto sample = scored(rs, position, is_slope);
      const double auc = roc_auc(sample);
      summary["auroc"][comp][is_slope ? "slope_u1" : "raw_var0"] = std::isfinite(auc) ? json(auc) : json(nullptr);
    }
  }
#endif
}

std::string table_markdown(const std::vector<TrialResult>& rs, const MetaPolicyConfig& base,
                           const std::vector<std::string>& groups, json& tables) {
  std::ostringstream md;
  const std::pair<const char*, ThresholdMode> modes[] = {{"Positional", ThresholdMode::kPosition},
                                                          {"Rotational", ThresholdMode::kRotation},
                                                          {"Both (either violates)", ThresholdMode::kEither}};
  md << "| group | mode | needed & requested | needed & not requested | not needed & requested | "
        "not needed & not requested | accuracy | FPR | FNR | system success | autonomy | baseline success |\n";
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
      if ((g == "all held-out" && !r.calibration) || r.group == g)
        sel.push_back(r);
    if (sel.empty()) continue;
    for (const auto& [label, mode] : modes) {
      MetaPolicyConfig m = base;
      m.mode = mode;
      const Confusion c = confusion_for(sel, m);
      const Metrics x = compute_metrics(c);
      tables[g][label] = metrics_json(c);
      md << "| " << g << " | " << label << " | **" << c.tp << "** | " << c.fn << " | " << c.fp << " | **"
         << c.tn << "** | " << fmt(x.accuracy) << " | " << fmt(x.fpr) << " | " << fmt(x.fnr) << " | "
         << fmt(x.system_success) << " | " << fmt(x.autonomy) << " | " << fmt(x.baseline_success) << " |\n";
    }
  }
  return md.str();
}

// What the outputs of a run say about where it came from.
struct RunInfo {
  std::string suite, suite_file, thresholds_file, rescored_from;
  MetaPolicyConfig meta;
  std::vector<std::string> groups;
  json mc_dropout_models = json::array();
};

void write_outputs(const std::vector<TrialResult>& results, const RunInfo& info, const std::string& out_dir) {
  fs::create_directories(out_dir);
  std::ofstream trials((fs::path(out_dir) / "trials.jsonl").string());
  std::vector<TrialResult> main_results;
  for (const auto& r : results) {
    trials << to_json(r).dump() << "\n";
    if (r.group.find("MC dropout") == std::string::npos) main_results.push_back(r);
  }
  json summary = {{"suite", info.suite}, {"suite_file", info.suite_file}, {"trials", main_results.size()},
                  {"meta_policy", {{"mode", to_string(info.meta.mode)},
                                   {"position_threshold_mm2", info.meta.position_threshold_mm2},
                                   {"rotation_threshold_rad", info.meta.rotation_threshold_rad}}},
                  {"thresholds_file", info.thresholds_file}};
  if (!info.rescored_from.empty()) summary["rescored_from"] = info.rescored_from;
  json episodes = json::array();
  for (const auto& r : main_results) {
    json e = to_json(r);
    e["success"] = r.system_success;
    e["final_distance_mm"] = r.system_distance_mm;
    e["requested_at_step"] = r.requested ? json(1) : json(nullptr);
    episodes.push_back(e);
  }
  summary["episodes"] = episodes;
  std::vector<TrialResult> held_out;
  for (const auto& r : main_results)
    if (!r.calibration) held_out.push_back(r);
  const std::vector<TrialResult>& scored_set = held_out.empty() ? main_results : held_out;
  const Confusion c = confusion_for(scored_set, info.meta);
  summary["confusion"] = metrics_json(c);
  // Measured, not assumed: the system success counts the simulated surgeon's own outcome
  // on requested trials (the paper's metric assumes every hand-over succeeds).
  int measured = 0;
  for (const auto& r : scored_set) measured += r.system_success ? 1 : 0;
  summary["measured_system_success"] =
      scored_set.empty() ? json(nullptr) : json(static_cast<double>(measured) / static_cast<double>(scored_set.size()));
  // How the policy-alone success depends on the success threshold (a property of the
  // policy, not of the meta-policy): the fraction of trials ending below each distance.
  json sensitivity = json::array();
  for (double mm : {2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0}) {
    json row = {{"chamfer_mm", mm}};
    for (const auto& g : info.groups) {
      int n = 0, ok = 0;
      for (const auto& r : main_results)
        if (r.group == g) ++n, ok += (std::isfinite(r.alone_distance_mm) && r.alone_distance_mm < mm) ? 1 : 0;
      if (n > 0) row[g] = static_cast<double>(ok) / n;
    }
    sensitivity.push_back(row);
  }
  summary["alone_success_vs_chamfer_mm"] = sensitivity;
  json tables;
  const std::string md = table_markdown(main_results, info.meta, info.groups, tables);
  summary["tables"] = tables;
  // MC dropout comparison: success of the policy alone per group and rate.
  json mc = json::object();
  for (const auto& r : results) {
    if (!mc.contains(r.group)) mc[r.group] = {{"trials", 0}, {"alone_successes", 0}, {"torn", 0}};
    mc[r.group]["trials"] = mc[r.group]["trials"].get<int>() + 1;
    mc[r.group]["alone_successes"] = mc[r.group]["alone_successes"].get<int>() + (r.alone_success ? 1 : 0);
    mc[r.group]["torn"] = mc[r.group]["torn"].get<int>() + (r.alone_torn ? 1 : 0);
  }
  for (auto& [name, g] : mc.items())
    g["alone_success_rate"] = static_cast<double>(g["alone_successes"].get<int>()) / g["trials"].get<int>();
  summary["alone_success_by_group"] = mc;
  summary["mc_dropout_models"] = info.mc_dropout_models;
  write_figures(main_results, info.meta, out_dir, summary);
  std::ofstream((fs::path(out_dir) / "table.md").string()) << md;
  std::ofstream((fs::path(out_dir) / "summary.json").string()) << summary.dump(2) << "\n";
}

}  // namespace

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
  info.meta = config::load_app_config(config::default_config_path()).servo.meta;
  config::apply_thresholds_file(thresholds_file, info.meta);
  if (old.contains("mc_dropout_models")) info.mc_dropout_models = old["mc_dropout_models"];
  for (const auto& r : results)
    if (r.group.find("MC dropout") == std::string::npos &&
        std::find(info.groups.begin(), info.groups.end(), r.group) == info.groups.end())
      info.groups.push_back(r.group);
  for (auto& r : results) {
    if (r.group.find("MC dropout") != std::string::npos) continue;
    r.requested = request_for(r, info.meta);
    if (r.requested && !r.surgeon_success)
      throw FormatError(run_dir + "/trials.jsonl: trial " + r.group + " seed " + std::to_string(r.seed) +
                        " is requested with " + thresholds_file +
                        " but has no surgeon run: run the suite with `system_runs: all` to rescore it");
    set_system_outcome(r);
  }
  write_outputs(results, info, out_dir);
  return results;
}

std::vector<TrialResult> run_suite(const Suite& suite, const EvalOptions& options) {
  fs::create_directories(options.out_dir);
  config::AppConfig base = config::load_app_config(suite.config.empty() ? config::default_config_path() : suite.config);
  if (!suite.thresholds.empty()) config::apply_thresholds_file(suite.thresholds, base.servo.meta);

  struct Job {
    SuiteGroup group;
    long seed;
    std::optional<double> mc_rate;  // MC-dropout comparison run (alone only)
    std::string mc_model;           // its model directory; empty: the ensemble's member 0
  };
  std::vector<Job> jobs;
  for (const auto& g : suite.groups)
    for (int i = 0; i < g.trials; ++i) jobs.push_back({g, g.first_seed + i, std::nullopt, {}});
  for (std::size_t k = 0; k < suite.mc_dropout_rates.size(); ++k)
    for (const auto& g : suite.groups)
      if (std::find(suite.mc_groups.begin(), suite.mc_groups.end(), g.name) != suite.mc_groups.end())
        for (int i = 0; i < g.trials; ++i)
          jobs.push_back({g, g.first_seed + i, suite.mc_dropout_rates[k],
                          suite.mc_dropout_models.empty() ? std::string() : suite.mc_dropout_models[k]});

  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int workers = std::max(1, std::min(suite.workers > 0 ? suite.workers : cores, static_cast<int>(jobs.size())));
  std::vector<TrialResult> results(jobs.size());
  std::vector<std::string> errors(jobs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex progress_mutex;
  auto work = [&] {
    for (std::size_t i = next++; i < jobs.size(); i = next++) {
      const Job& job = jobs[i];
      TrialResult r;
      r.group = job.mc_rate ? job.group.name + " (MC dropout " + std::to_string(static_cast<int>(*job.mc_rate * 100 + 0.5)) + "%)"
                            : job.group.name;
      r.scenario = job.group.scenario;
      r.calibration = job.group.calibration;
      r.seed = job.seed;
      const std::string tag = (job.mc_rate ? "mc" + std::to_string(static_cast<int>(*job.mc_rate * 100 + 0.5)) + "_" : std::string()) +
                              job.group.name + "_" + std::to_string(job.seed);
      r.run_dir = (fs::path(options.out_dir) / "trials" / tag).string();
      try {
        config::AppConfig cfg = base;
        cfg.scenario = job.group.scenario;
        cfg.policy.threads = std::max(1, cores / workers);
        if (job.mc_rate) {
          cfg.policy.kind = "mc_dropout";
          cfg.policy.mc_dropout_rate = *job.mc_rate;
          if (!job.mc_model.empty()) cfg.policy.ensemble_dir = job.mc_model;
        }
        auto alone = run_headless(trial_script(job.seed, false), alone_config(cfg), r.run_dir + "/alone");
        auto fa = read_facts(alone);
        r.alone_success = fa.success;
        r.alone_distance_mm = fa.distance_mm;
        r.alone_steps = fa.steps;
        r.alone_torn = fa.torn;
        r.u1_position_mm2 = fa.u1_p;
        r.u1_rotation_rad = fa.u1_r;
        r.var0_position_mm2 = fa.var0_p;
        r.var0_rotation_rad = fa.var0_r;
        r.requested = request_for(r, cfg.servo.meta);
        if ((r.requested || suite.system_runs == "all") && !job.mc_rate) {
          // The simulation is deterministic: up to t = 1 this run is the one above; from the
          // request on the simulated surgeon finishes the task. The meta-policy requests at
          // t = 1 whatever the thresholds (a request-everything meta-policy makes the run).
          config::AppConfig sys_cfg = cfg;
          if (!r.requested) {
            sys_cfg.servo.meta.mode = ThresholdMode::kEither;
            sys_cfg.servo.meta.position_threshold_mm2 = -1e6;
            sys_cfg.servo.meta.rotation_threshold_rad = -10;
          }
          auto sys = run_headless(trial_script(job.seed, true), sys_cfg, r.run_dir + "/system");
          auto fs_ = read_facts(sys);
          r.surgeon_success = fs_.success;
          r.surgeon_distance_mm = fs_.distance_mm;
        }
        set_system_outcome(r);
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
      results[i] = r;
      const int d = ++done;
      if (options.progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        options.progress(d, static_cast<int>(jobs.size()), tag + (errors[i].empty() ? "" : " ERROR: " + errors[i]));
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
  for (const auto& g : suite.groups) info.groups.push_back(g.name);
  for (std::size_t k = 0; k < suite.mc_dropout_rates.size(); ++k)
    info.mc_dropout_models.push_back({{"rate", suite.mc_dropout_rates[k]},
                                      {"model", suite.mc_dropout_models.empty()
                                                    ? base.policy.ensemble_dir + " member 0, dropout at test time only"
                                                    : suite.mc_dropout_models[k]}});
  write_outputs(results, info, options.out_dir);
  return results;
}

}  // namespace tissueguard::ui

#include "tissueguard/run/suite.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <filesystem>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include "tissueguard/config/app_config.h"
#include "tissueguard/config/schema.h"
#include "tissueguard/config/section.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/output.h"
#include "tissueguard/io/yaml_file.h"
#include "tissueguard/run/evaluation.h"
#include "tissueguard/run/headless.h"
#include "tissueguard/run/open_session.h"
#include "tissueguard/run/scoring.h"

namespace tissueguard::run {

namespace fs = std::filesystem;

namespace {

std::string mc_group_name(const std::string& group, double rate) {
  return group + " (MC dropout " + std::to_string(static_cast<int>(rate * 100 + 0.5)) + "%)";
}

// A meta-policy that requests only where the loop stops (on its rule or at the step limit):
// the completion check's hand-over for a trial whose configured check would not request.
MetaPolicyConfig request_at_stop(MetaPolicyConfig meta) {
  meta.requests = RequestRule::kThresholds;
  meta.mode = ThresholdMode::kPosition;
  meta.position_threshold_mm2 = std::numeric_limits<double>::infinity();
  meta.completion_check = true;
  meta.completion_threshold_mm2 = -1.0;  // every spread is above it
  // The checks at t = 1 .. 2 would hand over before the stop.
  meta.progress_check = false;
  meta.view_check = false;
  return meta;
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

void bind_noise(config::Section& sec, SuiteGroup& g) {
  auto n = sec.child("oracle_noise");
  n.field("translation_mm", g.oracle_noise_translation_mm, {0.0, 1000.0});
  n.field("rotation_deg", g.oracle_noise_rotation_deg, {0.0, 180.0});
  n.field("translation_only", g.oracle_translation_only);
  n.finish();
}

// One entry of `groups:`, over the suite-wide defaults; the groups bound so far are
// `suite.groups` (a name is used once).
SuiteGroup bind_group(config::Section& g, const SuiteGroup& defaults, const Suite& suite,
                      const std::string& path) {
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
  return grp;
}

void bind_targets(config::Section& s, Suite& suite) {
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

}  // namespace

void apply_servo_overrides(const Suite& suite, loop::ServoSettings& servo) {
  if (!suite.servo) return;
  config::Section sec(suite.servo, suite.file, "servo");
  config::bind(sec, servo);
}

Suite load_suite(const std::string& path) {
  YAML::Node root = io::load_yaml_file(path);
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
  bind_noise(s, defaults);
  for (auto& g : s.children("groups")) suite.groups.push_back(bind_group(g, defaults, suite, path));
  if (suite.groups.empty()) s.fail("groups", "a suite needs at least one group");
  for (const auto& m : suite.mc_groups)
    if (std::none_of(suite.groups.begin(), suite.groups.end(),
                     [&](const SuiteGroup& x) { return x.name == m; }))
      s.fail("mc_groups", "no group named '" + m + "' (a typo would leave it out silently)");
  bind_targets(s, suite);
  if (s.has("servo")) {
    auto servo = s.child("servo");  // marks the key used; its own keys are the schema's
    suite.servo = root["servo"];
    if (!suite.servo.IsMap()) s.fail("servo", "must be a map of config servo settings");
    if (suite.servo["meta_policy"])
      servo.fail("meta_policy", "the meta-policy is the suite's thresholds: file, not an override");
    loop::ServoSettings check;
    apply_servo_overrides(suite, check);  // refused here, before any trial runs
  }
  s.finish();
  if (!suite.config.empty()) suite.config = resolve_beside(path, suite.config);
  if (!suite.thresholds.empty()) suite.thresholds = resolve_beside(path, suite.thresholds);
  return suite;
}

namespace {

// One trial to run: a suite group's world (seed), with the policy alone and, for the
// detection study, the surgeon runs its requests need.
struct Job {
  SuiteGroup group;
  long seed;
  std::optional<double> mc_rate;  // MC-dropout comparison run (alone only)
  std::string mc_model;           // its model directory; empty: the ensemble's member 0
  int draw{0};                    // > 0: a repeat of the trial under other noise (alone only)
};

bool in_mc_groups(const Suite& suite, const SuiteGroup& g) {
  return g.policy == "ensemble" &&
         std::find(suite.mc_groups.begin(), suite.mc_groups.end(), g.name) != suite.mc_groups.end();
}

// The suite's trials, then the repeats of each world, then the MC-dropout comparison runs.
std::vector<Job> suite_jobs(const Suite& suite) {
  std::vector<Job> jobs;
  for (const auto& g : suite.groups)
    for (int i = 0; i < g.trials; ++i) jobs.push_back({g, g.first_seed + i, std::nullopt, {}, 0});
  for (const auto& g : suite.groups)
    for (int d = 1; d < g.noise_draws; ++d)
      for (int i = 0; i < g.trials; ++i) jobs.push_back({g, g.first_seed + i, std::nullopt, {}, d});
  for (std::size_t k = 0; k < suite.mc_dropout_rates.size(); ++k)
    for (const auto& g : suite.groups)
      if (in_mc_groups(suite, g))
        for (int i = 0; i < g.trials; ++i)
          jobs.push_back(
              {g, g.first_seed + i, suite.mc_dropout_rates[k],
               suite.mc_dropout_models.empty() ? std::string() : suite.mc_dropout_models[k], 0});
  return jobs;
}

// The trial directory's name: [mcNN_]group_seed[_drawD].
std::string job_tag(const Job& job) {
  return (job.mc_rate ? "mc" + std::to_string(static_cast<int>(*job.mc_rate * 100 + 0.5)) + "_"
                      : std::string()) +
         job.group.name + "_" + std::to_string(job.seed) +
         (job.draw > 0 ? "_draw" + std::to_string(job.draw) : std::string());
}

// The trial's row before it is run: what it is, where its runs go.
TrialResult new_trial(const Job& job, const std::string& out_dir) {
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
  r.run_dir = (fs::path(out_dir) / "trials" / job_tag(job)).string();
  return r;
}

// The trial's configuration: the suite's, with the job's scenario, policy and noise draw.
config::AppConfig job_config(const config::AppConfig& base, const Job& job, int threads) {
  config::AppConfig cfg = base;
  cfg.scenario = job.group.scenario;
  cfg.policy.threads = threads;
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
  return cfg;
}

// The surgeon runs of a detection trial. The simulation is deterministic: up to the request
// a system run is the alone run; from there the simulated surgeon finishes the task. With
// `system_runs: all` every trial is also handed over at t = 1 (a request-everything
// meta-policy makes the run) and every stopped trial where it stopped, so that a rescore
// with other thresholds finds the run its requests need.
void run_surgeon(TrialResult& r, long seed, const config::AppConfig& cfg, bool all) {
  const bool at_stop = handed_over_at_stop(r);
  if ((r.requested && !at_stop) || all) {
    config::AppConfig sys_cfg = cfg;
    if (!r.requested || at_stop) {  // handed over at t = 1, whichever steps the slope check has
      sys_cfg.servo.meta.requests = RequestRule::kAlways;
      sys_cfg.servo.meta.steps = CheckSteps::kFirst;
    }
    auto sys = run_headless(trial_script(seed, true), sys_cfg, r.run_dir + "/system");
    const std::optional<int> asked = r.requested_at_step;
    fill_surgeon(r, sys);
    // Deterministic up to the request: the live meta-policy must hand over where eval says
    // it does, or the two disagree on what the loop does.
    if (r.requested && sys_cfg.servo.meta.requests == RequestRule::kThresholds &&
        r.surgeon_handover_step != asked)
      throw Error("trial " + r.group + " seed " + std::to_string(seed) +
                  ": the system run handed over at step " +
                  std::to_string(r.surgeon_handover_step.value_or(-1)) +
                  ", eval's reading of the alone run at step " +
                  std::to_string(asked.value_or(-1)));
  }
  if ((r.requested && at_stop) || (all && (r.alone_converged || r.alone_step_limited))) {
    config::AppConfig stop_cfg = cfg;
    if (!(r.requested && at_stop)) stop_cfg.servo.meta = request_at_stop(cfg.servo.meta);
    fill_stop_surgeon(
        r, run_headless(trial_script(seed, true), stop_cfg, r.run_dir + "/system-at-stop"));
  }
}

// One trial: the policy alone, where the meta-policy would request, the surgeon runs.
void run_trial(TrialResult& r, const Job& job, const config::AppConfig& cfg, bool all) {
  auto alone = run_headless(trial_script(job.seed, false), alone_config(cfg), r.run_dir + "/alone");
  fill_alone(r, alone);
  r.requested_at_step = request_step(r, cfg.servo.meta);
  r.requested = r.requested_at_step.has_value();
  if (r.detection_trial()) run_surgeon(r, job.seed, cfg, all);
  set_system_outcome(r);
}

// Runs `jobs` on `workers` threads; returns each job's error ("" when it ran). A trial that
// fails (a bad config, a broken scenario) fails the run: the jobs not yet started are not
// started, so the error shows once instead of once per trial.
std::vector<std::string> run_pool(
    std::size_t jobs, int workers, const std::function<void(std::size_t)>& run_one,
    const std::function<void(std::size_t, const std::string&)>& done) {
  std::vector<std::string> errors(jobs);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::mutex done_mutex;
  auto work = [&] {
    for (std::size_t i = next++; i < jobs && !failed; i = next++) {
      try {
        run_one(i);
      } catch (const std::exception& e) {
        errors[i] = e.what();
        failed = true;
      }
      std::lock_guard<std::mutex> lock(done_mutex);
      done(i, errors[i]);
    }
  };
  std::vector<std::thread> pool;
  for (int w = 0; w < workers; ++w) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  return errors;
}

// What the run's outputs say about the suite: its groups (with the MC-dropout comparison's
// after them), targets and models.
RunInfo suite_run_info(const Suite& suite, const config::AppConfig& base) {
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
      if (in_mc_groups(suite, g))
        info.groups.push_back(mc_group_name(g.name, suite.mc_dropout_rates[k]));
  info.success_chamfer_mm = base.servo.success_chamfer_mm;
  info.loop = loop_levers_json(base.servo);
  for (std::size_t k = 0; k < suite.mc_dropout_rates.size(); ++k)
    info.mc_dropout_models.push_back(
        {{"rate", suite.mc_dropout_rates[k]},
         {"model", suite.mc_dropout_models.empty()
                       ? base.policy.ensemble_dir + " member 0, dropout at test time only"
                       : suite.mc_dropout_models[k]}});
  return info;
}

}  // namespace

std::vector<TrialResult> run_suite(const Suite& suite, const EvalOptions& options) {
  fs::create_directories(options.out_dir);
  config::AppConfig base =
      config::load_app_config(suite.config.empty() ? config::default_config_path() : suite.config);
  if (!suite.thresholds.empty()) config::apply_thresholds_file(suite.thresholds, base.servo.meta);
  apply_servo_overrides(suite, base.servo);
  const std::vector<Job> jobs = suite_jobs(suite);
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int workers = std::max(
      1, std::min(suite.workers > 0 ? suite.workers : cores, static_cast<int>(jobs.size())));
  std::vector<TrialResult> results(jobs.size());
  int done = 0;
  const auto errors = run_pool(
      jobs.size(), workers,
      [&](std::size_t i) {
        results[i] = new_trial(jobs[i], options.out_dir);
        run_trial(results[i], jobs[i], job_config(base, jobs[i], std::max(1, cores / workers)),
                  suite.system_runs == "all");
      },
      [&](std::size_t i, const std::string& error) {
        ++done;
        if (options.progress)
          options.progress(done, static_cast<int>(jobs.size()),
                           job_tag(jobs[i]) + (error.empty() ? "" : " ERROR: " + error));
      });
  for (std::size_t i = 0; i < errors.size(); ++i)
    if (!errors[i].empty()) throw Error("trial " + results[i].run_dir + " failed: " + errors[i]);
  write_run(results, suite_run_info(suite, base), options.out_dir);
  return results;
}

}  // namespace tissueguard::run

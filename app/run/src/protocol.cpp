#include "tissueguard/run/protocol.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "tissueguard/cloud/goal_file.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/core/error.h"
#include "tissueguard/loop/goal_capture.h"
#include "tissueguard/run/evaluation.h"
#include "tissueguard/run/open_session.h"

namespace tissueguard::run {

using namespace loop;

namespace {

// A fresh folder for one trial's runs: a folder left by an interrupted attempt is kept as it
// is (its record says what happened) and the new attempt goes beside it.
std::string fresh_trial_dir(const std::string& out_dir, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path base = fs::path(out_dir) / "trials";
  fs::path dir = base / name;
  for (int k = 2; fs::exists(dir); ++k) dir = base / (name + "-attempt" + std::to_string(k));
  return dir.string();
}

}  // namespace

bool is_protocol_run_dir(const std::string& out_dir) {
  namespace fs = std::filesystem;
  const fs::path summary = fs::path(out_dir) / "summary.json";
  if (!fs::is_regular_file(summary) || !fs::is_regular_file(fs::path(out_dir) / "trials.jsonl"))
    return false;
  std::ifstream in(summary);
  const nlohmann::json s = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  return s.is_object() && s.contains("protocol");
}

bool says_ready(const hw::ConsoleInput& c, const std::string& mode) {
  using K = hw::ConsoleInput::Kind;
  const bool topic = c.kind == K::kTissueReady;
  const bool pedal = c.kind == K::kAcknowledgePedal && c.value;
  return (mode == "topic" && topic) || (mode == "pedal" && pedal) ||
         (mode == "any" && (topic || pedal));
}

std::optional<bool> verdict_of(const hw::ConsoleInput& c, const std::string& mode) {
  using K = hw::ConsoleInput::Kind;
  if ((mode == "topic" || mode == "any") && c.kind == K::kVerdict) return c.value;
  if ((mode == "pedal" || mode == "any") && c.value) {
    if (c.kind == K::kAcknowledgePedal) return true;
    if (c.kind == K::kHandBackPedal) return false;
  }
  return std::nullopt;
}

std::string ready_mode(const ProtocolStep& step, const Backend& backend) {
  if (!step.ready.empty()) return step.ready;
  return backend.kind == "dvrk" ? "topic" : "none";
}

// The goal files of a trial list, in order: files, and directories' goal-*.pcd by name.
std::vector<std::string> trial_goal_files(const std::string& source,
                                          const std::vector<std::string>& entries) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  for (const auto& entry : entries) {
    const std::string p = resolve_beside(source, entry);
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<std::string> found;
      for (const auto& f : fs::directory_iterator(p)) {
        const std::string name = f.path().filename().string();
        if (name.rfind("goal-", 0) == 0 && f.path().extension() == ".pcd")
          found.push_back(f.path().string());
      }
      std::sort(found.begin(), found.end());
      if (found.empty()) throw ConfigError(source + ": goals: " + p + " holds no goal-*.pcd");
      files.insert(files.end(), found.begin(), found.end());
    } else {
      files.push_back(p);
    }
  }
  // Two entries naming one goal would run it twice into one row; two goals of one file name
  // (from two folders) would share a trial's folder and row.
  for (std::size_t i = 0; i < files.size(); ++i)
    for (std::size_t j = i + 1; j < files.size(); ++j) {
      std::error_code ec;
      if (fs::weakly_canonical(files[i], ec) == fs::weakly_canonical(files[j], ec))
        throw ConfigError(source + ": goals: " + files[j] + " is listed twice");
      if (fs::path(files[i]).filename() == fs::path(files[j]).filename())
        throw ConfigError(source + ": goals: " + files[i] + " and " + files[j] +
                          " have one file name; a trial is named after its goal's file");
    }
  return files;
}

// The lab's "tissue reset, ready" before a trial: asked on the supervision topics, answered
// by the ready topic, the acknowledge pedal, or a scripted wait. The arm is held meanwhile.
void wait_for_ready(const ProtocolStep& p, const std::string& mode, Backend& be,
                    const std::string& goal, int trial, int trials,
                    const volatile std::sig_atomic_t* interrupt) {
  // Only an answer after the question counts: what came before is dropped first.
  if (mode != "none" && be.console_inputs) be.console_inputs->drain();
  if (be.supervision) be.supervision->trial_reset(goal, trial, trials);
  if (mode == "none") return;
  const auto t0 = std::chrono::steady_clock::now();
  auto waited = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  std::fprintf(stderr, "protocol: trial %d of %d (%s): reset the tissue, then say ready (%s)\n",
               trial, trials, goal.c_str(), mode.c_str());
  for (;;) {
    if (interrupt && *interrupt) return;
    if (mode == "after_s" && waited() >= p.ready_after_s) return;
    if (be.console_inputs)
      for (const hw::ConsoleInput& c : be.console_inputs->drain())
        if (says_ready(c, mode)) return;
    if (waited() >= p.ready_timeout_s)
      throw HardwareError("protocol: no 'tissue reset, ready' (" + mode + ") for trial " +
                          std::to_string(trial) + " within " + std::to_string(p.ready_timeout_s) +
                          " s (protocol.ready_timeout_s); the arm was held at the start pose");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the arm held
  }
}

// The operator's verdict on the trial just run ("is the shape right?"), or nothing when the
// protocol does not ask. The arm is held meanwhile.
std::optional<bool> ask_verdict(const ProtocolStep& p, Backend& be, const std::string& goal,
                                const volatile std::sig_atomic_t* interrupt) {
  if (p.verdict == "none") return std::nullopt;
  if (!be.console_inputs)
    throw ConfigError("protocol.verdict: " + p.verdict + " needs a backend with console inputs");
  be.console_inputs->drain();  // only an answer after the question counts
  if (be.supervision)
    be.supervision->event("protocol", "verdict: is the shape right? (" + goal + ")", 0, 0.0);
  std::fprintf(stderr, "protocol: %s: is the shape right? (%s)\n", goal.c_str(),
               p.verdict == "pedal" ? "acknowledge pedal: yes, hand-back pedal: no"
                                    : "std_msgs/Bool on protocol/verdict");
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    if (interrupt && *interrupt) return std::nullopt;
    for (const hw::ConsoleInput& c : be.console_inputs->drain())
      if (auto v = verdict_of(c, p.verdict)) return v;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >=
        p.verdict_timeout_s)
      throw HardwareError("protocol: no verdict (" + p.verdict + ") on " + goal + " within " +
                          std::to_string(p.verdict_timeout_s) + " s (protocol.verdict_timeout_s)");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

HeadlessResult run_protocol(const ProtocolRun& run, const config::AppConfig& cfg, Backend& be,
                            const SessionOptions& so, const std::string& out_dir,
                            const ProtocolHooks& hooks,
                            const volatile std::sig_atomic_t* interrupt) {
  namespace fs = std::filesystem;
  const ProtocolStep& p = run.step;
  const std::string ready = ready_mode(p, be);
  if (ready == "topic" && !be.supervision)
    throw ConfigError(run.source +
                      ": protocol.ready: topic needs ros.supervision_namespace (the "
                      "ready topic lives there)");
  // The ready and verdict topics act for the lab: read only when the config turns them on.
  if (be.kind == "dvrk" && !cfg.ros.protocol_topics && (ready == "topic" || p.verdict == "topic"))
    throw ConfigError(run.source + ": protocol." + (ready == "topic" ? "ready" : "verdict") +
                      ": topic needs ros.acting_topics.protocol: true (any node on the ROS "
                      "master could answer; docs/dvrk.md, section 4a)");
  if (ready == "pedal" && !be.console_inputs)
    throw ConfigError(run.source +
                      ": protocol.ready: pedal needs a backend with foot pedals (dvrk)");
  const std::string group = p.group.empty() ? p.phase : p.group;
  const std::vector<std::string>& files = run.goal_files;
  // Every goal is read and checked before the arm moves for the first one.
  std::vector<Pose> starts;
  for (const auto& f : files) {
    const cloud::GoalFile g = cloud::load_goal_file(f);
    if (!g.start_pose)
      throw ConfigError(f + ": a trial list needs captured goals (this file has no start_pose)");
    starts.push_back(*g.start_pose);
  }
  // Resume: the rows already in OUT stay as they are; a goal with a row of this phase is done.
  std::vector<TrialResult> rows;
  if (fs::exists(fs::path(out_dir) / "trials.jsonl")) rows = read_trials(out_dir);
  for (const auto& r : rows)
    if (r.phase.empty())
      throw ConfigError(out_dir +
                        "/trials.jsonl: holds trials that are not a protocol's (an eval "
                        "suite's?): give the protocol its own --out");
  auto done = [&](const std::string& goal) {
    return std::any_of(rows.begin(), rows.end(), [&](const TrialResult& r) {
      return r.phase == p.phase && fs::weakly_canonical(r.goal_file) == fs::weakly_canonical(goal);
    });
  };

  RunInfo info;
  info.suite = "protocol";
  info.suite_file = run.source;
  info.thresholds_file = cfg.servo.thresholds_file;
  info.meta = cfg.servo.meta;
  info.success_chamfer_mm = cfg.servo.success_chamfer_mm;
  auto write = [&] {
    info.groups.clear();
    info.group_info = nlohmann::json::object();
    int calibration = 0, supervised = 0, judged = 0, agreed = 0;
    for (const auto& r : rows) {
      if (r.camera_success && r.operator_success) {
        ++judged;
        agreed += *r.camera_success == *r.operator_success ? 1 : 0;
      }
      if (std::find(info.groups.begin(), info.groups.end(), r.group) == info.groups.end())
        info.groups.push_back(r.group);
      info.group_info[r.group] = {
          {"policy", "ensemble"}, {"phase", r.phase}, {"calibration", r.calibration}};
      (r.phase == "calibration" ? calibration : supervised) += 1;
    }
    info.protocol = {
        {"backend", be.kind},
        {"backend_description", be.description},
        {"trials", {{"calibration", calibration}, {"supervised", supervised}}},
        {"label", p.label},
        {"verdict", p.verdict},
        {"label_rule", p.label == "operator"
                           ? "intervention needed = the operator judged the policy-alone run's "
                             "shape wrong (the camera's verdict is kept beside it as "
                             "camera_success); supervised trials the meta-policy requested on are "
                             "labelled by a policy-alone run on the same goal after a tissue reset"
                           : "intervention needed = the policy alone ended above "
                             "success_chamfer_mm (the camera's full-resolution measure); "
                             "supervised trials the meta-policy requested on are labelled by a "
                             "policy-alone run on the same goal after a tissue reset"},
        {"last_phase", p.phase},
        // How often the operator and the camera agree on a label run's outcome.
        {"verdicts", {{"judged", judged}, {"camera_agrees", agreed}}}};
    write_run(rows, info, out_dir);
  };

  HeadlessResult all;
  const int n = static_cast<int>(files.size());
  // One episode on goal k into dir: the arm returned to the start, the lab's ready, the run.
  auto episode = [&](std::size_t k, const config::AppConfig& c, const std::string& dir) {
    const std::string& f = files[k];
    move_arm_to(cfg.servo, be, starts[k], f);
    if (!hooks.ready(f, static_cast<int>(k) + 1, n)) {
      HeadlessResult stopped;
      stopped.interrupted_by = interrupt && *interrupt ? static_cast<int>(*interrupt) : SIGINT;
      return stopped;
    }
    Backend trial = be;  // the same devices; this trial's goal
    apply_goal_file(trial, f, run.grasps_m);
    SessionOptions tso = so;
    tso.run_dir = dir;
    HeadlessResult r = hooks.episode(c, trial, tso);
    all.trial_records.push_back(r.record_path);
    all.record_path = r.record_path;
    all.summary = r.summary;
    all.ticks = r.ticks;
    all.wall_s = r.wall_s;
    for (const auto& failure : r.failures) all.failures.push_back(f + ": " + failure);
    all.expectations_met = all.expectations_met && r.expectations_met;
    all.interrupted_by = r.interrupted_by;
    return r;
  };
  // The label of a trial's policy-alone run: the camera's verdict, the operator's beside it,
  // and the one the protocol names deciding "intervention needed".
  auto label = [&](TrialResult& r, std::optional<bool> verdict) {
    r.camera_success = r.alone_success;
    r.operator_success = verdict;
    // The row names what decided: the operator only where the operator answered.
    const bool by_operator = p.label == "operator" && verdict.has_value();
    if (by_operator) r.alone_success = *verdict;
    r.label = by_operator ? "operator" : "camera";
  };
  config::AppConfig alone_cfg = cfg;
  alone_cfg.servo.meta.requests = RequestRule::kNever;  // checks and records, never requests
  for (std::size_t k = 0; k < files.size(); ++k) {
    const std::string& f = files[k];
    if (interrupt && *interrupt) break;
    if (done(f)) {
      ++all.trials_skipped;
      std::fprintf(stderr, "protocol: %s: done in an earlier run (%s phase), not repeated\n",
                   f.c_str(), p.phase.c_str());
      continue;
    }
    const std::string dir = fresh_trial_dir(out_dir, p.phase + "-" + fs::path(f).stem().string());
    TrialResult r;
    r.group = group;
    r.kind = "ensemble";
    r.phase = p.phase;
    r.calibration = p.phase == "calibration";
    r.goal_file = f;
    r.scenario = f;
    r.seed = static_cast<long>(k) + 1;
    r.label = p.label;
    r.run_dir = dir;
    if (p.phase == "calibration") {
      const HeadlessResult alone = episode(k, alone_cfg, dir + "/alone");
      if (alone.interrupted_by) break;  // an interrupted trial is no trial: no row
      fill_alone(r, alone);
      label(r, hooks.verdict(f));
      r.requested_at_step = request_step(r, cfg.servo.meta);
      r.requested = false;  // nobody was asked: the policy ran alone
    } else {
      const HeadlessResult sys = episode(k, cfg, dir + "/system");
      if (sys.interrupted_by) break;
      r.requested_at_step = sys.summary.requested_at_step;
      r.requested = sys.summary.requested_at_step.has_value();
      if (!r.requested) {
        fill_alone(r, sys);  // unrequested, the supervised run is the policy alone
        label(r, hooks.verdict(f));
      } else {
        fill_surgeon(r, sys);
        r.stop_surgeon_success = r.surgeon_success;
        r.stop_surgeon_distance_mm = r.surgeon_distance_mm;
        if (p.label_runs) {
          const HeadlessResult alone = episode(k, alone_cfg, dir + "/alone");
          if (alone.interrupted_by) break;
          fill_alone(r, alone);
          label(r, hooks.verdict(f));
        } else {
          r.label = "none";
        }
      }
    }
    r.system_success = r.requested && r.surgeon_success ? *r.surgeon_success : r.alone_success;
    r.system_distance_mm =
        r.requested && r.surgeon_distance_mm ? *r.surgeon_distance_mm : r.alone_distance_mm;
    if (r.label == "none") {
      // Without a label run nothing says whether the request was needed: the trial is kept
      // for the record and left out of the detection study.
      r.kind = "unlabelled";
    }
    rows.push_back(r);
    write();  // after every trial: a crash loses at most the trial it was in
  }
  all.summary_path = (fs::path(out_dir) / "summary.json").string();
  return all;
}

}  // namespace tissueguard::run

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

namespace {

// The protocol's checks of its inputs against the backend, before anything moves.
void check_protocol_inputs(const ProtocolRun& run, const config::AppConfig& cfg, Backend& be,
                           const std::string& ready) {
  const ProtocolStep& p = run.step;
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
}

// Every goal's start pose, each goal read and checked before the arm moves for the first one.
std::vector<Pose> start_poses(const std::vector<std::string>& files) {
  std::vector<Pose> starts;
  for (const auto& f : files) {
    const cloud::GoalFile g = cloud::load_goal_file(f);
    if (!g.start_pose)
      throw ConfigError(f + ": a trial list needs captured goals (this file has no start_pose)");
    starts.push_back(*g.start_pose);
  }
  return starts;
}

// The rows already in OUT (a resumed run): they stay as they are.
std::vector<TrialResult> earlier_rows(const std::string& out_dir) {
  std::vector<TrialResult> rows;
  if (std::filesystem::exists(std::filesystem::path(out_dir) / "trials.jsonl"))
    rows = read_trials(out_dir);
  for (const auto& r : rows)
    if (r.phase.empty())
      throw ConfigError(out_dir +
                        "/trials.jsonl: holds trials that are not a protocol's (an eval "
                        "suite's?): give the protocol its own --out");
  return rows;
}

const char* label_rule(const std::string& label) {
  return label == "operator"
             ? "intervention needed = the operator judged the policy-alone run's "
               "shape wrong (the camera's verdict is kept beside it as "
               "camera_success); supervised trials the meta-policy requested on are "
               "labelled by a policy-alone run on the same goal after a tissue reset"
             : "intervention needed = the policy alone ended above "
               "success_chamfer_mm (the camera's full-resolution measure); "
               "supervised trials the meta-policy requested on are labelled by a "
               "policy-alone run on the same goal after a tissue reset";
}

// One phase over a trial list: its rows (earlier ones kept), one trial at a time, the run
// directory written after each.
class ProtocolRunner {
 public:
  ProtocolRunner(const ProtocolRun& run, const config::AppConfig& cfg, Backend& be,
                 const SessionOptions& so, const std::string& out_dir, const ProtocolHooks& hooks,
                 const volatile std::sig_atomic_t* interrupt)
      : run_(run),
        p_(run.step),
        cfg_(cfg),
        be_(be),
        so_(so),
        out_dir_(out_dir),
        hooks_(hooks),
        interrupt_(interrupt),
        starts_(start_poses(run.goal_files)),
        rows_(earlier_rows(out_dir)) {
    alone_cfg_ = cfg;
    alone_cfg_.servo.meta.requests = RequestRule::kNever;  // checks and records, never requests
    info_.suite = "protocol";
    info_.suite_file = run.source;
    info_.thresholds_file = cfg.servo.thresholds_file;
    info_.meta = cfg.servo.meta;
    info_.success_chamfer_mm = cfg.servo.success_chamfer_mm;
    info_.loop = loop_levers_json(cfg.servo);
  }

  HeadlessResult run() {
    namespace fs = std::filesystem;
    const std::vector<std::string>& files = run_.goal_files;
    for (std::size_t k = 0; k < files.size(); ++k) {
      const std::string& f = files[k];
      if (interrupt_ && *interrupt_) break;
      if (done(f)) {
        ++all_.trials_skipped;
        std::fprintf(stderr, "protocol: %s: done in an earlier run (%s phase), not repeated\n",
                     f.c_str(), p_.phase.c_str());
        continue;
      }
      TrialResult r = new_row(k);
      if (!run_trial(k, r)) break;  // an interrupted trial is no trial: no row
      rows_.push_back(r);
      write();  // after every trial: a crash loses at most the trial it was in
    }
    all_.summary_path = (fs::path(out_dir_) / "summary.json").string();
    return all_;
  }

 private:
  // Whether goal `goal` has a row of this phase (done in an earlier run).
  bool done(const std::string& goal) const {
    namespace fs = std::filesystem;
    return std::any_of(rows_.begin(), rows_.end(), [&](const TrialResult& r) {
      return r.phase == p_.phase && fs::weakly_canonical(r.goal_file) == fs::weakly_canonical(goal);
    });
  }

  TrialResult new_row(std::size_t k) const {
    const std::string& f = run_.goal_files[k];
    TrialResult r;
    r.group = p_.group.empty() ? p_.phase : p_.group;
    r.kind = "ensemble";
    r.phase = p_.phase;
    r.calibration = p_.phase == "calibration";
    r.goal_file = f;
    r.scenario = f;
    r.seed = static_cast<long>(k) + 1;
    r.label = p_.label;
    r.run_dir =
        fresh_trial_dir(out_dir_, p_.phase + "-" + std::filesystem::path(f).stem().string());
    return r;
  }

  // Trial k's runs into its row; false when a run was interrupted.
  bool run_trial(std::size_t k, TrialResult& r) {
    const std::string& f = run_.goal_files[k];
    const std::string& dir = r.run_dir;
    if (p_.phase == "calibration") {
      const HeadlessResult alone = episode(k, alone_cfg_, dir + "/alone");
      if (alone.interrupted_by) return false;
      fill_alone(r, alone);
      label(r, hooks_.verdict(f));
      r.requested_at_step = request_step(r, cfg_.servo.meta);
      r.requested = false;  // nobody was asked: the policy ran alone
    } else {
      const HeadlessResult sys = episode(k, cfg_, dir + "/system");
      if (sys.interrupted_by) return false;
      r.requested_at_step = sys.summary.requested_at_step;
      r.requested = sys.summary.requested_at_step.has_value();
      if (!r.requested) {
        fill_alone(r, sys);  // unrequested, the supervised run is the policy alone
        label(r, hooks_.verdict(f));
      } else {
        fill_surgeon(r, sys);
        r.stop_surgeon_success = r.surgeon_success;
        r.stop_surgeon_distance_mm = r.surgeon_distance_mm;
        if (p_.label_runs) {
          const HeadlessResult alone = episode(k, alone_cfg_, dir + "/alone");
          if (alone.interrupted_by) return false;
          fill_alone(r, alone);
          label(r, hooks_.verdict(f));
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
    return true;
  }

  // One episode on goal k into dir: the arm returned to the start, the lab's ready, the run.
  HeadlessResult episode(std::size_t k, const config::AppConfig& c, const std::string& dir) {
    const std::string& f = run_.goal_files[k];
    const int n = static_cast<int>(run_.goal_files.size());
    move_arm_to(cfg_.servo, be_, starts_[k], f);
    if (!hooks_.ready(f, static_cast<int>(k) + 1, n)) {
      HeadlessResult stopped;
      stopped.interrupted_by = interrupt_ && *interrupt_ ? static_cast<int>(*interrupt_) : SIGINT;
      return stopped;
    }
    Backend trial = be_;  // the same devices; this trial's goal
    apply_goal_file(trial, f, run_.grasps_m);
    SessionOptions tso = so_;
    tso.run_dir = dir;
    HeadlessResult r = hooks_.episode(c, trial, tso);
    all_.trial_records.push_back(r.record_path);
    all_.record_path = r.record_path;
    all_.summary = r.summary;
    all_.ticks = r.ticks;
    all_.wall_s = r.wall_s;
    for (const auto& failure : r.failures) all_.failures.push_back(f + ": " + failure);
    all_.expectations_met = all_.expectations_met && r.expectations_met;
    all_.interrupted_by = r.interrupted_by;
    return r;
  }

  // The label of a trial's policy-alone run: the camera's verdict, the operator's beside it,
  // and the one the protocol names deciding "intervention needed".
  void label(TrialResult& r, std::optional<bool> verdict) const {
    r.camera_success = r.alone_success;
    r.operator_success = verdict;
    // The row names what decided: the operator only where the operator answered.
    const bool by_operator = p_.label == "operator" && verdict.has_value();
    if (by_operator) r.alone_success = *verdict;
    r.label = by_operator ? "operator" : "camera";
  }

  void write() {
    info_.groups.clear();
    info_.group_info = nlohmann::json::object();
    int calibration = 0, supervised = 0, judged = 0, agreed = 0;
    for (const auto& r : rows_) {
      if (r.camera_success && r.operator_success) {
        ++judged;
        agreed += *r.camera_success == *r.operator_success ? 1 : 0;
      }
      if (std::find(info_.groups.begin(), info_.groups.end(), r.group) == info_.groups.end())
        info_.groups.push_back(r.group);
      info_.group_info[r.group] = {
          {"policy", "ensemble"}, {"phase", r.phase}, {"calibration", r.calibration}};
      (r.phase == "calibration" ? calibration : supervised) += 1;
    }
    info_.protocol = {{"backend", be_.kind},
                      {"backend_description", be_.description},
                      {"trials", {{"calibration", calibration}, {"supervised", supervised}}},
                      {"label", p_.label},
                      {"verdict", p_.verdict},
                      {"label_rule", label_rule(p_.label)},
                      {"last_phase", p_.phase},
                      // How often the operator and the camera agree on a label run's outcome.
                      {"verdicts", {{"judged", judged}, {"camera_agrees", agreed}}}};
    write_run(rows_, info_, out_dir_);
  }

  const ProtocolRun& run_;
  const ProtocolStep& p_;
  const config::AppConfig& cfg_;
  config::AppConfig alone_cfg_;
  Backend& be_;
  const SessionOptions& so_;
  const std::string& out_dir_;
  const ProtocolHooks& hooks_;
  const volatile std::sig_atomic_t* interrupt_;
  std::vector<Pose> starts_;
  std::vector<TrialResult> rows_;
  RunInfo info_;
  HeadlessResult all_;
};

}  // namespace

HeadlessResult run_protocol(const ProtocolRun& run, const config::AppConfig& cfg, Backend& be,
                            const SessionOptions& so, const std::string& out_dir,
                            const ProtocolHooks& hooks,
                            const volatile std::sig_atomic_t* interrupt) {
  check_protocol_inputs(run, cfg, be, ready_mode(run.step, be));
  return ProtocolRunner(run, cfg, be, so, out_dir, hooks, interrupt).run();
}

}  // namespace tissueguard::run

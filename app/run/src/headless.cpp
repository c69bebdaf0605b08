#include "tissueguard/run/headless.h"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <thread>

#include "tissueguard/cloud/goal_file.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/config/section.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_record.h"
#include "tissueguard/io/output.h"
#include "tissueguard/io/yaml_file.h"
#include "tissueguard/loop/goal_capture.h"
#include "tissueguard/loop/session.h"
#include "tissueguard/loop/tick_pacer.h"
#include "tissueguard/run/evaluation.h"
#include "tissueguard/run/open_session.h"
#include "tissueguard/run/protocol.h"
#if defined(HAVE_TG_RENDER) && __has_include("tissueguard/run/snapshot_writer.h")
#define TG_SNAPSHOTS 1
#include "tissueguard/run/snapshot_writer.h"
#endif

namespace tissueguard::run {

// The session, its backends and goal capture are the loop's (tg_ui); run modes drive them.
using namespace loop;

namespace {

// An optional setting: left unset when the key is absent, else read and checked.
template <typename T, typename... Range>
void optional_field(config::Section& x, const std::string& key, std::optional<T>& out,
                    Range... range) {
  if (!x.has(key)) return;
  T v{};
  x.field(key, v, range...);
  out = v;
}

// protocol: one trial list's phase, its ready and verdict inputs and its label.
void bind_protocol(config::Section& s, HeadlessScript& h) {
  auto p = s.child("protocol");
  ProtocolStep ps;
  p.choice("phase", ps.phase, {"calibration", "supervised"});
  p.field("group", ps.group);
  p.choice("ready", ps.ready, {"", "topic", "pedal", "after_s", "none"});
  p.field("ready_after_s", ps.ready_after_s, {0, 3600});
  p.field("ready_timeout_s", ps.ready_timeout_s, {0.1, 86400});
  p.field("label_runs", ps.label_runs);
  p.choice("verdict", ps.verdict, {"none", "topic", "pedal"});
  p.field("verdict_timeout_s", ps.verdict_timeout_s, {0.1, 86400});
  p.choice("label", ps.label, {"camera", "operator"});
  if (ps.label == "operator" && ps.verdict == "none")
    p.fail("label", "label: operator needs the operator's verdict (verdict: topic or pedal)");
  p.finish();
  if (h.goals.empty()) s.fail("protocol", "a protocol runs over a trial list: add goals:");
  if (ps.group.find('/') != std::string::npos || ps.group == "." || ps.group == "..")
    s.fail("protocol", "group: '" + ps.group + "' must be a plain name");
  h.protocol = ps;
}

// meta_policy: what the script's own thresholds and checks replace.
void bind_meta_policy(config::Section& s, HeadlessScript& h) {
  auto m = s.child("meta_policy");
  m.choice("mode", h.mode, {"", "position", "rotation", "both", "either"});
  if (m.has("position_threshold_mm2")) {
    double v = 0;
    m.field("position_threshold_mm2", v, {-1e6, 1e6});
    h.position_threshold_mm2 = v;
  }
  if (m.has("rotation_threshold_rad")) {
    double v = 0;
    m.field("rotation_threshold_rad", v, {-10, 10});
    h.rotation_threshold_rad = v;
  }
  auto flag = [&m](const char* key, std::optional<bool>& out) {
    if (!m.has(key)) return;
    bool v = false;
    m.field(key, v);
    out = v;
  };
  auto number = [&m](const char* key, std::optional<double>& out, double lo, double hi) {
    if (!m.has(key)) return;
    double v = 0;
    m.field(key, v, {lo, hi});
    out = v;
  };
  flag("completion_check", h.completion_check);
  number("completion_threshold_mm2", h.completion_threshold_mm2, 0, 1e6);
  flag("progress_check", h.progress_check);
  number("progress_min_ratio", h.progress_min_ratio, -10, 10);
  // A script that states thresholds for the slope check also says at which steps it is made:
  // the shipped calibration may have it off.
  m.choice("steps", h.steps, {"", "first", "every", "none"});
  flag("view_check", h.view_check);
  number("view_min_ratio", h.view_min_ratio, -10, 10);
  m.finish();
}

ScriptEvent bind_event(config::Section& e) {
  ScriptEvent ev;
  if (e.has("at_step")) {
    int v = 0;
    e.field("at_step", v, {0, 1000000});
    ev.at_step = v;
  }
  if (e.has("at_time_s")) {
    double v = 0;
    e.field("at_time_s", v, {0, 1e6});
    ev.at_time_s = v;
  }
  if (e.has("at_state")) {
    std::string st;
    e.choice("at_state", st, {"AUTONOMOUS", "REQUESTED", "TELEOP", "HOLD", "DONE"});
    ev.at_state = supervisor_state_from_string(st);
    e.field("after_s", ev.after_s, {0, 1e6});
  }
  if (!ev.at_step && !ev.at_time_s && !ev.at_state)
    e.fail("at_step", "an event needs at_step, at_time_s or at_state");
  e.require("action");
  e.choice(
      "action", ev.action,
      {"acknowledge", "hand_back", "estop", "resume", "delegate", "fault", "pedal", "presence"});
  if (ev.action == "pedal") {
    e.require("pedal");
    e.choice("pedal", ev.pedal, {"acknowledge", "hand_back"});
    e.field("pressed", ev.pressed);
  }
  if (ev.action == "presence") {
    e.require("present");
    e.field("present", ev.present);
  }
  e.field("fault", ev.fault);
  e.field("value", ev.value, {0, 1e6});
  if (ev.action == "fault") {
    // The simulated backend's fault names (hw/sim/include/tissueguard/hw/sim/sim_backend.h).
    const std::vector<std::string> known = {
        "camera_dropout", "camera_freeze",  "camera_latency",      "arm_fault",    "arm_disconnect",
        "arm_lag",        "left_arm_fault", "left_arm_disconnect", "left_arm_lag", "clear"};
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    if (ev.fault.empty()) e.fail("fault", "action fault needs a fault name (" + list + ")");
    if (std::find(known.begin(), known.end(), ev.fault) == known.end())
      e.fail("fault", "'" + ev.fault + "' is not one of: " + list);
  }
  e.finish();
  return ev;
}

void bind_expect(config::Section& s, Expectations& expect) {
  auto x = s.child("expect");
  optional_field(x, "request", expect.request);
  optional_field(x, "request_by_step", expect.request_by_step, config::Range{0, 1000000});
  if (x.has("final_state")) {
    std::string v;
    x.choice("final_state", v, {"AUTONOMOUS", "REQUESTED", "TELEOP", "HOLD", "DONE"});
    expect.final_state = v;
  }
  optional_field(x, "success", expect.success);
  optional_field(x, "hold_reason_contains", expect.hold_reason_contains);
  optional_field(x, "max_steps_after_request", expect.max_steps_after_request,
                 config::Range{0, 1000000});
  x.finish();
}

}  // namespace

HeadlessScript load_headless_script(const std::string& path) {
  YAML::Node root = io::load_yaml_file(path);
  config::Section s(root, path, "");
  HeadlessScript h;
  h.file = path;
  s.path_field("config", h.config);
  s.path_field("scenario", h.scenario);
  s.path_field("thresholds", h.thresholds);
  s.choice("backend", h.backend, {"sim", "replay", "dvrk"});
  s.path_field("replay", h.replay);
  s.path_field("goal", h.goal);
  if (s.has("grasp")) {
    // One x, y, z per autonomous arm [m, base frame].
    std::vector<double> g;
    s.list("grasp", g, 3, 6, {-2, 2});
    if (g.size() % 3 != 0) s.fail("grasp", "expected x, y, z [m] per arm (3 or 6 numbers)");
    for (std::size_t i = 0; i + 2 < g.size(); i += 3)
      h.grasps_m.emplace_back(g[i], g[i + 1], g[i + 2]);
  }
  if (s.has("capture")) {
    auto c = s.child("capture");
    CaptureStep cs;
    c.field("teleop_s", cs.teleop_s, {0, 3600});
    c.choice("return", cs.return_mode, {"move", "surgeon", "none"});
    c.field("directory", cs.directory);
    c.finish();
    if (!h.goal.empty())
      s.fail("goal", "goal: and capture: exclude each other (the capture makes the goal)");
    h.capture = cs;
  }
  s.string_list("goals", h.goals);
  if (!h.goals.empty() && (h.capture || !h.goal.empty()))
    s.fail("goals", "a trial list (goals:) excludes goal: and capture:");
  if (h.backend == "dvrk" && !h.capture && h.goals.empty()) {
    if (h.goal.empty())
      s.fail("goal", "backend dvrk needs goal: F.pcd (the goal cloud, base frame) or capture:");
  }
  s.field("trial_seed", h.trial_seed, {0, 4294967295.0});
  s.choice("surgeon", h.surgeon, {"simulated", "none", "scripted"});
  s.field("acknowledge_after_s", h.acknowledge_after_s, {0, 3600});
  s.field("hand_back_after_teleop", h.hand_back_after_teleop);
  s.field("teleop_for_s", h.teleop_for_s, {0, 3600});
  s.field("max_ticks", h.max_ticks, {1, 1000000});
  optional_field(s, "max_time_s", h.max_time_s, config::Range{0.001, 1e7});
  if (s.has("protocol")) bind_protocol(s, h);
  if (s.has("meta_policy")) bind_meta_policy(s, h);
  for (auto& e : s.children("events")) h.events.push_back(bind_event(e));
  if (s.has("expect")) bind_expect(s, h.expect);
  s.finish();
  return h;
}

bool continues_protocol_run(const HeadlessScript& script, const std::string& out_dir) {
  return !script.goals.empty() && is_protocol_run_dir(out_dir);
}

namespace {
volatile std::sig_atomic_t g_interrupt = 0;
void on_interrupt(int sig) { g_interrupt = sig; }

// The setup state, scripted: begin, let the surgeon drive, capture, return, reload the
// written file as the episode's goal. Returns the file.
std::string run_capture_step(const CaptureStep& c, const config::AppConfig& cfg, Backend& be,
                             const std::string& out_dir,
                             const std::vector<Eigen::Vector3d>& grasps) {
  namespace fs = std::filesystem;
  std::string dir = c.directory.empty() ? (fs::path(out_dir) / "goals").string() : c.directory;
  if (fs::path(dir).is_relative() && !c.directory.empty()) dir = (fs::path(out_dir) / dir).string();
  GoalCapture cap(cfg.servo, be, dir, be.kind == "dvrk" ? cfg.ros.camera_topic : be.description);
  cap.begin();
  const double period = be.fast ? 1.0 / cfg.servo.rate_hz : std::min(0.05, 1.0 / cfg.servo.rate_hz);
  auto wait_s = [&](double seconds, const std::function<bool()>& done) {
    const auto wall0 = std::chrono::steady_clock::now();
    const double t0 = be.now_s();
    for (;;) {
      cap.poll();
      if (done && done()) return true;
      const double waited =
          be.fast ? be.now_s() - t0
                  : std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
      if (waited >= seconds) return false;
      if (!be.fast) std::this_thread::sleep_for(std::chrono::duration<double>(period));
    }
  };
  wait_s(c.teleop_s, {});
  const std::string path = cap.capture();
  if (c.return_mode == "move") {
    if (!cap.request_return()) throw HardwareError("capture: " + cap.snapshot().message);
    wait_s(cfg.servo.capture.return_timeout_s + 1.0,
           [&] { return cap.at_start() || cap.phase() == SetupPhase::kHeld; });
    if (!cap.at_start()) throw HardwareError("capture: " + cap.snapshot().message);
  } else if (c.return_mode == "surgeon") {
    // The script's surgeon brings the tissue back: wait until the tool is at the start.
    const bool back = wait_s(cfg.servo.capture.return_timeout_s, [&] {
      return cap.snapshot().distance_to_start_m <= cfg.servo.capture.return_tolerance_m;
    });
    if (!back)
      throw HardwareError("capture: the surgeon did not bring the arm back to the start pose");
  }
  apply_goal_file(be, path, grasps);  // reloaded from the file, as a later session would
  return path;
}

}  // namespace

HeadlessResult run_headless(const HeadlessScript& script, const std::string& out_dir) {
  const std::string config_path = script.config.empty()
                                      ? config::default_config_path()
                                      : resolve_beside(script.file, script.config);
  config::AppConfig cfg = config::load_app_config(config_path);
  if (!script.scenario.empty()) cfg.scenario = resolve_beside(script.file, script.scenario);
  g_interrupt = 0;
  auto old_int = std::signal(SIGINT, on_interrupt);
  auto old_term = std::signal(SIGTERM, on_interrupt);
  try {
    HeadlessResult r = run_headless(script, cfg, out_dir, &g_interrupt);
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
    return r;
  } catch (...) {
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
    throw;
  }
}

namespace {
// Fires the script's events that are due at `now` on the session clock (each once).
void fire_due_events(Session& session, std::vector<ScriptEvent>& events, double now,
                     double started_s) {
  for (auto& e : events) {
    if (e.done) continue;
    // Times are the episode's: from its start on the session clock (a dVRK's clock runs
    // from the node's start, a trial list's from its first trial).
    bool due = (e.at_step && session.step() >= *e.at_step) ||
               (e.at_time_s && now - started_s >= *e.at_time_s);
    if (e.at_state && session.state() == *e.at_state) {
      const SessionSnapshot snap = session.snapshot();
      due = due || (snap.state == *e.at_state && now - snap.state_since_s >= e.after_s);
    }
    if (!due) continue;
    e.done = true;
    if (e.action == "acknowledge")
      session.acknowledge();
    else if (e.action == "hand_back")
      session.hand_back();
    else if (e.action == "estop")
      session.estop();
    else if (e.action == "resume")
      session.resume();
    else if (e.action == "delegate")
      session.delegate_to_simulated_surgeon();
    else if (e.action == "fault")
      session.inject_fault(e.fault, e.value);
    else if (e.action == "pedal")
      session.pedal(e.pedal == "acknowledge" ? PedalAction::kAcknowledge : PedalAction::kHandBack,
                    e.pressed);
    else if (e.action == "presence")
      session.set_operator_present(e.present);
  }
}

// A replay that does not reproduce its record says so, in numbers (and on stderr).
nlohmann::json replay_summary(const hw::ReplayProbe& replay) {
  const std::size_t n = replay.divergences();
  const std::size_t replay_torn_bytes = replay.torn_frame_bytes();
  if (n > 0)
    std::fprintf(stderr,
                 "tissueguard headless: the replay's commands differ from the record "
                 "at %zu step(s)\n",
                 n);
  if (replay_torn_bytes > 0)
    std::fprintf(stderr,
                 "tissueguard headless: frames.bin ends in a torn tail of %zu bytes "
                 "(no step refers to it)\n",
                 replay_torn_bytes);
  return {{"divergences", n}, {"torn_frame_bytes", replay_torn_bytes}};
}

// Where the run missed the script's expectations: r.failures, r.expectations_met.
void check_expectations(const Expectations& x, const Session& session, const SurgeonDriver& surgeon,
                        HeadlessResult& r) {
  auto fail = [&](const std::string& what) {
    r.expectations_met = false;
    r.failures.push_back(what);
  };
  const bool requested = r.summary.requested_at_step.has_value();
  if (x.request && *x.request != requested)
    fail(std::string("expected ") + (*x.request ? "a" : "no") + " request, got " +
         (requested ? "one" : "none"));
  if (x.request_by_step && (!requested || *r.summary.requested_at_step > *x.request_by_step))
    fail("expected a request by step " + std::to_string(*x.request_by_step));
  const std::string final_state = to_string(session.state());
  if (x.final_state && *x.final_state != final_state)
    fail("expected final state " + *x.final_state + ", got " + final_state);
  if (x.success) {
    if (!r.summary.success)
      fail("expected success to be known");
    else if (*r.summary.success != *x.success)
      fail(std::string("expected ") + (*x.success ? "success" : "failure"));
  }
  if (x.hold_reason_contains) {
    bool found = false;
    for (const auto& h : r.summary.handover)
      if (h.to == "HOLD" && h.reason.find(*x.hold_reason_contains) != std::string::npos)
        found = true;
    if (!found) fail("expected a HOLD whose reason contains '" + *x.hold_reason_contains + "'");
  }
  if (x.max_steps_after_request && surgeon.requested() &&
      session.step() - surgeon.steps_at_first_request() > *x.max_steps_after_request)
    fail("autonomous steps after the request: " +
         std::to_string(session.step() - surgeon.steps_at_first_request()));
}

HeadlessResult run_episode(const HeadlessScript& script, const config::AppConfig& cfg, Backend be,
                           const SessionOptions& so, const std::string& captured,
                           const volatile std::sig_atomic_t* interrupt);
HeadlessResult run_trial_list(const HeadlessScript& script, const config::AppConfig& cfg,
                              Backend& be, const SessionOptions& so, const std::string& out_dir,
                              const volatile std::sig_atomic_t* interrupt);
}  // namespace

HeadlessResult run_headless(const HeadlessScript& script, config::AppConfig cfg,
                            const std::string& out_dir,
                            const volatile std::sig_atomic_t* interrupt) {
  cfg.backend = script.backend;
  if (!script.thresholds.empty()) {
    cfg.servo.thresholds_file = resolve_beside(script.file, script.thresholds);
    config::apply_thresholds_file(cfg.servo.thresholds_file, cfg.servo.meta);
  }
  if (!script.mode.empty()) cfg.servo.meta.mode = threshold_mode_from_string(script.mode);
  if (script.position_threshold_mm2)
    cfg.servo.meta.position_threshold_mm2 = *script.position_threshold_mm2;
  if (script.rotation_threshold_rad)
    cfg.servo.meta.rotation_threshold_rad = *script.rotation_threshold_rad;
  if (script.completion_check) cfg.servo.meta.completion_check = *script.completion_check;
  if (script.completion_threshold_mm2)
    cfg.servo.meta.completion_threshold_mm2 = *script.completion_threshold_mm2;
  if (script.progress_check) cfg.servo.meta.progress_check = *script.progress_check;
  if (script.progress_min_ratio) cfg.servo.meta.progress_min_ratio = *script.progress_min_ratio;
  if (!script.steps.empty()) cfg.servo.meta.steps = check_steps_from_string(script.steps);
  if (script.view_check) cfg.servo.meta.view_check = *script.view_check;
  if (script.view_min_ratio) cfg.servo.meta.view_min_ratio = *script.view_min_ratio;

  SessionOptions so;
  so.run_dir = out_dir;
  so.scenario_name = cfg.scenario;
  so.backend.trial_seed = static_cast<std::uint64_t>(script.trial_seed);
  so.backend.replay_file = script.replay.empty() ? "" : resolve_beside(script.file, script.replay);
  so.backend.goal_file = script.goal.empty() ? "" : resolve_beside(script.file, script.goal);
  so.backend.grasps_m = script.grasps_m;
  so.backend.capture_goal = script.capture.has_value() || !script.goals.empty();
  so.keyboard_teleop = false;  // the simulated surgeon drives in TELEOP
  Backend be = make_backend(cfg, so.backend);
  if (!script.goals.empty()) return run_trial_list(script, cfg, be, so, out_dir, interrupt);
  std::string captured;
  if (script.capture)
    captured = run_capture_step(*script.capture, cfg, be, out_dir, script.grasps_m);
  HeadlessResult r = run_episode(script, cfg, std::move(be), so, captured, interrupt);
  r.captured_goal = captured;
  return r;
}

namespace {

HeadlessResult run_episode(const HeadlessScript& script, const config::AppConfig& cfg, Backend be,
                           const SessionOptions& so, const std::string& captured,
                           const volatile std::sig_atomic_t* interrupt) {
  const std::string& out_dir = so.run_dir;
  // A real-time backend ticks as the console does, at servo.rate_hz; fast mode back to back.
  const bool paced = !be.fast;
  hw::ReplayProbe* const replay = be.replay;  // lives as long as the session's backend
  auto opened = open_session(cfg, std::move(be), so);
  Session& session = *opened;
  SurgeonDriver surgeon({script.surgeon == "simulated", script.acknowledge_after_s,
                         script.hand_back_after_teleop, script.teleop_for_s});

  std::vector<ScriptEvent> events = script.events;
  // An interrupt ends the run between ticks, with the arm held and a summary that says so.
  auto interrupted = [interrupt] { return interrupt ? static_cast<int>(*interrupt) : 0; };
  const double started_s = session.now_s();
  const auto wall0 = std::chrono::steady_clock::now();
  // Started with the loop, not before the session's set-up (which may take seconds).
  std::optional<TickPacer> pacer;
  if (paced) pacer.emplace(cfg.servo.rate_hz);
  int ticks = 0;
  bool timed_out = false;
  for (; ticks < script.max_ticks && !interrupted(); ++ticks) {
    const double now = session.now_s();
    if (script.max_time_s && now - started_s >= *script.max_time_s) {
      timed_out = true;
      break;
    }
    fire_due_events(session, events, now, started_s);
    surgeon.before_tick(session);
    if (!session.tick()) break;
    if (pacer) pacer->wait();
  }

  HeadlessResult r;
  r.ticks = ticks;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  r.interrupted_by = interrupted();
  if (r.interrupted_by) session.interrupt(r.interrupted_by == SIGINT ? "SIGINT" : "SIGTERM");
  r.record_path = session.record_path();
  r.summary_path = (std::filesystem::path(out_dir) / "summary.json").string();
  r.summary = session.summary();
  if (r.interrupted_by) r.summary.interrupted = r.interrupted_by == SIGINT ? "SIGINT" : "SIGTERM";
  nlohmann::json summary = io::to_json(r.summary);
  summary["script"] = script.file;
  if (!captured.empty()) summary["captured_goal"] = captured;
  summary["ticks_bounded"] = !session.finished() && !r.interrupted_by && !timed_out;
  summary["time_bounded"] = timed_out && !session.finished();
  summary["ticks"] = ticks;
  summary["started_s"] = started_s;  // the loop's start on the session clock: events count from it
  summary["paced_hz"] = pacer ? nlohmann::json(cfg.servo.rate_hz) : nlohmann::json(nullptr);
  if (replay) summary["replay"] = replay_summary(*replay);
  std::string output_failure;  // a file of the run that could not be written
#ifdef TG_SNAPSHOTS
  try {
    summary["snapshot"] = write_final_snapshot(session, cfg, out_dir);
  } catch (const io::OutputError& e) {
    summary["snapshot_error"] = e.what();
    output_failure = e.what();
  } catch (const std::exception& e) {
    summary["snapshot_error"] = e.what();
  }
#endif

  check_expectations(script.expect, session, surgeon, r);
  summary["expectations_met"] = r.expectations_met;
  summary["expectation_failures"] = r.failures;
  io::write_file(r.summary_path, summary.dump(2) + "\n");
  // The summary is written first, so that it says what happened; the run still fails.
  if (!output_failure.empty()) throw io::OutputError(output_failure);
  return r;
}

HeadlessResult run_trial_list(const HeadlessScript& script, const config::AppConfig& cfg,
                              Backend& be, const SessionOptions& so, const std::string& out_dir,
                              const volatile std::sig_atomic_t* interrupt) {
  ProtocolRun run;
  run.source = script.file;
  run.goal_files = trial_goal_files(script.file, script.goals);
  run.grasps_m = script.grasps_m;
  run.step = script.protocol.value_or(ProtocolStep{});
  const std::string ready = !run.step.ready.empty() ? run.step.ready
                            : be.kind == "dvrk"     ? "topic"
                                                    : "none";
  ProtocolHooks hooks;
  hooks.episode = [&](const config::AppConfig& c, Backend trial, const SessionOptions& tso) {
    return run_episode(script, c, std::move(trial), tso, "", interrupt);
  };
  hooks.ready = [&](const std::string& goal, int trial, int trials) {
    wait_for_ready(run.step, ready, be, goal, trial, trials, interrupt);
    return !(interrupt && *interrupt);
  };
  hooks.verdict = [&](const std::string& goal) {
    return ask_verdict(run.step, be, goal, interrupt);
  };
  return run_protocol(run, cfg, be, so, out_dir, hooks, interrupt);
}

}  // namespace

}  // namespace tissueguard::run

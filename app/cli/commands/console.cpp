// tissueguard console: the surgeon's ncurses screen over a live session (the default
// subcommand).
#if defined(HAVE_TG_UI)  // built only when the libraries it needs are in the tree
#include "tissueguard/ui/console.h"

#include <unistd.h>

#include <csignal>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <limits>
#include <sstream>

#include "command.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/config/scenario.h"
#include "tissueguard/io/output.h"
#include "tissueguard/loop/goal_capture.h"
#include "tissueguard/loop/session.h"
#include "tissueguard/run/console_settings.h"
#include "tissueguard/run/open_session.h"
#include "tissueguard/run/protocol.h"
#include "tissueguard/ui/setup_screen.h"
#include "tissueguard/ui/trial_prompt.h"

namespace tissueguard::cli {
namespace {

// One episode on the console's screen: the session runs while the surgeon watches; the
// console ends it with q. An episode left before its end (q while it runs, a signal) is no
// trial: the session holds the arm and records why.
struct ConsoleEpisode {
  run::HeadlessResult result;
  int status{0};  ///< run_console's: 0 after a quit, 128 + signal
};
ConsoleEpisode console_episode(const config::AppConfig& cfg, loop::Backend backend,
                               const loop::SessionOptions& so, const ui::ConsoleOptions& opt,
                               bool trial_of_a_list) {
  auto opened = run::open_session(cfg, std::move(backend), so);
  loop::Session& session = *opened;
  session.set_screen_hold(true);  // until the console has drawn the state once
  session.start();
  ui::SessionPort<loop::Session> port(session);
  const int rc = ui::run_console(port, opt);
  session.stop();
  run::HeadlessResult r;
  if (trial_of_a_list && !session.finished()) {
    r.interrupted_by = rc > 128 ? rc - 128 : SIGINT;
    session.interrupt(rc > 128 ? "signal " + std::to_string(rc - 128) : "quit before the end");
  }
  r.summary = session.summary();
  r.record_path = session.record_path();
  return {r, rc};
}

// An answer to the prompt from the backend: the ready topic or the acknowledge pedal for
// "ready"; the verdict topic, or the acknowledge (yes) and hand-back (no) pedals.
std::optional<ui::PromptAnswer> backend_answer(loop::Backend& be, ui::PromptQuestion q) {
  if (!be.console_inputs) return std::nullopt;
  for (const hw::ConsoleInput& c : be.console_inputs->drain()) {
    if (q == ui::PromptQuestion::kReady && run::says_ready(c, "any"))
      return ui::PromptAnswer::kReady;
    if (q == ui::PromptQuestion::kVerdict)
      if (auto v = run::verdict_of(c, "any"))
        return *v ? ui::PromptAnswer::kYes : ui::PromptAnswer::kNo;
  }
  return std::nullopt;
}

// A trial list on the console (--goals): the paper's protocol with the operator at the
// keyboard, into the run directory --record. Returns the exit status.
int run_trial_list(const config::AppConfig& cfg, loop::Backend& backend,
                   const loop::SessionOptions& so, const ui::ConsoleOptions& opt,
                   run::ProtocolRun list) {
  int signal = 0;
  bool stopped = false;
  run::ProtocolHooks hooks;
  hooks.episode = [&](const config::AppConfig& c, loop::Backend trial,
                      const loop::SessionOptions& tso) {
    const ConsoleEpisode e = console_episode(c, std::move(trial), tso, opt, true);
    if (e.status > 128) signal = e.status - 128;
    return e.result;
  };
  hooks.ready = [&](const std::string& goal, int k, int n) {
    backend_answer(backend, ui::PromptQuestion::kReady);  // only an answer after the question
    if (backend.supervision) backend.supervision->trial_reset(goal, k, n);
    ui::TrialPrompt p;
    p.question = ui::PromptQuestion::kReady;
    p.title = opt.title + "  trial " + std::to_string(k) + " of " + std::to_string(n) + "  (" +
              list.step.phase + " phase)";
    p.lines = {"Reset the tissue to its start shape for " + goal + ".",
               "The arm is at this goal's start pose and held.",
               "Then press Enter (or the acknowledge pedal, or the ready topic).",
               "Trials already in the run directory are not repeated."};
    p.external = [&] { return backend_answer(backend, ui::PromptQuestion::kReady); };
    const ui::PromptResult r = ui::run_trial_prompt(p);
    signal = r.signal;
    stopped = !r.answer || *r.answer == ui::PromptAnswer::kStop;
    return !stopped;
  };
  hooks.verdict = [&](const std::string& goal) -> std::optional<bool> {
    if (list.step.verdict == "none" || stopped) return std::nullopt;
    backend_answer(backend, ui::PromptQuestion::kVerdict);
    ui::TrialPrompt p;
    p.question = ui::PromptQuestion::kVerdict;
    p.title = opt.title + "  verdict";
    p.lines = {"Is the shape right? (" + goal + ")",
               "The camera's measure is recorded beside your answer; the run directory names",
               "which of the two decides whether an intervention was needed (--label)."};
    p.external = [&] { return backend_answer(backend, ui::PromptQuestion::kVerdict); };
    const ui::PromptResult r = ui::run_trial_prompt(p);
    signal = r.signal;
    if (!r.answer || *r.answer == ui::PromptAnswer::kStop) {
      // No answer is no label: the list ends and this trial gets no row.
      throw Error("the trial list was stopped at the verdict on " + goal +
                  " (the trial is not kept; run the list again to repeat it)");
    }
    return *r.answer == ui::PromptAnswer::kYes;
  };
  const run::HeadlessResult all = run::run_protocol(list, cfg, backend, so, so.run_dir, hooks);
  std::cout << "run directory: " << so.run_dir << " (" << all.trial_records.size()
            << " episodes this time, " << all.trials_skipped << " goals done before)\n";
  if (signal) return 128 + signal;
  return kExitOk;
}

int run(Args& args) {
  const std::string config_path = args.get_or("config", config::default_config_path());
  config::AppConfig cfg = config::load_app_config(config_path);
  if (auto b = args.get("backend")) {
    if (*b != "sim" && *b != "dvrk" && *b != "replay")
      throw UsageError("--backend: '" + *b + "' is not one of sim, dvrk, replay");
    cfg.backend = *b;
  }
  // A flag's path is the user's, from the current folder; a bare name is a shipped scenario.
  if (auto s = args.get("scenario"))
    cfg.scenario = std::filesystem::absolute(config::resolve_scenario_path(*s)).string();
  if (auto m = args.get("mode")) cfg.servo.meta.mode = threshold_mode_from_string(*m);
  if (auto t = args.get_double_opt("position-threshold", {-1e6, 1e6}))
    cfg.servo.meta.position_threshold_mm2 = *t;
  if (auto t = args.get_double_opt("rotation-threshold", {-10.0, 10.0}))
    cfg.servo.meta.rotation_threshold_rad = *t;

  loop::SessionOptions so;
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
  so.run_dir = args.get_or("record", std::string("runs/console-") + stamp);
  // The scenario describes a simulated trial; on the dVRK or a replay it names nothing.
  so.scenario_name = cfg.backend == "sim" ? cfg.scenario : "";
  so.keyboard_teleop = true;
  so.backend.trial_seed =
      static_cast<std::uint64_t>(args.get_int("seed", 1, {0, std::numeric_limits<long>::max()}));
  so.backend.replay_file = args.get_or("replay", "");
  so.backend.goal_file = args.get_or("goal", "");
  if (auto g = args.get("grasp"))
    for (const auto& p : parse_points("grasp", *g, {-10.0, 10.0}, true))
      so.backend.grasps_m.emplace_back(p[0], p[1], p[2]);
  so.backend.capture_goal = args.flag("capture-goal");
  const std::string capture_dir = args.get_or("capture-dir", cfg.servo.capture.directory);
  if (so.backend.capture_goal && cfg.backend == "replay")
    throw UsageError("--capture-goal: a replay has no arm to shape the tissue with (sim or dvrk)");
  if (so.backend.capture_goal && !so.backend.goal_file.empty())
    throw UsageError("--capture-goal and --goal exclude each other (the capture makes the goal)");
  if (cfg.backend == "replay" && so.backend.replay_file.empty())
    throw UsageError("--backend replay needs --replay F.jsonl (a recorded episode)");

  ui::ConsoleOptions opt;
  opt.settings = run::console_settings(cfg.console);
  if (cfg.backend == "dvrk")
    opt.pedals = {cfg.ros.pedal_acknowledge_topic, cfg.ros.pedal_hand_back_topic,
                  to_string(cfg.servo.surgeon.pedal.kind)};
  if (auto c = args.get("colours")) {
    if (*c == "240")
      opt.colours = ui::CellColours::k240;
    else if (*c == "8")
      opt.colours = ui::CellColours::k8;
    else if (*c == "none")
      opt.colours = ui::CellColours::kNone;
    else if (*c != "auto")
      throw UsageError("--colours: '" + *c + "' is not one of auto, 240, 8, none");
  }
  if (args.flag("ascii")) opt.unicode = false;
  if (auto d = args.get("snapshot-dir")) opt.settings.snapshot_dir = *d;
  // A trial list of captured goals: the protocol, one console episode per goal.
  const std::optional<std::string> goals = args.get("goals");
  run::ProtocolRun list;
  if (goals) {
    list.source = (std::filesystem::current_path() / "console").string();
    std::string rest = *goals;
    for (std::size_t at; !rest.empty(); rest = at == std::string::npos ? "" : rest.substr(at + 1)) {
      at = rest.find(',');
      if (at != 0) list.goal_files.push_back(rest.substr(0, at));
    }
    if (list.goal_files.empty()) throw UsageError("--goals: no goal named");
    list.step.phase = args.get_or("phase", "supervised");
    if (list.step.phase != "calibration" && list.step.phase != "supervised")
      throw UsageError("--phase: '" + list.step.phase + "' is not calibration or supervised");
    list.step.verdict = args.get_or("verdict", "key");
    if (list.step.verdict != "key" && list.step.verdict != "none")
      throw UsageError("--verdict: '" + list.step.verdict + "' is not key or none");
    list.step.label = args.get_or("label", "camera");
    if (list.step.label != "camera" && list.step.label != "operator")
      throw UsageError("--label: '" + list.step.label + "' is not camera or operator");
    if (list.step.label == "operator" && list.step.verdict == "none")
      throw UsageError("--label operator needs the operator's verdict (--verdict key)");
    list.step.ready = "none";  // the console's own prompt asks
    list.grasps_m = so.backend.grasps_m;
    if (auto t = args.get("thresholds")) {
      cfg.servo.thresholds_file = std::filesystem::absolute(*t).string();
      config::apply_thresholds_file(*t, cfg.servo.meta);
    }
    if (so.backend.capture_goal || !so.backend.goal_file.empty())
      throw UsageError("--goals excludes --goal and --capture-goal");
    if (!args.get("record"))
      throw UsageError("--goals needs --record DIR: the run directory of the protocol");
  }
  args.finish();
  // Every precondition before anything is opened or written: no backend, no record and no
  // arm motion without a screen that shows them.
  if (!::isatty(STDIN_FILENO) || !::isatty(STDOUT_FILENO))
    throw UsageError(
        "stdin and stdout must be a terminal (use `tissueguard headless` for scripts)");
  if (goals) {
    list.goal_files = run::trial_goal_files(list.source, list.goal_files);
    // A phase continues its protocol run directory; anything else needs a new one.
    if (run::is_protocol_run_dir(so.run_dir)) {
      io::check_output_dir_inputs(so.run_dir, "--record", {config_path});
      io::lock_output_dir(so.run_dir, "--record");  // one phase at a time: two would mix rows
    } else
      io::claim_output_dir(so.run_dir, "--record", {config_path});
    so.backend.capture_goal = true;  // the backend starts with no goal; each trial sets its own
    loop::Backend backend = run::make_backend(cfg, so.backend);
    return run_trial_list(cfg, backend, so, opt, list);
  }
  io::check_output_dir(so.run_dir, "--record",
                       {config_path, so.backend.replay_file, so.backend.goal_file});
  io::lock_output_dir(so.run_dir, "--record");  // a second console on one record is refused

  loop::Backend backend = run::make_backend(cfg, so.backend);
  if (so.backend.capture_goal) {
    // The setup state: the surgeon shapes the tissue, the view is captured, the arm
    // returns; autonomy then starts on the captured goal, reloaded from its file.
    loop::GoalCapture capture(cfg.servo, backend, capture_dir,
                              cfg.backend == "dvrk" ? cfg.ros.camera_topic : backend.description);
    capture.begin();
    const ui::SetupResult setup =
        ui::run_setup_screen(capture, cfg.servo.capture.return_tolerance_m, "tissueguard");
    for (const auto& f : capture.snapshot().captured) std::cout << "captured goal: " << f << "\n";
    if (!setup.start) return setup.signal ? 128 + setup.signal : 0;
    loop::apply_goal_file(backend, setup.goal_file, so.backend.grasps_m);
  }
  const ConsoleEpisode e = console_episode(cfg, std::move(backend), so, opt, false);
  const int rc = e.status;
  std::cout << "episode record: " << e.result.record_path << "\n";
  if (rc > 128) std::cerr << "tissueguard console: stopped by signal " << (rc - 128) << "\n";
  return rc;
}

const Registration reg{
    "console", "the surgeon's console: live supervision on sim, dvrk or replay (default)",
    "[--config F] [--backend sim|dvrk|replay] [--scenario F] [--record DIR] [flags]\n\n"
    "  The interactive screen (docs/console.md): the rendered current/goal clouds, the\n"
    "  variance slopes against their thresholds, the hand-over state, the event log.\n"
    "  Press ? on the screen for every key.\n\n"
    "  --config F              configuration (default config/default.yaml)\n"
    "  --backend B             sim (default), dvrk (ROS1 + dVRK) or replay\n"
    "  --scenario F            scenario file for the sim backend\n"
    "  --record DIR            where the episode record goes, new or empty (default\n"
    "                          runs/console-<time>)\n"
    "  --replay F              recorded episode for --backend replay\n"
    "  --goal F                dvrk: goal cloud (PCD/PLY, base frame; a captured goal)\n"
    "  --grasp X,Y,Z           dvrk: grasp point [m] (';' between arms; default: the\n"
    "                          captured goal's)\n"
    "  --capture-goal          start in the setup state: the surgeon shapes the tissue,\n"
    "                          c captures the goal, r returns the arm, Enter starts\n"
    "  --capture-dir DIR       where captured goals go (default servo.capture.directory)\n"
    "  --goals G[,G...]        a trial list of captured goals (files, or folders of\n"
    "                          goal-*.pcd): the paper's protocol, one episode per goal, the\n"
    "                          next after q; a prompt between trials (\"trial 3 of 12\",\n"
    "                          reset the tissue, Enter). Needs --record DIR, the run\n"
    "                          directory, which a later call continues (docs/protocol.md)\n"
    "  --phase P               with --goals: calibration (the policy alone) or supervised\n"
    "                          (default)\n"
    "  --verdict key|none      with --goals: ask y/n after each label run (default key)\n"
    "  --label camera|operator with --goals: what decides \"intervention needed\"\n"
    "  --thresholds F          a thresholds file from calibrate (the supervised phase's)\n"
    "  --seed S                sim trial seed (default 1)\n"
    "  --mode M                meta-policy mode: position|rotation|both|either\n"
    "  --position-threshold T  on u_p [mm^2/step]\n"
    "  --rotation-threshold T  on u_R [rad/step]\n"
    "  --snapshot-dir DIR      where the s key writes (default console.snapshot_dir)\n"
    "  --colours C             auto (default), 240, 8 or none\n"
    "  --ascii                 no Unicode symbols (as in a non-UTF-8 locale)",
    run};

}  // namespace
}  // namespace tissueguard::cli

#endif

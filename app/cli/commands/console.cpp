// tissueguard console: the surgeon's ncurses screen over a live session (the default
// subcommand).
#if defined(HAVE_TG_UI)  // built only when the libraries it needs are in the tree
#include "tissueguard/ui/console.h"

#include <unistd.h>

#include <ctime>
#include <iostream>
#include <limits>
#include <sstream>

#include "command.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/io/output.h"
#include "tissueguard/loop/goal_capture.h"
#include "tissueguard/loop/session.h"
#include "tissueguard/run/open_session.h"
#include "tissueguard/ui/setup_screen.h"

namespace tissueguard::cli {
namespace {

int run(Args& args) {
  const std::string config_path = args.get_or("config", config::default_config_path());
  config::AppConfig cfg = config::load_app_config(config_path);
  if (auto b = args.get("backend")) {
    if (*b != "sim" && *b != "dvrk" && *b != "replay")
      throw UsageError("--backend: '" + *b + "' is not one of sim, dvrk, replay");
    cfg.backend = *b;
  }
  if (auto s = args.get("scenario")) cfg.scenario = *s;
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
  opt.settings = cfg.console;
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
  args.finish();
  // Every precondition before anything is opened or written: no backend, no record and no
  // arm motion without a screen that shows them.
  if (!::isatty(STDIN_FILENO) || !::isatty(STDOUT_FILENO))
    throw UsageError(
        "stdin and stdout must be a terminal (use `tissueguard headless` for scripts)");
  io::check_output_dir(so.run_dir, "--record",
                       {config_path, so.backend.replay_file, so.backend.goal_file});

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
  auto opened = run::open_session(cfg, std::move(backend), so);
  loop::Session& session = *opened;
  session.set_screen_hold(true);  // until the console has drawn the state once
  session.start();
  ui::SessionPort<loop::Session> port(session);
  const int rc = ui::run_console(port, opt);
  session.stop();
  std::cout << "episode record: " << session.record_path() << "\n";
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

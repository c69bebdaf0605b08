// tissueguard soak: many simulated episodes back to back, watching memory and stuck states.
#if defined(HAVE_TG_UI)  // built only when the session library is in the tree
#include <cstdio>
#include <iostream>

#include "command.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/io/output.h"
#include "tissueguard/run/soak.h"

namespace tissueguard::cli {
namespace {

int run(Args& args) {
  const long episodes = args.get_int("episodes", 1000, {1, 10000000});
  const std::string out = args.require("out");
  const std::string config_path = args.get_or("config", config::default_config_path());
  const long max_steps = args.get_int("max-steps", 0, {0, 10000});
  run::SoakOptions o;
  o.tick_bound = static_cast<int>(args.get_int("tick-bound", o.tick_bound, {1, 1000000000}));
  o.first_trial_seed = args.get_int("first-seed", o.first_trial_seed, {0, 1000000000000L});
  const bool quiet = args.flag("quiet");
  args.finish();
  config::AppConfig cfg = config::load_app_config(config_path);
  io::claim_output_dir(out, "--out", {config_path});
  if (max_steps > 0) cfg.servo.max_steps = static_cast<int>(max_steps);
  const long every = episodes >= 20 ? episodes / 20 : 1;
  auto report = run::run_soak(
      cfg, static_cast<int>(episodes), out,
      [&](const run::SoakReport& r) {
        const auto& e = r.runs.back();
        if (e.stuck)
          std::cerr << "episode " << e.index << " (seed " << e.trial_seed << ") stuck in "
                    << e.final_state << " after " << e.ticks << " ticks: " << e.reason << "\n";
        if (quiet || (r.episodes % every != 0 && r.episodes != episodes)) return;
        char line[200];
        std::snprintf(line, sizeof line,
                      "%6d/%ld  rss %8ld KiB  slope %+8.2f KiB/episode  stuck %d  %.1f s\n",
                      r.episodes, episodes, e.rss_kb, r.rss_slope_kb_per_episode, r.stuck,
                      r.wall_s);
        std::cout << line << std::flush;
      },
      o);
  std::printf("soak: %d episodes, %d finished, %d stuck, %d held, %d requests; RSS %ld -> %ld KiB (max %ld), "
              "slope %+.3f KiB/episode; %.1f s (%.3f s/episode)\nreport: %s/soak.json\n",
              report.episodes, report.finished, report.stuck, report.held, report.requests,
              report.rss_first_kb, report.rss_last_kb, report.rss_max_kb, report.rss_slope_kb_per_episode,
              report.wall_s, report.wall_s / report.episodes, out.c_str());
  return report.stuck == 0 ? kExitOk : kExitFailed;
}

const Registration reg{
    "soak", "run many simulated episodes back to back; report memory over time and stuck states",
    "--out DIR [--episodes N] [--config F] [--max-steps N] [--tick-bound N] [--first-seed S] "
    "[--quiet]\n\n"
    "  Runs N (default 1000) headless episodes on the simulated backend in one process, each\n"
    "  with its own backend, policy and session as `tissueguard headless` builds them; the\n"
    "  simulated surgeon answers every request at once and finishes the task. After each\n"
    "  episode the resident set size is sampled (/proc/self/statm).\n\n"
    "  --out DIR        DIR/soak.json (every episode: ticks, steps, state, RSS) and\n"
    "                   DIR/episode/ (the last episode's record); new or empty\n"
    "  --episodes N     episodes to run (default 1000)\n"
    "  --config F       configuration (default config/default.yaml); backend must be sim\n"
    "  --max-steps N    override servo.max_steps (short episodes), 0 = the config's\n"
    "  --tick-bound N   an episode not finished after N ticks is stuck (default 2000)\n"
    "  --first-seed S   trial seed of the first episode; episode i uses S + i (default 1)\n"
    "  --quiet          no progress lines\n\n"
    "  Exit 1 when any episode is stuck, 2 on bad input.",
    run};

}  // namespace
}  // namespace tissueguard::cli
#endif

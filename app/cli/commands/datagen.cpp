// tissueguard datagen: self-supervised DeformerNet samples from the simulated world.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>

#include "command.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/config/scenario.h"

#ifdef HAVE_TG_HW_SIM
#include "tissueguard/hw/sim/datagen.h"
#include "tissueguard/loop/session.h"
#endif

namespace tissueguard::cli {
namespace {

#ifdef HAVE_TG_HW_SIM
std::string clock_text(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  const long t = std::lround(s);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  else
    std::snprintf(buf, sizeof(buf), "%02ld:%02ld", t / 60, t % 60);
  return buf;
}

void parse_shard(const std::string& text, int& index, int& count) {
  const auto slash = text.find('/');
  if (slash == std::string::npos) throw UsageError("--shard: expected I/N, got '" + text + "'");
  count = static_cast<int>(parse_int("shard", text.substr(slash + 1), {1, 9999}));
  index = static_cast<int>(parse_int("shard", text.substr(0, slash), {0, 9998}));
  if (index >= count) throw UsageError("--shard " + text + ": need 0 <= I < N");
}

int run(Args& args) {
  hw::sim::DatagenOptions opt;
  opt.scenario_arg = args.require("scenario");
  const auto count = args.get_int_opt("count", {1, 100000000});
  if (!count) throw UsageError("missing required flag --count N (samples, >= 1)");
  opt.count = static_cast<std::size_t>(*count);
  opt.out_dir = args.require("out");
  parse_shard(args.get_or("shard", "0/1"), opt.shard, opt.shards);
  opt.seed =
      static_cast<std::uint64_t>(args.get_int("seed", 1, {0, std::numeric_limits<long>::max()}));
  opt.generator.points = static_cast<int>(args.get_int("points", 1024, {16, 16384}));
  opt.generator.record_every = static_cast<int>(args.get_int("record-every", 2, {1, 1000000}));
  opt.generator.excursions =
      static_cast<int>(args.get_int("excursions", opt.generator.excursions, {0, 64}));
  if (args.flag("forward-only")) {
    // The reference's one-sided pairing (every target points towards the goal).
    opt.generator.excursions = 0;
    opt.generator.backward_pairs = false;
    opt.generator.zero_pairs = false;
  }
  const bool quiet = args.flag("quiet");
  auto config_path = args.get("config");
  args.finish();

  hw::SimSettings sim;
  // The samples' clouds are made as the loop makes its input from the same configuration
  // (servo.cloud: the view filter and the manipulation channel).
  auto use = [&](const std::string& path) {
    const auto cfg = config::load_app_config(path);
    sim = cfg.sim;
    opt.generator.input = loop::preprocess_options(cfg.servo.cloud);
  };
  if (config_path) {
    use(*config_path);
  } else {
    const std::string def = config::default_config_path();
    if (std::ifstream(def)) use(def);
  }
  const hw::Scenario sc = config::load_scenario(config::resolve_scenario_path(opt.scenario_arg));

  const bool tty = isatty(STDERR_FILENO) != 0;
  double last_print = -1;
  auto show = [&](const hw::sim::DatagenProgress& p, bool final_line) {
    if (quiet) return;
    if (!final_line && p.elapsed_s - last_print < (tty ? 0.25 : 5.0)) return;
    last_print = p.elapsed_s;
    const double rate = p.elapsed_s > 0 ? p.written_this_run / p.elapsed_s : 0;
    const double eta = rate > 0 ? (p.target - p.written) / rate : NAN;
    const int width = 30;
    const int filled = p.target ? static_cast<int>(width * p.written / p.target) : width;
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar += std::string(static_cast<std::size_t>(width - filled), '.');
    char line[256];
    std::snprintf(line, sizeof(line), "[%s] %zu/%zu  %.1f samples/s  ETA %s  rejected groups %zu",
                  bar.c_str(), p.written, p.target, rate, clock_text(eta).c_str(), p.rejected());
    std::cerr << (tty ? "\r" : "") << line << (tty && !final_line ? "" : "\n") << std::flush;
  };
  const auto p = hw::sim::run_datagen(sc, sim, opt, [&](const hw::sim::DatagenProgress& pr) {
    show(pr, false);
  });
  show(p, true);
  if (!quiet) {
    std::cerr << "shard " << opt.shard << "/" << opt.shards << ": " << p.written << " samples ("
              << p.written_this_run << " this run, resumed from " << p.resumed_from << "), "
              << p.groups << " groups, rejected:";
    if (p.rejects.empty()) std::cerr << " none";
    for (const auto& [k, v] : p.rejects) std::cerr << " " << k << "=" << v;
    std::cerr << "\n";
    if (p.elapsed_s > 0 && p.written_this_run > 0)
      std::cerr << "time: fem " << p.fem_s << " s (" << p.fem_steps << " steps), render "
                << p.render_s << " s, sampling " << p.sample_s << " s, total " << p.elapsed_s
                << " s wall, " << p.cpu_s << " s CPU = " << p.written_this_run / std::max(p.cpu_s, 1e-9)
                << " samples per CPU-second\n";
  }
  return kExitOk;
}
#else
int run(Args&) {
  std::cerr << "tissueguard datagen: built without the simulated world (tg_hw_sim)\n";
  return kExitFailed;
}
#endif

const Registration reg{
    "datagen", "generate self-supervised training samples in the simulated world",
    "--scenario F --count N --out DIR [--shard I/N] [--seed S] [--points P]\n"
    "                  [--record-every K] [--excursions E] [--forward-only] [--config F]\n"
    "                  [--quiet]\n\n"
    "  --scenario F      scenario file, or a name under config/scenarios/ (e.g. default)\n"
    "  --count N         samples over all shards\n"
    "  --out DIR         dataset directory: shard-IIII-of-NNNN.tgds, its .progress.yaml, and\n"
    "                    dataset.yaml (identity); format in docs/dataset.md\n"
    "  --shard I/N       fill shard I (0-based) of N; N processes with the same flags fill\n"
    "                    one dataset (default 0/1)\n"
    "  --seed S          base seed (default 1); same flags and seed -> identical files\n"
    "  --points P        points per cloud (default 1024)\n"
    "  --record-every K  record the state every K FEM steps along a motion (default 2)\n"
    "  --excursions E    settled perturbations around each goal, paired both ways (default 4)\n"
    "  --forward-only    the reference's one-sided pairs only: no excursions, no pairs back\n"
    "                    towards the start, no zero-target pairs\n"
    "  --config F        application config: its sim: section (camera noise) and\n"
    "                    servo.cloud (the loop's view filter and manipulation channel,\n"
    "                    which every sample's clouds go through); default config/default.yaml\n"
    "  --quiet           no progress bar\n\n"
    "  Resumable: run the same command again after an interruption and it continues after\n"
    "  the last complete motion. Groups that fail validation (non-finite, inverted element,\n"
    "  overstretched, not settled, tissue left the gripper, too few visible points) are\n"
    "  rejected and counted.",
    run};

}  // namespace
}  // namespace tissueguard::cli

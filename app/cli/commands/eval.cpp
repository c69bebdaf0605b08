// tissueguard eval: run an evaluation suite in simulation; write Table I, metrics, figures.
#include <chrono>
#include <cstdio>
#include <iostream>

#include "command.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/ui/evaluation.h"
#include "tissueguard/ui/soak.h"

namespace tissueguard::cli {
namespace {

int run(Args& args) {
  const long soak = args.get_int("soak", 0);
  if (soak > 0) {
    // Soak: N simulated episodes back to back, memory over time, stuck states.
    const std::string out = args.require("out");
    const std::string config_path = args.get_or("config", config::default_config_path());
    args.finish();
    auto cfg = config::load_app_config(config_path);
    auto report = ui::run_soak(cfg, static_cast<int>(soak), out, [](const ui::SoakReport& r) {
      std::fprintf(stderr, "\r[%d] finished %d stuck %d RSS %ld KiB", r.episodes, r.finished, r.stuck,
                   r.rss_last_kb);
    });
    std::fprintf(stderr, "\n");
    std::cout << report.to_json() << "\n";
    return report.stuck == 0 ? kExitOk : kExitFailed;
  }
  const std::string suite_path = args.require("suite");
  const std::string out = args.require("out");
  const long workers = args.get_int("workers", -1);
  args.finish();
  ui::Suite suite = ui::load_suite(suite_path);
  if (workers >= 0) suite.workers = static_cast<int>(workers);
  ui::EvalOptions o;
  o.out_dir = out;
  const auto t0 = std::chrono::steady_clock::now();
  o.progress = [t0](int done, int total, const std::string& what) {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double eta = done > 0 ? el / done * (total - done) : 0;
    std::fprintf(stderr, "[%3d/%3d] %5.0f s elapsed, ETA %5.0f s  %s\n", done, total, el, eta, what.c_str());
  };
  auto results = ui::run_suite(suite, o);
  std::cout << "trials: " << results.size() << "\nresults: " << out << "/summary.json, " << out
            << "/table.md, " << out << "/trials.jsonl\n";
  return kExitOk;
}

const Registration reg{
    "eval", "run an evaluation suite in simulation: Table I, metrics, figures",
    "--suite F.yaml --out DIR [--workers N]\n"
    "       tissueguard eval --soak N --out DIR [--config F]\n\n"
    "  Each trial runs with the policy alone (was an intervention needed?) and, when the\n"
    "  meta-policy requests, again with the simulated surgeon (the system outcome).\n"
    "  Writes DIR/trials.jsonl, DIR/summary.json, DIR/table.md and the figures\n"
    "  (threshold sweep, distributions with KL, ROC). --workers: parallel trials\n"
    "  (default: the suite's, else all cores). Suites: config/suites/.\n"
    "  --soak N: N simulated episodes back to back; reports RSS after each and any stuck\n"
    "  state (DIR/soak.json); exit 1 if an episode got stuck.",
    run};

}  // namespace
}  // namespace tissueguard::cli

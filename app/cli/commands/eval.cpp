// tissueguard eval: run an evaluation suite in simulation; write Table I, metrics, figures.
#include <chrono>
#include <cstdio>
#include <iostream>

#include "command.h"
#include "tissueguard/ui/evaluation.h"

namespace tissueguard::cli {
namespace {

int run(Args& args) {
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
    "--suite F.yaml --out DIR [--workers N]\n\n"
    "  Each trial runs with the policy alone (was an intervention needed?) and, when the\n"
    "  meta-policy requests, again with the simulated surgeon (the system outcome).\n"
    "  Writes DIR/trials.jsonl, DIR/summary.json, DIR/table.md and the figures\n"
    "  (threshold sweep, distributions with KL, ROC). --workers: parallel trials\n"
    "  (default: the suite's, else all cores). Suites: config/suites/.",
    run};

}  // namespace
}  // namespace tissueguard::cli

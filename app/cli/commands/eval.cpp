// tissueguard eval: run an evaluation suite in simulation; write Table I, metrics, figures;
// rescore a run; write the results page from one (run/report.h).
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <vector>

#include "command.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/io/output.h"
#include "tissueguard/run/compare.h"
#include "tissueguard/run/evaluation.h"
#include "tissueguard/run/report.h"
#include "tissueguard/run/soak.h"
#include "tissueguard/run/suite.h"

namespace tissueguard::cli {
namespace {

int run(Args& args) {
  if (auto report = args.get("report")) {
    const std::string docs = args.get_or("docs", "docs");
    const std::string noise = args.get_or("noise", "");
    args.finish();
    std::cout << run::write_report(*report, docs, TG_VERSION_STRING, noise) << "\n";
    return kExitOk;
  }
  if (auto first = args.get("compare")) {
    const std::string second = args.require("with");
    const std::string out = args.require("out");
    const bool force = args.flag("force");
    args.finish();
    const std::string json_out = out + ".json";
    const std::vector<std::string> inputs = {*first + "/trials.jsonl", second + "/trials.jsonl"};
    io::check_output_file(out, "--out", inputs, force);
    io::check_output_file(json_out, "--out", inputs, force);
    const nlohmann::json c = run::compare_runs(run::read_trials(*first), run::read_trials(second));
    io::write_file(json_out, c.dump(2) + "\n");
    io::write_file(out, run::comparison_markdown(c, *first, second));
    std::cout << "trials: " << c["trials"].get<int>() << " worlds in both\nresults: " << out << ", "
              << json_out << "\n";
    return kExitOk;
  }
  if (auto rescore = args.get("rescore")) {
    const std::string thresholds = args.require("thresholds");
    const std::string out = args.require("out");
    std::vector<std::string> pooled;
    if (auto pool = args.get("pool")) {
      std::stringstream list(*pool);
      for (std::string run; std::getline(list, run, ',');)
        if (!run.empty()) pooled.push_back(run);
      if (pooled.empty()) throw UsageError("--pool: name at least one run directory");
    }
    args.finish();
    std::vector<std::string> inputs = {*rescore, thresholds};
    inputs.insert(inputs.end(), pooled.begin(), pooled.end());
    io::claim_output_dir(out, "--out", inputs);
    auto results = run::rescore_run(*rescore, thresholds, out, pooled);
    std::cout << "trials: " << results.size() << " rescored with " << thresholds
              << "\nresults: " << out << "/summary.json, " << out << "/table.md, " << out
              << "/trials.jsonl\n";
    return kExitOk;
  }
  const long soak = args.get_int("soak", 0, {0, 10000000});
  if (soak > 0) {
    // Soak: N simulated episodes back to back, memory over time, stuck states.
    const std::string out = args.require("out");
    const std::string config_path = args.get_or("config", config::default_config_path());
    args.finish();
    auto cfg = config::load_app_config(config_path);
    io::claim_output_dir(out, "--out", {config_path});
    auto report = run::run_soak(cfg, static_cast<int>(soak), out, [](const run::SoakReport& r) {
      std::fprintf(stderr, "\r[%d] finished %d stuck %d RSS %ld KiB", r.episodes, r.finished,
                   r.stuck, r.rss_last_kb);
    });
    std::fprintf(stderr, "\n");
    std::cout << report.to_json() << "\n";
    return report.stuck == 0 ? kExitOk : kExitFailed;
  }
  const std::string suite_path = args.require("suite");
  const std::string out = args.require("out");
  const auto workers = args.get_int_opt("workers", {0, 256});
  args.finish();
  run::Suite suite = run::load_suite(suite_path);
  io::claim_output_dir(out, "--out", {suite_path});
  if (workers) suite.workers = static_cast<int>(*workers);
  run::EvalOptions o;
  o.out_dir = out;
  const auto t0 = std::chrono::steady_clock::now();
  o.progress = [t0](int done, int total, const std::string& what) {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double eta = done > 0 ? el / done * (total - done) : 0;
    std::fprintf(stderr, "[%3d/%3d] %5.0f s elapsed, ETA %5.0f s  %s\n", done, total, el, eta,
                 what.c_str());
  };
  auto results = run::run_suite(suite, o);
  std::cout << "trials: " << results.size() << "\nresults: " << out << "/summary.json, " << out
            << "/table.md, " << out << "/trials.jsonl\n";
  return kExitOk;
}

const Registration reg{
    "eval", "run an evaluation suite in simulation: Table I, metrics, figures",
    "--suite F.yaml --out DIR [--workers N]\n"
    "       tissueguard eval --soak N --out DIR [--config F]\n"
    "       tissueguard eval --rescore RUN --thresholds T.yaml --out DIR [--pool RUN2[,RUN3..]]\n"
    "       tissueguard eval --report RUN [--docs DIR] [--noise NOISE_RUN]\n"
    "       tissueguard eval --compare RUN_A --with RUN_B --out F.md [--force]\n\n"
    "  Each trial runs with the policy alone (was an intervention needed?) and, when the\n"
    "  meta-policy requests, again with the simulated surgeon (the system outcome).\n"
    "  Writes DIR/trials.jsonl, DIR/summary.json, DIR/table.md and the figures (DIR must be\n"
    "  new or empty: an earlier run is never mixed into a new one)\n"
    "  (threshold sweep, distributions with KL, ROC). --workers: parallel trials\n"
    "  (default: the suite's, else all cores). Suites: config/suites/.\n"
    "  --soak N: N simulated episodes back to back; reports RSS after each and any stuck\n"
    "  state (DIR/soak.json); exit 1 if an episode got stuck.\n"
    "  --rescore RUN: the same outputs for other thresholds (from tissueguard calibrate),\n"
    "  without simulating again; RUN must come from a suite with `system_runs: all`.\n"
    "  --pool: score more runs of other worlds with RUN as one (two held-out samples of\n"
    "  one policy); refused unless they ran the same ensemble and loop settings.\n"
    "  --report RUN: write DIR/RESULTS.md (default docs/) from an eval run directory and\n"
    "  copy its summary.json and figures into DIR/results/ (these generated files are\n"
    "  replaced). --noise NOISE_RUN: a run with noise draws (config/suites/noise.yaml) whose\n"
    "  detector noise floor the page shows where RUN has none.\n"
    "  --compare RUN_A --with RUN_B: two runs of the same held-out worlds (a lever against\n"
    "  the default, or a second sample of one policy) side by side: the detection goals and\n"
    "  the camera's rates of each with the difference's paired bootstrap interval, and the\n"
    "  early scores' AUROCs; writes F.md and F.md.json (existing ones only with --force).",
    run};

}  // namespace
}  // namespace tissueguard::cli

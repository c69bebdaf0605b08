// tissueguard headless: the console's loop without a terminal, driven by a YAML script.
#include <iostream>

#include "command.h"
#include "tissueguard/io/output.h"
#include "tissueguard/run/headless.h"

namespace tissueguard::cli {
namespace {

int run(Args& args) {
  const std::string script_path = args.require("script");
  const std::string out = args.require("out");
  args.finish();
  auto script = run::load_headless_script(script_path);
  // A protocol phase continues its run directory (the rows there are kept, never rewritten);
  // anything else needs a new one.
  if (run::continues_protocol_run(script, out)) {
    io::check_output_dir_inputs(out, "--out", {script_path, script.config, script.scenario});
    io::lock_output_dir(out, "--out");  // one phase at a time: two would mix their rows
  } else {
    io::claim_output_dir(out, "--out", {script_path, script.config, script.scenario, script.replay});
  }
  auto result = run::run_headless(script, out);
  std::cout << "episode record: " << result.record_path << "\nsummary: " << result.summary_path << "\n";
  for (const auto& f : result.failures) std::cerr << "expectation failed: " << f << "\n";
  if (result.interrupted_by) {
    std::cerr << "tissueguard headless: interrupted (signal " << result.interrupted_by
              << "); the arm is held and the summary says so\n";
    return 128 + result.interrupted_by;
  }
  return result.expectations_met ? kExitOk : kExitFailed;
}

const Registration reg{
    "headless", "run a scripted episode without a terminal (CI, experiments)",
    "--script F.yaml --out DIR\n\n"
    "  Runs the supervised loop as the console would, with surgeon actions, fault\n"
    "  injections and expectations from the script (docs/headless.md). Writes\n"
    "  DIR/episode.jsonl, DIR/summary.json and DIR/final.png; DIR must be new or empty.\n"
    "  Exit 1 when an expectation fails, 2 on bad input.",
    run};

}  // namespace
}  // namespace tissueguard::cli

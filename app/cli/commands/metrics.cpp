// tissueguard metrics: the paper's figures from a confusion table.
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>

#include "command.h"
#include "tissueguard/core/calibration.h"
#include "tissueguard/run/scoring.h"

namespace tissueguard::cli {
namespace {

int run(Args& args) {
  Confusion c;
  auto count = [&](const char* name) {
    const auto v = args.get_int_opt(name, {0, std::numeric_limits<int>::max()});
    if (!v) throw UsageError(std::string("missing required flag --") + name + " (a count >= 0)");
    return static_cast<int>(*v);
  };
  c.tp = count("tp");
  c.fp = count("fp");
  c.fn = count("fn");
  c.tn = count("tn");
  args.finish();
  nlohmann::json out = tissueguard::run::metrics_json(c);
  out["total"] = c.total();
  std::cout << out.dump(2) << "\n";
  return kExitOk;
}

const Registration reg{
    "metrics", "accuracy, FPR, FNR, system success and autonomy from a confusion table",
    "--tp N --fp N --fn N --tn N\n\n"
    "  Positive = intervention requested. TP: requested, the policy alone would have failed;\n"
    "  FP: requested, would have succeeded; FN: not requested, failed; TN: not requested,\n"
    "  succeeded. Prints one JSON object: accuracy, fpr = FP/(FP+TN), fnr = FN/(FN+TP),\n"
    "  system_success = 1 - FN/total, autonomy = TN/(TN+FP), baseline_success =\n"
    "  (FP+TN)/total (the policy alone), and the 95 % Wilson interval [lo, hi] of each of\n"
    "  the last three as <name>_ci95. An empty denominator gives null.",
    run};

}  // namespace
}  // namespace tissueguard::cli

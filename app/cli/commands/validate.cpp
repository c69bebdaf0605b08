// tissueguard validate: re-measures an ensemble on its training's held-out split, or on a
// test set it never trained on.
#ifdef HAVE_TG_POLICY
#include <cstdio>
#include <iostream>

#include "command.h"
#include "tissueguard/io/output.h"
#include "tissueguard/policy/runtime.h"
#include "tissueguard/train/spread.h"
#include "tissueguard/train/trainer.h"

namespace tissueguard::cli {
namespace {

int run(Args& args) {
  train::ValidateOptions o;
  o.data = args.require("data");
  o.ensemble = args.require("ensemble");
  o.seed = args.get_int("seed", o.seed, {0, 4294967295L});
  o.threads = static_cast<int>(args.get_int("threads", 0, {0, 256}));
  o.device = args.get_or("device", o.device);
  o.max_samples = static_cast<std::size_t>(args.get_int("max-samples", 0, {0, 1000000000000L}));
  o.test_set = args.flag("test");
  o.write = !args.flag("dry-run") && !o.test_set;
  const std::string spread_file = args.get_or("spread", "");
  const double threshold_mm = args.get_double("error-threshold", 3.0, {0, 1e6, true});
  const int resamples = static_cast<int>(args.get_int("resamples", 1000, {1, 1000000}));
  const bool force = args.flag("force");
  args.finish();
  if (const std::string why = policy::device_problem(o.device); !why.empty())
    throw UsageError("flag --device: " + why);
  o.keep_predictions = !spread_file.empty();
  if (o.keep_predictions)
    io::check_output_file(spread_file, "--spread", {o.data, o.ensemble}, force);
  const auto r = train::validate_ensemble(o);
  const auto& v = r.validation;
  if (!r.identity_note.empty())
    std::cerr << "tissueguard validate: note: " << r.identity_note << "\n";
  char buf[256];
  std::printf("%ld %s samples of %s\n", v.samples, o.test_set ? "test" : "held-out",
              o.data.c_str());
  std::printf("| | translation error [mm] | rotation error [deg] |\n|---|---|---|\n");
  for (std::size_t m = 0; m < r.val_position_mm.size(); ++m) {
    std::snprintf(buf, sizeof buf, "| member %zu | %.2f | %.2f |\n", m, r.val_position_mm[m],
                  r.val_rotation_deg[m]);
    std::cout << buf;
  }
  std::snprintf(buf, sizeof buf,
                "| ensemble (mean, SVD mean) | %.2f | %.2f |\n| zero motion | %.2f | %.2f |\n",
                v.ensemble_position_mm, v.ensemble_rotation_deg, v.trivial_position_mm,
                v.trivial_rotation_deg);
  std::cout << buf;
  for (const auto& b : v.bins) {
    if (b.samples == 0) continue;
    std::snprintf(
        buf, sizeof buf,
        "| true translation %g-%g mm (%ld) | %.2f (zero motion %.2f) | %.2f (zero motion %.2f) |\n",
        b.lo_mm, b.hi_mm, b.samples, b.ensemble_position_mm, b.trivial_position_mm,
        b.ensemble_rotation_deg, b.trivial_rotation_deg);
    std::cout << buf;
  }
  if (o.keep_predictions) {
    if (r.samples.size() < 5)
      throw FormatError(o.data + ": " + std::to_string(r.samples.size()) +
                        " samples measured, --spread needs at least 5 (one per quintile)");
    const auto rows = train::spread_rows(r.samples);
    train::write_spread_csv(spread_file, rows);
    std::cout << "\nSpread against error (Var_p of the members' translations; the baseline "
                 "|p-hat| is the norm of the ensemble's predicted translation):\n\n"
              << train::format_spread_summary(
                     train::summarise_spread(rows, threshold_mm, resamples))
              << "per-sample rows written to " << spread_file << "\n";
  }
  if (o.write) std::cout << "written to " << o.ensemble << "/manifest.yaml (validation)\n";
  return kExitOk;
}

const Registration reg{
    "validate", "measure an ensemble on its training's held-out samples or on a test set",
    "--data DIR --ensemble DIR [--seed S] [--threads T] [--device D] [--max-samples N]\n"
    "       [--dry-run] [--test] [--spread F.csv [--error-threshold MM] [--resamples N]\n"
    "       [--force]]\n\n"
    "  --data DIR       the dataset the ensemble was trained on (its identity is checked)\n"
    "  --ensemble DIR   ensemble directory (manifest.yaml)\n"
    "  --seed S         the training's base seed (default 2022): it fixes the 5 % split\n"
    "  --dry-run        print only; without it the manifest's validation block is rewritten\n"
    "  --test           DIR is a test set the ensemble never trained on (another datagen\n"
    "                   seed or scenario): every sample is measured, nothing is checked\n"
    "                   against the training and nothing is written\n"
    "  --spread F.csv   per sample: each member's translation [mm] and rotation vector\n"
    "                   [rad], the ensemble mean's error and the members' spread Var_p\n"
    "                   [mm^2] (as the meta-policy aggregates them), written as CSV; prints\n"
    "                   how well Var_p ranks the error (Spearman, AUROC for an error above\n"
    "                   --error-threshold MM (default 3), the error by Var_p quintile, with\n"
    "                   bootstrap 95 % intervals over --resamples N (default 1000)) beside\n"
    "                   the trivial score |p-hat| and the oracle (the error itself)\n"
    "  --force          replace an existing --spread file\n"
    "  Prints per member, for the ensemble and for the zero-motion predictor the mean\n"
    "  translation error [mm] and rotation error [deg].",
    run};

}  // namespace
}  // namespace tissueguard::cli
#endif

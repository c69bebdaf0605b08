// tissueguard validate: re-measures an ensemble on its training's held-out split, or on a
// test set it never trained on.
#ifdef HAVE_TG_POLICY
#include <cstdio>
#include <iostream>

#include "command.h"
#include "tissueguard/policy/runtime.h"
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
  args.finish();
  if (const std::string why = policy::device_problem(o.device); !why.empty())
    throw UsageError("flag --device: " + why);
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
  if (o.write) std::cout << "written to " << o.ensemble << "/manifest.yaml (validation)\n";
  return kExitOk;
}

const Registration reg{
    "validate", "measure an ensemble on its training's held-out samples or on a test set",
    "--data DIR --ensemble DIR [--seed S] [--threads T] [--device D] [--max-samples N]\n"
    "       [--dry-run] [--test]\n\n"
    "  --data DIR       the dataset the ensemble was trained on (its identity is checked)\n"
    "  --ensemble DIR   ensemble directory (manifest.yaml)\n"
    "  --seed S         the training's base seed (default 2022): it fixes the 5 % split\n"
    "  --dry-run        print only; without it the manifest's validation block is rewritten\n"
    "  --test           DIR is a test set the ensemble never trained on (another datagen\n"
    "                   seed or scenario): every sample is measured, nothing is checked\n"
    "                   against the training and nothing is written\n"
    "  Prints per member, for the ensemble and for the zero-motion predictor the mean\n"
    "  translation error [mm] and rotation error [deg].",
    run};

}  // namespace
}  // namespace tissueguard::cli
#endif

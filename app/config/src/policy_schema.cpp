#include "tissueguard/config/schema.h"

namespace tissueguard::config {

void bind(Section& s, PolicySettings& v) {
  s.field("ensemble_dir", v.ensemble_dir);
  s.choice("kind", v.kind, {"ensemble", "mc_dropout"});
  s.field("mc_dropout_rate", v.mc_dropout_rate, {0.0, 0.95});
  s.field("mc_samples", v.mc_samples, {1, 10000});
  s.field("threads", v.threads, {0, 256});
  s.field("device", v.device);
  s.field("seed", v.seed, {0, 4294967295.0});
  s.finish();
}

}  // namespace tissueguard::config

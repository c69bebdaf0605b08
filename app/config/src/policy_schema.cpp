#include "tissueguard/config/schema.h"

namespace tissueguard::config {

void bind(Section& s, PolicySettings& v) {
  s.field("ensemble_dir", v.ensemble_dir);
  s.choice("kind", v.kind, {"ensemble", "mc_dropout", "oracle"});
  s.field("mc_dropout_rate", v.mc_dropout_rate, {0.0, 0.95});
  s.field("mc_samples", v.mc_samples, {1, 10000});
  s.field("threads", v.threads, {0, 256});
  s.field("device", v.device);
  if (v.device != "cpu" && v.device.rfind("cuda", 0) != 0)
    s.fail("device", "must be cpu, cuda or cuda:N");
  s.field("seed", v.seed, {0, 4294967295.0});
  s.field("batched", v.batched);
  s.field("keep_heap", v.keep_heap);
  {
    auto n = s.child("oracle_noise");
    n.field("translation_mm", v.oracle_noise_translation_mm, {0.0, 1000.0});
    n.field("rotation_deg", v.oracle_noise_rotation_deg, {0.0, 180.0});
    n.field("translation_only", v.oracle_translation_only);
    n.finish();
  }
  {
    auto t = s.child("train");
    t.choice("arch", v.train.arch, {"lite", "reference", "reference_bimanual"});
    t.field("members", v.train.members, {1, 64});
    t.field("epochs", v.train.epochs, {1, 100000});
    t.field("batch", v.train.batch, {1, 100000});
    t.field("learning_rate", v.train.learning_rate, {1e-8, 1.0});
    t.field("lr_decay", v.train.lr_decay, {1e-6, 1.0});
    t.field("lr_step_epochs", v.train.lr_step_epochs, {1, 100000});
    t.field("rotation_weight", v.train.rotation_weight, {0.0, 1e6});
    t.field("near_goal_scale_mm", v.train.near_goal_scale_mm, {0.0, 1000.0});
    t.field("validation_fraction", v.train.validation_fraction, {0.001, 0.5});
    t.field("dropout_rate", v.train.dropout_rate, {0.0, 0.95});
    t.finish();
  }
  s.finish();
}

}  // namespace tissueguard::config

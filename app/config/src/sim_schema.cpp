#include "tissueguard/config/schema.h"

namespace tissueguard::config {

void bind(Section& s, hw::SimSettings& v) {
  s.field("camera_rate_hz", v.camera_rate_hz, {0.1, 120});
  s.field("depth_noise_m", v.depth_noise_m, {0, 0.01});
  s.field("dropout_fraction", v.dropout_fraction, {0, 0.9});
  s.field("seed", v.seed, {0, 4294967295.0});
  s.field("real_time", v.real_time);
  s.finish();
}

}  // namespace tissueguard::config

#include "tissueguard/core/rest_tracker.h"

#include <cmath>

#include "tissueguard/core/command_gate.h"
#include "tissueguard/core/error.h"

namespace tissueguard::hw {

RestTracker::RestTracker(double band_m, double band_rad) : band_m_(band_m), band_rad_(band_rad) {
  if (!(band_m > 0) || !(band_rad > 0) || !std::isfinite(band_m) || !std::isfinite(band_rad))
    throw ConfigError("rest band must be positive and finite (" + std::to_string(band_m) + " m, " +
                      std::to_string(band_rad) + " rad)");
}

void RestTracker::update(const Pose& pose, double stamp_s) {
  if (!(stamp_s > 0) || stamp_s < last_s_ || !pose.finite()) return;
  last_s_ = stamp_s;
  if (have_anchor_) {
    const StepSize d = step_size(anchor_, pose);
    if (d.translation_m <= band_m_ && d.rotation_rad <= band_rad_) return;
  }
  // Outside the band (or the first pose, also after moving()): the rest starts here.
  anchor_ = pose;
  have_anchor_ = true;
  since_s_ = stamp_s;
}

void RestTracker::moving() {
  have_anchor_ = false;
  since_s_ = 0.0;
}

}  // namespace tissueguard::hw

#pragma once
#include <string>

// The simulated backend's typed options: app/config binds the `sim:` section into them;
// the backend never sees the config parser.
namespace tissueguard::hw {

/// The simulated world's global settings (the scenario file describes the trial).
struct SimSettings {
  double camera_rate_hz{30.0};  ///< frame rate in real-time mode [Hz]
  double depth_noise_m{0.0005}; ///< D405-like depth noise stddev at 0.3 m (grows with z^2) [m]
  double dropout_fraction{0.01};///< fraction of pixels without depth [-]
  long seed{1};                 ///< sensor-noise seed (depth noise, dropout); the trial seed picks the world
  /// true: advance() renders camera frames at camera_rate_hz of sim time (the caller runs the
  /// world at wall rate); false (fast mode): frames only on DepthCamera::trigger().
  bool real_time{false};
};

}  // namespace tissueguard::hw

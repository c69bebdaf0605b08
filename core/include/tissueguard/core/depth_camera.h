#pragma once
#include <optional>

#include "tissueguard/core/lifecycle.h"
#include "tissueguard/core/point_cloud.h"

namespace tissueguard::hw {

/// A depth camera that gives xyz frames with their stamp and camera->base transform.
class DepthCamera : public Lifecycle {
 public:
  /// The newest frame received (nullopt before the first). Frames may be stale: the
  /// caller compares stamp_s with the clock.
  virtual std::optional<CameraFrame> latest() const = 0;
  /// In fast (non-real-time) mode: produce a fresh frame now. Real-time backends ignore it.
  virtual void trigger() {}
  void write() override {}
};

}  // namespace tissueguard::hw

#pragma once
// The simulated depth camera: renders the tissue's surface (depth_renderer.h), adds the sensor
// model, and delivers frames on trigger() (fast mode) or at its rate (real-time mode, driven
// by the backend's advance()). Faults: drop-out (no frames at all: latest() is empty),
// freeze (the last frame keeps coming back, same sequence and stamp), latency (frames are
// delivered d seconds after they were taken).
#include <deque>
#include <optional>

#include "tissueguard/core/depth_camera.h"
#include "tissueguard/hw/sim/depth_renderer.h"
#include "tissueguard/hw/sim/tissue.h"

namespace tissueguard::hw::sim {

class SimCamera : public DepthCamera {
 public:
  SimCamera(const Tissue* tissue, CameraModel model, SensorNoise noise, RenderMethod method,
            const double* clock_s);

  std::optional<CameraFrame> latest() const override;
  void trigger() override;  ///< render a frame now (at the current sim time)
  void configure() override {}
  void activate() override { active_ = true; }
  void read() override {}
  void deactivate() override { active_ = false; }

  /// A frame of the current tissue, not delivered (goal-making, evaluation).
  /// noise_stream > 0 draws the sensor noise from that stream instead of the next frame's
  /// (a second, independent capture of the same state).
  CameraFrame render_now(bool with_noise = true, long noise_stream = 0);
  const CameraModel& model() const { return model_; }

  void inject_dropout(double until_s) { dropout_until_ = until_s; }
  void inject_freeze(double until_s) { freeze_until_ = until_s; }
  void inject_latency(double latency_s) { latency_s_ = latency_s; }
  void clear_faults();
  double render_seconds() const { return render_s_; }  ///< total time spent rendering

 private:
  double now() const { return clock_ ? *clock_ : 0.0; }
  const Tissue* tissue_;
  CameraModel model_;
  SensorNoise noise_;
  RenderMethod method_;
  const double* clock_;
  bool active_{true};
  long sequence_{0};
  mutable std::deque<CameraFrame> in_flight_;  ///< taken, waiting out the latency
  mutable std::optional<CameraFrame> last_;    ///< newest delivered
  double dropout_until_{-1}, freeze_until_{-1}, latency_s_{0};
  double render_s_{0};
};

}  // namespace tissueguard::hw::sim

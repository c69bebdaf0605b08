#include "tissueguard/hw/sim/sim_camera.h"

#include <chrono>

namespace tissueguard::hw::sim {

SimCamera::SimCamera(const Tissue* tissue, CameraModel model, SensorNoise noise,
                     RenderMethod method, const double* clock_s)
    : tissue_(tissue), model_(model), noise_(noise), method_(method), clock_(clock_s) {}

CameraFrame SimCamera::render_now(bool with_noise, long noise_stream) {
  const auto t0 = std::chrono::steady_clock::now();
  auto depth = render_depth(method_, model_, tissue_->positions(), tissue_->mesh().surface);
  SensorNoise n = noise_;
  if (!with_noise) n.noise_m = n.dropout_fraction = 0;
  CameraFrame f = depth_to_frame(model_, depth, n, now() > 0 ? now() : 1e-9,
                                 noise_stream > 0 ? noise_stream : sequence_ + 1);
  render_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return f;
}

void SimCamera::trigger() {
  if (!active_) return;
  if (now() < dropout_until_ || now() < freeze_until_) return;  // nothing new comes out
  CameraFrame f = render_now(true);
  ++sequence_;
  in_flight_.push_back(std::move(f));
}

std::optional<CameraFrame> SimCamera::latest() const {
  if (now() < dropout_until_) return std::nullopt;
  // Deliver what has waited out the latency (delivery state only, hence mutable).
  auto& q = in_flight_;
  // Frames rendered at t = 0 carry the stamp 1e-9 (a zero stamp is invalid): compare
  // against the same clamped time, or the first frame of an episode is never delivered.
  const double t = now() > 0 ? now() : 1e-9;
  while (!q.empty() && q.front().stamp_s + latency_s_ <= t + 1e-12) {
    last_ = std::move(q.front());
    q.pop_front();
  }
  return last_;
}

void SimCamera::clear_faults() {
  dropout_until_ = freeze_until_ = -1;
  latency_s_ = 0;
}

}  // namespace tissueguard::hw::sim

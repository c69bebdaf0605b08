#pragma once
// The loop's clock on a real-time backend: one tick per period of servo.rate_hz on the
// steady clock. The console's session thread and headless both tick through it, so a script
// on the robot steps as the console does (one decision per new camera frame) and its timed
// events fire on the same clock.
#include <chrono>

namespace tissueguard::loop {

class TickPacer {
 public:
  /// @param rate_hz ticks per second (> 0); @throw ConfigError otherwise.
  explicit TickPacer(double rate_hz);

  /// Sleeps until one period has passed since the previous tick began, then starts the next
  /// one. A tick that overran its period starts the next at once, with no catch-up burst:
  /// a late decision is never followed by a quick second one on the same frame.
  /// Not thread-safe: one pacer per loop thread.
  void wait();

  double period_s() const { return period_.count(); }
  /// Wall time since construction [s].
  double elapsed_s() const;
  /// Ticks that started late (their predecessor overran the period).
  long overruns() const { return overruns_; }

 private:
  using Clock = std::chrono::steady_clock;
  std::chrono::duration<double> period_;
  Clock::time_point started_;
  Clock::time_point tick_started_;
  long overruns_{0};
};

}  // namespace tissueguard::loop

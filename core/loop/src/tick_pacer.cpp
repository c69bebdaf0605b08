#include "tissueguard/loop/tick_pacer.h"

#include <cmath>
#include <string>
#include <thread>

#include "tissueguard/core/error.h"

namespace tissueguard::loop {

TickPacer::TickPacer(double rate_hz) {
  if (!(std::isfinite(rate_hz) && rate_hz > 0))
    throw ConfigError("servo.rate_hz: " + std::to_string(rate_hz) + " is not a positive rate");
  period_ = std::chrono::duration<double>(1.0 / rate_hz);
  started_ = tick_started_ = Clock::now();
}

void TickPacer::wait() {
  const auto due = tick_started_ + std::chrono::duration_cast<Clock::duration>(period_);
  const auto now = Clock::now();
  if (now < due) {
    std::this_thread::sleep_until(due);
    tick_started_ = due;
  } else {
    ++overruns_;
    tick_started_ = now;
  }
}

double TickPacer::elapsed_s() const {
  return std::chrono::duration<double>(Clock::now() - started_).count();
}

}  // namespace tissueguard::loop

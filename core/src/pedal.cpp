#include "tissueguard/core/pedal.h"

#include <cstdio>

#include "tissueguard/core/error.h"

namespace tissueguard {

PedalGestureOptions::Kind parse_pedal_gesture(const std::string& s) {
  if (s == "tap") return PedalGestureOptions::Kind::kTap;
  if (s == "hold") return PedalGestureOptions::Kind::kHold;
  throw ConfigError("pedal gesture '" + s + "' is not one of: tap, hold");
}

const char* to_string(PedalGestureOptions::Kind k) {
  return k == PedalGestureOptions::Kind::kTap ? "tap" : "hold";
}

PedalGesture::PedalGesture(PedalGestureOptions options) : o_(options) {
  if (!(o_.tap_max_s > 0) || !(o_.hold_s > 0))
    throw ConfigError("pedal gesture: tap_max_s and hold_s must be > 0");
}

void PedalGesture::arm(double t_s) {
  armed_ = true;
  armed_at_s_ = t_s;
  // A press in progress began before the question: it does not count.
  down_counts_ = false;
  refusal_.clear();
}

void PedalGesture::disarm() {
  armed_ = false;
  down_counts_ = false;
}

bool PedalGesture::update(bool pressed, double t_s) {
  refused_ = false;
  if (pressed && !down_) {
    down_ = true;
    down_at_s_ = t_s;
    down_counts_ = armed_ && t_s >= armed_at_s_;
    return poll(t_s);
  }
  if (!pressed && down_) {
    down_ = false;
    const double held = t_s - down_at_s_;
    if (!armed_) return false;
    if (!down_counts_) {
      refusal_ = "pedal was already down when the question was asked: release and press again";
      refused_ = true;
      return false;
    }
    down_counts_ = false;
    if (o_.kind == PedalGestureOptions::Kind::kTap) {
      if (held <= o_.tap_max_s) {
        disarm();
        return true;
      }
      char b[96];
      std::snprintf(b, sizeof b, "pedal held %.2f s: a tap is released within %.2f s", held,
                    o_.tap_max_s);
      refusal_ = b;
      refused_ = true;
      return false;
    }
    char b[96];
    std::snprintf(b, sizeof b, "pedal released after %.2f s: hold it %.2f s", held, o_.hold_s);
    refusal_ = b;
    refused_ = true;
    return false;
  }
  return poll(t_s);
}

bool PedalGesture::poll(double t_s) {
  if (!armed_ || !down_ || !down_counts_ || o_.kind != PedalGestureOptions::Kind::kHold)
    return false;
  if (t_s - down_at_s_ < o_.hold_s) return false;
  disarm();
  return true;
}

}  // namespace tissueguard

// The foot-pedal gesture: only a deliberate press that starts after the question counts.
#include "tissueguard/core/pedal.h"

#include <doctest/doctest.h>

#include "tissueguard/core/error.h"

using namespace tissueguard;

namespace {
PedalGestureOptions tap() { return {PedalGestureOptions::Kind::kTap, 0.6, 0.5}; }
PedalGestureOptions hold() { return {PedalGestureOptions::Kind::kHold, 0.6, 0.5}; }
}  // namespace

TEST_CASE("a tap after the question completes the gesture once, at the release") {
  PedalGesture g(tap());
  g.arm(10.0);
  CHECK_FALSE(g.update(true, 10.2));
  CHECK_FALSE(g.update(true, 10.3));  // repeated samples of the same press
  CHECK(g.update(false, 10.5));
  CHECK_FALSE(g.armed());
  CHECK_FALSE(g.update(true, 10.7));  // disarmed: the next press is not an answer
  CHECK_FALSE(g.update(false, 10.8));
}

TEST_CASE("a pedal held down from before the question does not answer it") {
  PedalGesture g(tap());
  CHECK_FALSE(g.update(true, 9.0));  // the foot rests on the pedal
  g.arm(10.0);
  CHECK_FALSE(g.update(true, 10.1));
  CHECK_FALSE(g.update(false, 10.2));  // released: still not an answer
  CHECK(g.last_refusal().find("already down") != std::string::npos);
  CHECK(g.refused());
  CHECK(g.armed());
  CHECK_FALSE(g.update(true, 10.4));  // pressed again, deliberately
  CHECK_FALSE(g.refused());
  CHECK(g.update(false, 10.6));
}

TEST_CASE("a press that began before arming but is sampled only after it does not count") {
  PedalGesture g(tap());
  g.arm(10.0);
  CHECK_FALSE(g.update(true, 9.9));  // stamped before the question
  CHECK_FALSE(g.update(false, 10.1));
}

TEST_CASE("a tap held too long is refused with the reason") {
  PedalGesture g(tap());
  g.arm(0.0);
  CHECK_FALSE(g.update(true, 1.0));
  CHECK_FALSE(g.update(false, 2.0));
  CHECK(g.last_refusal().find("tap") != std::string::npos);
  CHECK(g.refused());
  CHECK(g.armed());
}

TEST_CASE("a hold completes once the press has lasted hold_s, with or without new samples") {
  PedalGesture g(hold());
  g.arm(0.0);
  CHECK_FALSE(g.update(true, 1.0));
  CHECK_FALSE(g.poll(1.3));
  CHECK(g.poll(1.5));
  CHECK_FALSE(g.poll(1.6));  // once
  PedalGesture h(hold());
  h.arm(0.0);
  CHECK_FALSE(h.update(true, 1.0));
  CHECK_FALSE(h.update(false, 1.2));  // too short
  CHECK(h.last_refusal().find("hold") != std::string::npos);
  CHECK_FALSE(h.update(true, 2.0));
  CHECK(h.update(true, 2.6));
}

TEST_CASE("a hold that began before the question never completes") {
  PedalGesture g(hold());
  CHECK_FALSE(g.update(true, 0.0));
  g.arm(1.0);
  CHECK_FALSE(g.poll(5.0));
  CHECK_FALSE(g.update(true, 6.0));
}

TEST_CASE("gesture names parse and bad options are refused") {
  CHECK(parse_pedal_gesture("tap") == PedalGestureOptions::Kind::kTap);
  CHECK(parse_pedal_gesture("hold") == PedalGestureOptions::Kind::kHold);
  CHECK_THROWS_AS(parse_pedal_gesture("double"), ConfigError);
  CHECK_THROWS_AS(PedalGesture({PedalGestureOptions::Kind::kTap, 0.0, 0.5}), ConfigError);
}

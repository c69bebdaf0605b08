// The camera frame gate of the loop (core/frame_gate.h), without a camera.
#include "tissueguard/core/frame_gate.h"

#include <doctest/doctest.h>

using namespace tissueguard;

namespace {

CameraFrame frame_at(double stamp_s, long sequence) {
  CameraFrame f;
  f.stamp_s = stamp_s;
  f.sequence = sequence;
  return f;
}

}  // namespace

TEST_CASE("a new, fresh frame passes the gate and reports its age") {
  const CameraFrame f = frame_at(10.0, 7);
  const FrameVerdict v = check_frame(&f, 10.05, 0.5, {6, 9.9});
  CHECK(v.ok);
  CHECK(v.reason.empty());
  CHECK(v.age_s == doctest::Approx(0.05));
  // The first frame of a session (nothing decided on yet) passes too.
  CHECK(check_frame(&f, 10.05, 0.5, {}).ok);
}

TEST_CASE("no frame is a silent camera") {
  const FrameVerdict v = check_frame(nullptr, 1.0, 0.5, {});
  CHECK_FALSE(v.ok);
  CHECK(v.reason == "camera silent: no frame received");
}

TEST_CASE("a frame with a zero or negative stamp is invalid, whatever its age") {
  for (double stamp : {0.0, -1.0}) {
    const CameraFrame f = frame_at(stamp, 3);
    const FrameVerdict v = check_frame(&f, 0.0, 0.5, {});
    CHECK_FALSE(v.ok);
    CHECK(v.reason == "camera frame has a zero stamp (invalid)");
  }
}

TEST_CASE("a frame older than the limit is stale, and the limit itself still passes") {
  const CameraFrame f = frame_at(10.0, 7);
  const FrameVerdict stale = check_frame(&f, 10.75, 0.5, {});
  CHECK_FALSE(stale.ok);
  CHECK(stale.reason == "camera stale: newest frame 0.75 s old (limit 0.50 s)");
  CHECK(stale.age_s == doctest::Approx(0.75));
  CHECK(check_frame(&f, 10.5, 0.5, {}).ok);
}

TEST_CASE("a frame with the last decided sequence or stamp is frozen") {
  const CameraFrame f = frame_at(10.0, 7);
  CHECK(check_frame(&f, 10.1, 0.5, {7, 9.0}).reason ==
        "camera frozen: no new frame since the last decision");
  CHECK(check_frame(&f, 10.1, 0.5, {6, 10.0}).reason ==
        "camera frozen: no new frame since the last decision");
  CHECK_FALSE(check_frame(&f, 10.1, 0.5, {7, 10.0}).ok);
}

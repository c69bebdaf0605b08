// When a tool came to rest (core/rest_tracker.h), from a stream of measured poses.
#include "tissueguard/core/rest_tracker.h"

#include <doctest/doctest.h>

#include <cmath>

#include "tissueguard/core/error.h"

using namespace tissueguard;
using tissueguard::hw::RestTracker;

namespace {

Pose at(double x_m, double angle_rad = 0.0) {
  Pose p;
  p.position_m = Eigen::Vector3d(x_m, 0.02, 0.05);
  p.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()));
  return p;
}

}  // namespace

TEST_CASE("a tool that never moved has rested since its first pose") {
  RestTracker r;
  CHECK(r.since_s() == 0.0);
  for (int k = 0; k < 10; ++k) r.update(at(0.01 + 2e-6 * (k % 2)), 1.0 + 0.01 * k);
  CHECK(r.since_s() == doctest::Approx(1.0));
}

TEST_CASE("a move restarts the rest at the first pose where the tool stopped") {
  RestTracker r;
  r.update(at(0.0), 1.0);
  // 10 mm at 20 mm/s, sampled at 100 Hz; then still.
  double t = 1.0;
  for (int k = 1; k <= 50; ++k) r.update(at(0.0002 * k), t += 0.01);
  const double stopped_at = t;
  CHECK(r.since_s() == doctest::Approx(stopped_at));  // the last moving pose anchors the rest
  for (int k = 0; k < 30; ++k) r.update(at(0.01 + 1e-6 * (k % 3)), t += 0.01);
  CHECK(r.since_s() == doctest::Approx(stopped_at));
  // A slow creep leaves the band in the end: a creeping tool is not at rest.
  for (int k = 1; k <= 30; ++k) r.update(at(0.01 + 1e-5 * k), t += 0.01);
  CHECK(r.since_s() > stopped_at + 0.05);
}

TEST_CASE("a rotation alone is motion") {
  RestTracker r;
  r.update(at(0.0, 0.0), 1.0);
  r.update(at(0.0, 0.0005), 1.1);
  CHECK(r.since_s() == doctest::Approx(1.0));
  r.update(at(0.0, 0.01), 1.2);
  CHECK(r.since_s() == doctest::Approx(1.2));
}

TEST_CASE("a running trajectory is motion until the next pose, whatever the poses say") {
  RestTracker r;
  r.update(at(0.0), 1.0);
  r.moving();
  CHECK(r.since_s() == 0.0);
  r.update(at(0.0), 1.5);
  CHECK(r.since_s() == doctest::Approx(1.5));
}

TEST_CASE("invalid, zero-stamped, non-finite or older poses are ignored") {
  RestTracker r;
  r.update(at(0.0), 2.0);
  r.update(at(0.05), 0.0);
  r.update(at(0.05), 1.0);  // older than the last
  r.update(at(NAN), 3.0);
  CHECK(r.since_s() == doctest::Approx(2.0));
  CHECK_THROWS_AS(RestTracker(0.0, 1e-3), ConfigError);
  CHECK_THROWS_AS(RestTracker(1e-4, NAN), ConfigError);
}

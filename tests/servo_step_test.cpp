#include "tissueguard/core/servo_step.h"

#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "tissueguard/core/error.h"

using namespace tissueguard;

namespace {
EnsembleEstimate action(Eigen::Vector3d p_mm, Eigen::Matrix3d r = Eigen::Matrix3d::Identity()) {
  EnsembleEstimate e;
  e.translation_mm = p_mm;
  e.rotation = r;
  return e;
}
Pose at(Eigen::Vector3d p) {
  Pose pose;
  pose.position_m = p;
  return pose;
}
}  // namespace

TEST_CASE("a small action is applied unchanged in the base frame") {
  StepLimits lim;
  auto plan = plan_step(at({0.01, 0.02, 0.05}), action({2, -1, 3}), lim);
  CHECK((plan.goal.position_m - Eigen::Vector3d(0.012, 0.019, 0.053)).norm() < 1e-12);
  CHECK_FALSE(plan.clamped_translation);
  CHECK(plan.note.empty());
}

TEST_CASE("a long translation is clamped to the per-step limit along its direction") {
  StepLimits lim;
  lim.max_translation_m = 0.005;
  auto plan = plan_step(at({0, 0, 0.05}), action({30, 40, 0}), lim);  // 50 mm along (3,4,0)
  CHECK(plan.clamped_translation);
  CHECK(plan.applied_translation_m.norm() == doctest::Approx(0.005));
  CHECK(plan.applied_translation_m.x() == doctest::Approx(0.003));
  CHECK(plan.applied_translation_m.y() == doctest::Approx(0.004));
}

TEST_CASE("the rotation is clamped about its own axis and left-multiplies the measured one") {
  StepLimits lim;
  lim.max_rotation_rad = 0.2;
  Pose start = at({0, 0, 0.05});
  start.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  Eigen::Matrix3d big = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  auto plan = plan_step(start, action({0, 0, 0}, big), lim);
  CHECK(plan.clamped_rotation);
  Eigen::Matrix3d expected = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                             start.orientation.toRotationMatrix();
  CHECK((plan.goal.orientation.toRotationMatrix() - expected).norm() < 1e-9);
}

TEST_CASE("a goal outside the workspace is kept inside the box") {
  StepLimits lim;
  lim.workspace_max_m = {0.1, 0.1, 0.1};
  auto plan = plan_step(at({0.099, 0, 0.05}), action({5, 0, 0}), lim);
  CHECK(plan.clamped_workspace);
  CHECK(plan.goal.position_m.x() == doctest::Approx(0.1));
}

TEST_CASE("non-finite actions and a tool far outside the workspace are impossible steps") {
  StepLimits lim;
  CHECK_THROWS_AS(plan_step(at({0, 0, 0.05}), action({NAN, 0, 0}), lim), EnsembleError);
  CHECK_THROWS_AS(plan_step(at({1.0, 0, 0.05}), action({0, 0, 0}), lim), EnsembleError);
}

TEST_CASE("a step gain commands that share of the translation and of the rotation angle") {
  StepLimits lim;
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  auto plan = plan_step(at({0, 0, 0.05}), action({4, -2, 0}, r), lim, 0.5);
  CHECK((plan.applied_translation_m - Eigen::Vector3d(0.002, -0.001, 0)).norm() < 1e-12);
  CHECK(plan.applied_rotation_rad == doctest::Approx(0.1));
  CHECK_FALSE(plan.clamped_translation);
  // The limits apply to the commanded share: 0.5 x 30 mm is still clamped to 10 mm.
  auto far = plan_step(at({0, 0, 0.05}), action({30, 0, 0}), lim, 0.5);
  CHECK(far.clamped_translation);
  CHECK(far.applied_translation_m.norm() == doctest::Approx(0.010));
}

TEST_CASE("a step gain outside zero to one is an impossible step") {
  StepLimits lim;
  CHECK_THROWS_AS(plan_step(at({0, 0, 0.05}), action({1, 0, 0}), lim, 0.0), EnsembleError);
  CHECK_THROWS_AS(plan_step(at({0, 0, 0.05}), action({1, 0, 0}), lim, 1.5), EnsembleError);
  CHECK_THROWS_AS(plan_step(at({0, 0, 0.05}), action({1, 0, 0}), lim, NAN), EnsembleError);
}

TEST_CASE("a measured orientation that is not a unit quaternion is an impossible step") {
  StepLimits lim;
  const Eigen::Vector4d bad[] = {{0, 0, 0, 0}, {5, 0, 0, 0}, {0, 0, 0, 2}, {0.6, 0, 0, 0.6}};
  for (const auto& c : bad) {
    Pose p = at({0.01, 0.0, 0.05});
    p.orientation.coeffs() = c;  // x, y, z, w
    INFO(c.transpose());
    CHECK_FALSE(p.valid());
    CHECK_THROWS_AS(plan_step(p, action({1, 0, 0}), lim), EnsembleError);
  }
  Pose ok = at({0.01, 0.0, 0.05});
  ok.orientation.coeffs() << 0, 0, 0, 1.0004;  // float transport: inside the tolerance
  CHECK(ok.valid());
  CHECK_NOTHROW(plan_step(ok, action({1, 0, 0}), lim));
}

TEST_CASE("the commanded rotation from the measured tool never exceeds max_rotation_rad") {
  StepLimits lim;
  lim.max_rotation_rad = 0.2;
  for (int k = 0; k < 50; ++k) {
    Pose p = at({0.0, 0.0, 0.05});
    p.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.37 * k, Eigen::Vector3d(1, k, 2).normalized()));
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(0.11 * k, Eigen::Vector3d(k % 3, 1, -1).normalized()).toRotationMatrix();
    const auto plan = plan_step(p, action({0, 0, 0}, r), lim);
    CHECK(plan.goal.orientation.angularDistance(p.orientation) <= 0.2 + 1e-9);
  }
}

TEST_CASE("an action whose rotation is not a rotation matrix is an impossible step") {
  StepLimits lim;
  const Eigen::Matrix3d scaled = 5.0 * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d mirror = Eigen::Vector3d(1, 1, -1).asDiagonal();
  CHECK_THROWS_AS(plan_step(at({0, 0, 0.05}), action({1, 0, 0}, scaled), lim), EnsembleError);
  CHECK_THROWS_AS(plan_step(at({0, 0, 0.05}), action({1, 0, 0}, mirror), lim), EnsembleError);
}

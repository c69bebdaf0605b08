#include "tissueguard/core/uncertainty.h"

#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "tissueguard/core/error.h"

using namespace tissueguard;

namespace {
MemberPrediction member(Eigen::Vector3d p, Eigen::Matrix3d r = Eigen::Matrix3d::Identity()) {
  return MemberPrediction{p, r};
}
Eigen::Matrix3d rot(double angle, Eigen::Vector3d axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}
}  // namespace

TEST_CASE("identical members give zero variances and their own action") {
  Eigen::Matrix3d r = rot(0.3, {1, 2, 3});
  MemberPredictions m(5, member({1, -2, 3}, r));
  auto e = aggregate(m);
  CHECK(e.var_position_mm2 == doctest::Approx(0.0));
  CHECK(e.var_rotation_rad == doctest::Approx(0.0).epsilon(1e-6));
  CHECK((e.translation_mm - Eigen::Vector3d(1, -2, 3)).norm() < 1e-12);
  CHECK((e.rotation - r).norm() < 1e-9);
}

TEST_CASE("two rotations of plus and minus theta about one axis average to the identity") {
  // Mean of Rz(+t) and Rz(-t) is diag(cos t, cos t, 1): its SVD projection is I, and each
  // member is t away from I, so Var(R) = t.
  const double t = 0.4;
  MemberPredictions m{member({0, 0, 0}, rot(t, {0, 0, 1})), member({0, 0, 0}, rot(-t, {0, 0, 1}))};
  auto e = aggregate(m);
  CHECK((e.rotation - Eigen::Matrix3d::Identity()).norm() < 1e-9);
  CHECK(e.var_rotation_rad == doctest::Approx(t));
}

TEST_CASE("position variance is the mean squared distance to the mean") {
  // Points (0,0,0), (2,0,0), (0,4,0), (2,4,0): mean (1,2,0); squared distances all 1+4 = 5.
  MemberPredictions m{member({0, 0, 0}), member({2, 0, 0}), member({0, 4, 0}), member({2, 4, 0})};
  auto e = aggregate(m);
  CHECK(e.translation_mm.isApprox(Eigen::Vector3d(1, 2, 0)));
  CHECK(e.var_position_mm2 == doctest::Approx(5.0));
}

TEST_CASE("projection corrects a mean matrix whose plain U V-transpose is a reflection") {
  // diag(1, 1, -0.2) has SVD U = diag(1,1,-1), V = I (or equivalent): U V^T has det -1.
  // The closest rotation is the identity (flip the column of the smallest singular value).
  Eigen::Matrix3d m = Eigen::Vector3d(1, 1, -0.2).asDiagonal();
  Eigen::Matrix3d r = project_to_rotation(m);
  CHECK(r.determinant() == doctest::Approx(1.0));
  CHECK((r - Eigen::Matrix3d::Identity()).norm() < 1e-9);
}

TEST_CASE("geodesic angle uses the relative rotation and is zero for equal rotations") {
  Eigen::Matrix3d a = rot(1.0, {0, 1, 0});
  CHECK(geodesic_angle_rad(a, a) == doctest::Approx(0.0).epsilon(1e-7));
  // Without the transpose, tr(A A) would give the angle 2.0 here, not 0.
  CHECK(geodesic_angle_rad(a, rot(0.25, {0, 1, 0})) == doctest::Approx(0.75));
}

TEST_CASE("aggregation rejects fewer than two members, NaN and non-rotations") {
  CHECK_THROWS_AS(aggregate({member({0, 0, 0})}), EnsembleError);
  CHECK_THROWS_AS(aggregate({}), EnsembleError);
  MemberPredictions nan{member({0, 0, 0}), member({NAN, 0, 0})};
  CHECK_THROWS_WITH_AS(aggregate(nan), doctest::Contains("member 1"), EnsembleError);
  Eigen::Matrix3d scaled = 1.1 * Eigen::Matrix3d::Identity();
  MemberPredictions bad{member({0, 0, 0}), member({0, 0, 0}, scaled)};
  CHECK_THROWS_WITH_AS(aggregate(bad), doctest::Contains("not orthonormal"), EnsembleError);
  Eigen::Matrix3d reflection = Eigen::Vector3d(1, 1, -1).asDiagonal();
  MemberPredictions refl{member({0, 0, 0}), member({0, 0, 0}, reflection)};
  CHECK_THROWS_AS(aggregate(refl), EnsembleError);
}

TEST_CASE("averaging over draws takes each member's mean translation and projected mean rotation") {
  const Eigen::Vector3d axis(0, 0, 1);
  std::vector<MemberPredictions> draws = {
      {member({1, 0, 0}, rot(0.2, axis)), member({0, 4, 0}, rot(0.1, axis))},
      {member({3, 0, 0}, rot(0.4, axis)), member({0, 2, 0}, rot(0.1, axis))}};
  const MemberPredictions m = average_over_draws(draws);
  REQUIRE(m.size() == 2);
  CHECK((m[0].translation_mm - Eigen::Vector3d(2, 0, 0)).norm() < 1e-12);
  CHECK((m[1].translation_mm - Eigen::Vector3d(0, 3, 0)).norm() < 1e-12);
  CHECK(geodesic_angle_rad(m[0].rotation, rot(0.3, axis)) <
        1e-6);  // the mean of 0.2 and 0.4 about z
  CHECK(is_rotation(m[0].rotation));
  CHECK(geodesic_angle_rad(m[1].rotation, rot(0.1, axis)) < 1e-6);
  // One draw is returned as it is.
  CHECK(average_over_draws({draws[0]})[1].translation_mm == draws[0][1].translation_mm);
}

TEST_CASE("averaging over draws rejects no draws, unequal member counts and NaN") {
  CHECK_THROWS_AS(average_over_draws({}), EnsembleError);
  CHECK_THROWS_AS(average_over_draws({{member({0, 0, 0})}, {member({0, 0, 0}), member({1, 0, 0})}}),
                  EnsembleError);
  CHECK_THROWS_AS(average_over_draws({{member({0, 0, 0})}, {member({NAN, 0, 0})}}), EnsembleError);
}

TEST_CASE("the slope tracker gives no slope at t = 0 and signed differences afterwards") {
  SlopeTracker s;
  EnsembleEstimate e;
  e.var_position_mm2 = 4.0;
  e.var_rotation_rad = 0.2;
  CHECK_FALSE(s.push(e).has_value());
  e.var_position_mm2 = 1.5;  // falling variance: negative slope (the healthy sign)
  e.var_rotation_rad = 0.3;  // rising: positive
  auto u = s.push(e);
  REQUIRE(u.has_value());
  CHECK(u->position_mm2 == doctest::Approx(-2.5));
  CHECK(u->rotation_rad == doctest::Approx(0.1));
  CHECK(s.steps() == 2);
  s.reset();
  CHECK(s.steps() == 0);
  CHECK_FALSE(s.push(e).has_value());
}

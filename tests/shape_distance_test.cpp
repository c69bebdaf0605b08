#include <doctest/doctest.h>

#include <cmath>

#include "tissueguard/cloud/shape_distance.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;

TEST_CASE("identical clouds are at zero distance") {
  Eigen::Matrix3Xf a = Eigen::Matrix3Xf::Random(3, 100);
  auto d = cloud::shape_distance(a, a);
  CHECK(d.chamfer_mm == doctest::Approx(0.0));
  CHECK(d.reference_m == doctest::Approx(0.0));
}

TEST_CASE("a cloud shifted by 2 mm is 2 mm away in both measures") {
  // 4 points far apart (10 cm) shifted by 2 mm along z: every nearest neighbour is the
  // shifted twin, so the Chamfer is 2 mm and the reference norm is sqrt(4 * 0.002^2) = 4 mm.
  Eigen::Matrix3Xf a(3, 4);
  a << 0, 0.1, 0, 0.1, 0, 0, 0.1, 0.1, 0, 0, 0, 0;
  Eigen::Matrix3Xf b = a;
  b.row(2).array() += 0.002f;
  auto d = cloud::shape_distance(a, b);
  CHECK(d.chamfer_mm == doctest::Approx(2.0).epsilon(1e-4));
  CHECK(d.reference_m == doctest::Approx(0.004).epsilon(1e-4));
}

TEST_CASE("empty and non-finite clouds are rejected") {
  Eigen::Matrix3Xf a = Eigen::Matrix3Xf::Random(3, 10), e(3, 0);
  CHECK_THROWS_AS(cloud::shape_distance(a, e), CloudError);
  a(0, 3) = NAN;
  CHECK_THROWS_AS(cloud::shape_distance(a, a), CloudError);
}

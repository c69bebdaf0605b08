// The input cloud's geometry (core/policy geometry.h): the compact form the trainer keeps
// per sample and its expansion, checked against the definitions of the grouping.
#include "tissueguard/policy/geometry.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "policy_test_support.h"
#include "tissueguard/core/error.h"
#include "tissueguard/policy/architecture.h"

using namespace tissueguard;
using namespace tissueguard::policy;

namespace {

// The slab's xyz, channel-major, as the trainer and the loop hand it over.
std::vector<float> slab_xyz(const Architecture& a, unsigned seed) {
  const NetworkInput in = test::slab_input(a.points, a.current_channels, seed);
  std::vector<float> xyz(static_cast<std::size_t>(3 * a.points));
  for (int c = 0; c < 3; ++c)
    for (int j = 0; j < a.points; ++j)
      xyz[static_cast<std::size_t>(c * a.points + j)] = in.current(c, j);
  return xyz;
}

float squared(const float* p, const float* q) {
  const float dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
  return dx * dx + dy * dy + dz * dz;
}

}  // namespace

TEST_CASE("the expanded compact geometry is each centre's nearest points with their offsets") {
  const Architecture a = reference_architecture();
  const std::vector<float> xyz = slab_xyz(a, 11);
  const CompactTowerGeometry c = compact_tower_geometry(xyz.data(), a.points, a);
  const TowerGeometry g = expand(c);
  REQUIRE(g.levels.size() == a.levels.size());
  std::vector<float> pts = c.xyz;  // the level's input points, point-major
  for (std::size_t l = 0; l < g.levels.size(); ++l) {
    CAPTURE(l);
    const LevelGeometry& L = g.levels[l];
    const CompactLevelGeometry& C = c.levels[l];
    const int n = L.inputs;
    REQUIRE(static_cast<int>(pts.size()) == 3 * n);
    REQUIRE(static_cast<int>(C.inverse_density.size()) == n);
    for (int s = 0; s < L.centres; ++s) {
      const float* centre = &L.centre_xyz[static_cast<std::size_t>(3 * s)];
      if (!C.group_all)
        CHECK(std::equal(centre, centre + 3, &pts[static_cast<std::size_t>(3 * C.centre_idx[s])]));
      // The group's farthest member is no farther than the nearest point left out.
      std::vector<bool> in_group(static_cast<std::size_t>(n), false);
      float farthest = 0, max_inverse = 0;
      for (int k = 0; k < L.neighbours; ++k) {
        const std::size_t e = static_cast<std::size_t>(s) * L.neighbours + k;
        const std::int64_t j = L.group_idx[e];
        REQUIRE(j >= 0);
        REQUIRE(j < n);
        in_group[static_cast<std::size_t>(j)] = true;
        const float* p = &pts[static_cast<std::size_t>(3 * j)];
        if (!C.group_all) farthest = std::max(farthest, squared(p, centre));
        for (int d = 0; d < 3; ++d) CHECK(L.offsets[3 * e + d] == p[d] - centre[d]);
        max_inverse = std::max(max_inverse, C.inverse_density[static_cast<std::size_t>(j)]);
      }
      CHECK(std::count(in_group.begin(), in_group.end(), true) == L.neighbours);
      for (int j = 0; j < n && !C.group_all; ++j)
        if (!in_group[static_cast<std::size_t>(j)])
          CHECK(squared(&pts[static_cast<std::size_t>(3 * j)], centre) >= farthest);
      for (int k = 0; k < L.neighbours; ++k) {
        const std::size_t e = static_cast<std::size_t>(s) * L.neighbours + k;
        CHECK(L.density_scale[e] ==
              C.inverse_density[static_cast<std::size_t>(L.group_idx[e])] / max_inverse);
      }
    }
    pts = L.centre_xyz;
  }
  // tower_geometry is this expansion.
  const TowerGeometry direct = tower_geometry(xyz.data(), a.points, a);
  for (std::size_t l = 0; l < g.levels.size(); ++l) {
    CHECK(direct.levels[l].group_idx == g.levels[l].group_idx);
    CHECK(direct.levels[l].offsets == g.levels[l].offsets);
    CHECK(direct.levels[l].density_scale == g.levels[l].density_scale);
    CHECK(direct.levels[l].centre_xyz == g.levels[l].centre_xyz);
  }
}

TEST_CASE(
    "the compact geometry of a reference cloud takes under a fifth of the full one's memory") {
  const Architecture a = reference_architecture();
  const std::vector<float> xyz = slab_xyz(a, 12);
  const CompactTowerGeometry c = compact_tower_geometry(xyz.data(), a.points, a);
  const TowerGeometry g = expand(c);
  CHECK(g.bytes() > 500'000);
  CHECK(c.bytes() * 5 < g.bytes());
}

TEST_CASE("a cloud with a point that is not finite is refused, naming the point") {
  const Architecture a = lite_architecture();
  std::vector<float> xyz = slab_xyz(a, 13);
  xyz[static_cast<std::size_t>(a.points + 7)] = std::nanf("");  // y of point 7
  CHECK_THROWS_WITH_AS(compact_tower_geometry(xyz.data(), a.points, a),
                       "cloud point 7 is not finite", CloudError);
  CHECK_THROWS_AS(tower_geometry(xyz.data(), a.points - 1, a), CloudError);
}

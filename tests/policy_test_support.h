#pragma once
// Shared by the DeformerNet tests: a synthetic slab cloud as the network takes it.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "tissueguard/core/network_input.h"

namespace tissueguard::test {

/// Points uniform in a 12 x 8 x 2 cm slab at the origin; goal = the slab bent upwards;
/// manipulation channel 1 on the `marked` points nearest to a top-surface grasp point.
inline NetworkInput slab_input(int points, int channels, unsigned seed, int marked = 50) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(-0.06f, 0.06f), uy(-0.04f, 0.04f), uz(0.0f, 0.02f);
  NetworkInput in;
  in.current.setZero(channels, points);
  in.goal.setZero(3, points);
  for (int j = 0; j < points; ++j) {
    in.current(0, j) = ux(rng);
    in.current(1, j) = uy(rng);
    in.current(2, j) = uz(rng);
    in.goal(0, j) = in.current(0, j);
    in.goal(1, j) = in.current(1, j);
    in.goal(2, j) = in.current(2, j) + 0.3f * in.current(0, j) * in.current(0, j) / 0.06f;
  }
  std::vector<std::pair<float, int>> d;
  for (int j = 0; j < points; ++j) {
    const float dx = in.current(0, j) - 0.03f, dy = in.current(1, j), dz = in.current(2, j) - 0.02f;
    d.emplace_back(dx * dx + dy * dy + dz * dz, j);
  }
  marked = std::min(marked, points);
  std::partial_sort(d.begin(), d.begin() + marked, d.end());
  for (int i = 0; i < marked; ++i)
    for (int c = 3; c < channels; ++c) in.current(c, d[static_cast<std::size_t>(i)].second) = 1.0f;
  return in;
}

}  // namespace tissueguard::test

#include "tissueguard/core/sampling.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>

#include "tissueguard/core/error.h"

namespace tissueguard {

namespace {

// The distance loop is compiled for AVX-512 and AVX2 beside the baseline, the loader picking
// one (GCC function multi-versioning, as core/policy's kernels).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define TG_SAMPLING_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define TG_SAMPLING_CLONES
#endif

using v16 = float __attribute__((vector_size(64)));
using v16i = std::int32_t __attribute__((vector_size(64)));

// One step of the greedy: dist[j] = min(dist[j], |p_j - c|^2) over the padded columns, and
// the index of the largest dist (the lowest index among equal ones, as the scalar loop
// keeps the first strict maximum). Each lane keeps its own first maximum; the lanes are
// then compared value first, index second. fp-contract off: the squared distance rounds as
// the scalar sum x + (y + z) does on every target, with no fused multiply-add, so every
// clone picks the same points as the baseline.
TG_SAMPLING_CLONES __attribute__((optimize("fp-contract=off"))) int farthest_step(
    const float* x, const float* y, const float* z, float* dist, int padded, float cx, float cy,
    float cz) {
  v16 best = v16{} - 1.0f;
  v16i best_j = {};
  v16i index = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
  for (int j = 0; j < padded; j += 16) {
    // Loads by memcpy: a function returning a vector would change the ABI per clone.
    v16 px, py, pz, dj;
    std::memcpy(&px, x + j, sizeof px);
    std::memcpy(&py, y + j, sizeof py);
    std::memcpy(&pz, z + j, sizeof pz);
    std::memcpy(&dj, dist + j, sizeof dj);
    const v16 dx = px - cx, dy = py - cy, dz = pz - cz;
    const v16 d = dx * dx + (dy * dy + dz * dz);
    dj = d < dj ? d : dj;
    std::memcpy(dist + j, &dj, sizeof dj);
    const v16i larger = dj > best;
    best = larger ? dj : best;
    best_j = larger ? index : best_j;
    index += 16;
  }
  float value = best[0];
  int at = best_j[0];
  for (int i = 1; i < 16; ++i)
    if (best[i] > value || (best[i] == value && best_j[i] < at)) {
      value = best[i];
      at = best_j[i];
    }
  return at;
}

}  // namespace

std::vector<int> farthest_point_sample(const float* xyz, int n, int count, int start) {
  if (n <= 0) throw CloudError("farthest-point sampling of an empty cloud");
  if (count <= 0) throw CloudError("farthest-point sampling to a non-positive count");
  if (start < 0 || start >= n)
    throw CloudError("farthest-point sampling from point " + std::to_string(start) + " of a " +
                     std::to_string(n) + "-point cloud");
  std::vector<int> out(static_cast<std::size_t>(count));
  if (n <= count) {
    for (int i = 0; i < count; ++i) out[static_cast<std::size_t>(i)] = i % n;
    return out;
  }
  // Columns (x, y, z apart) padded to a multiple of 16; a padded point's distance stays -1,
  // below every real one, so it is never the farthest.
  const int padded = (n + 15) / 16 * 16;
  std::vector<float> x(static_cast<std::size_t>(padded), 0.0f), y(x), z(x);
  std::vector<float> dist(static_cast<std::size_t>(padded), -1.0f);
  for (int j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    x[u] = xyz[3 * j];
    y[u] = xyz[3 * j + 1];
    z[u] = xyz[3 * j + 2];
    dist[u] = std::numeric_limits<float>::infinity();
  }
  int current = start;
  for (int i = 0; i < count; ++i) {
    out[static_cast<std::size_t>(i)] = current;
    current = farthest_step(x.data(), y.data(), z.data(), dist.data(), padded, xyz[3 * current],
                            xyz[3 * current + 1], xyz[3 * current + 2]);
  }
  return out;
}

Eigen::Matrix3Xf farthest_points(const Eigen::Matrix3Xf& points, int count, int start) {
  const auto idx =
      farthest_point_sample(points.data(), static_cast<int>(points.cols()), count, start);
  Eigen::Matrix3Xf out(3, count);
  for (int i = 0; i < count; ++i) out.col(i) = points.col(idx[static_cast<std::size_t>(i)]);
  return out;
}

int draw_start(int n, int draw, int draws) {
  if (n <= 0 || draws <= 0 || draw < 0 || draw >= draws) return 0;
  return static_cast<int>((static_cast<long long>(draw) * n) / draws);
}

Eigen::RowVectorXf manipulation_channel(const Eigen::Matrix3Xf& points,
                                        const Eigen::Vector3d& grasp_m, int k) {
  const int n = static_cast<int>(points.cols());
  Eigen::RowVectorXf channel = Eigen::RowVectorXf::Zero(n);
  if (n == 0 || k <= 0) return channel;
  const Eigen::Vector3f g = grasp_m.cast<float>();
  std::vector<int> idx(static_cast<std::size_t>(n));
  std::iota(idx.begin(), idx.end(), 0);
  const int kk = std::min(k, n);
  std::vector<float> d(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) d[static_cast<std::size_t>(j)] = (points.col(j) - g).squaredNorm();
  std::nth_element(idx.begin(), idx.begin() + (kk - 1), idx.end(), [&](int a, int b) {
    const float da = d[static_cast<std::size_t>(a)], db = d[static_cast<std::size_t>(b)];
    return da < db || (da == db && a < b);
  });
  for (int i = 0; i < kk; ++i) channel[idx[static_cast<std::size_t>(i)]] = 1.0f;
  return channel;
}

NetworkInput make_network_input(const Eigen::Matrix3Xf& current_m, const Eigen::Matrix3Xf& goal_m,
                                const std::vector<Eigen::Vector3d>& grasps_m, int k) {
  if (grasps_m.empty()) throw CloudError("network input needs at least one grasp point");
  NetworkInput in;
  const int p = static_cast<int>(current_m.cols());
  in.current.resize(3 + static_cast<int>(grasps_m.size()), p);
  in.current.topRows(3) = current_m;
  for (std::size_t g = 0; g < grasps_m.size(); ++g)
    in.current.row(3 + static_cast<int>(g)) = manipulation_channel(current_m, grasps_m[g], k);
  in.goal = goal_m;
  return in;
}

}  // namespace tissueguard

#include "tissueguard/core/sampling.h"

#include <algorithm>
#include <limits>
#include <numeric>
#include <string>

#include "tissueguard/core/error.h"

namespace tissueguard {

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
  std::vector<float> dist(static_cast<std::size_t>(n), std::numeric_limits<float>::infinity());
  int current = start;
  for (int i = 0; i < count; ++i) {
    out[static_cast<std::size_t>(i)] = current;
    const float cx = xyz[3 * current], cy = xyz[3 * current + 1], cz = xyz[3 * current + 2];
    int best = 0;
    float best_d = -1.0f;
    for (int j = 0; j < n; ++j) {
      const float dx = xyz[3 * j] - cx, dy = xyz[3 * j + 1] - cy, dz = xyz[3 * j + 2] - cz;
      // x + (y + z): the sum in the order Eigen's squaredNorm of a 3-vector takes, which
      // the loop's sampling used before it was shared; another order moves near-ties.
      const float d = dx * dx + (dy * dy + dz * dz);
      float& dj = dist[static_cast<std::size_t>(j)];
      if (d < dj) dj = d;
      if (dj > best_d) {
        best_d = dj;
        best = j;
      }
    }
    current = best;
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

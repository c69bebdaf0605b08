#include <algorithm>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "tissueguard/cloud/preprocess.h"
#include "tissueguard/core/error.h"

namespace tissueguard::cloud {

int draw_start(int n, int draw, int draws) {
  if (n <= 0 || draws <= 0 || draw < 0 || draw >= draws) return 0;
  return static_cast<int>((static_cast<long long>(draw) * n) / draws);
}

Eigen::Matrix3Xf farthest_point_sample(const Eigen::Matrix3Xf& points, int count, int start) {
  const int n = static_cast<int>(points.cols());
  if (n == 0) throw CloudError("farthest-point sampling of an empty cloud");
  if (count <= 0) throw CloudError("farthest-point sampling to a non-positive count");
  if (start < 0 || start >= n)
    throw CloudError("farthest-point sampling from point " + std::to_string(start) + " of a " +
                     std::to_string(n) + "-point cloud");
  Eigen::Matrix3Xf out(3, count);
  if (n <= count) {
    // Too few points: keep all, then repeat from the start (filter_frame rejects such
    // clouds long before this in the servo loop; datasets may use it).
    for (int i = 0; i < count; ++i) out.col(i) = points.col(i % n);
    return out;
  }
  std::vector<float> dist(n, std::numeric_limits<float>::infinity());
  int current = start;
  for (int i = 0; i < count; ++i) {
    out.col(i) = points.col(current);
    const Eigen::Vector3f c = points.col(current);
    int best = 0;
    float best_d = -1.0f;
    for (int j = 0; j < n; ++j) {
      const float d = (points.col(j) - c).squaredNorm();
      if (d < dist[j]) dist[j] = d;
      if (dist[j] > best_d) {
        best_d = dist[j];
        best = j;
      }
    }
    current = best;
  }
  return out;
}

Eigen::RowVectorXf manipulation_channel(const Eigen::Matrix3Xf& points,
                                        const Eigen::Vector3d& grasp_m, int k) {
  const int n = static_cast<int>(points.cols());
  Eigen::RowVectorXf channel = Eigen::RowVectorXf::Zero(n);
  if (n == 0) return channel;
  const Eigen::Vector3f g = grasp_m.cast<float>();
  std::vector<int> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  const int kk = std::min(k, n);
  std::vector<float> d(n);
  for (int j = 0; j < n; ++j) d[j] = (points.col(j) - g).squaredNorm();
  std::nth_element(idx.begin(), idx.begin() + (kk - 1), idx.end(),
                   [&](int a, int b) { return d[a] < d[b] || (d[a] == d[b] && a < b); });
  for (int i = 0; i < kk; ++i) channel[idx[i]] = 1.0f;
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

}  // namespace tissueguard::cloud

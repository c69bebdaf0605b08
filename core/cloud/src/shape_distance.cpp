#include "tissueguard/cloud/shape_distance.h"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <cmath>

#include "tissueguard/core/error.h"

namespace tissueguard::cloud {

namespace {
pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const Eigen::Matrix3Xf& m) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  for (Eigen::Index i = 0; i < m.cols(); ++i) c->push_back(pcl::PointXYZ(m(0, i), m(1, i), m(2, i)));
  return c;
}
// Nearest-neighbour distances [m] from every point of `from` to the cloud in `tree`.
std::vector<double> nn_distances(const Eigen::Matrix3Xf& from, pcl::KdTreeFLANN<pcl::PointXYZ>& tree) {
  std::vector<double> d;
  d.reserve(from.cols());
  std::vector<int> idx(1);
  std::vector<float> sq(1);
  for (Eigen::Index i = 0; i < from.cols(); ++i) {
    tree.nearestKSearch(pcl::PointXYZ(from(0, i), from(1, i), from(2, i)), 1, idx, sq);
    d.push_back(std::sqrt(static_cast<double>(sq[0])));
  }
  return d;
}
}  // namespace

ShapeDistance shape_distance(const Eigen::Matrix3Xf& current_m, const Eigen::Matrix3Xf& goal_m) {
  if (current_m.cols() == 0 || goal_m.cols() == 0)
    throw CloudError("shape distance of an empty cloud");
  if (!current_m.allFinite() || !goal_m.allFinite())
    throw CloudError("shape distance of a cloud with non-finite points");
  pcl::KdTreeFLANN<pcl::PointXYZ> tc, tg;
  tc.setInputCloud(to_pcl(current_m));
  tg.setInputCloud(to_pcl(goal_m));
  const auto g2c = nn_distances(goal_m, tc);
  const auto c2g = nn_distances(current_m, tg);
  double sum_g2c = 0, sum_sq = 0, sum_c2g = 0;
  for (double d : g2c) sum_g2c += d, sum_sq += d * d;
  for (double d : c2g) sum_c2g += d;
  ShapeDistance s;
  s.goal_to_current_mean_mm = 1e3 * sum_g2c / g2c.size();
  s.chamfer_mm = 0.5 * 1e3 * (sum_g2c / g2c.size() + sum_c2g / c2g.size());
  s.reference_m = std::sqrt(sum_sq);
  return s;
}

}  // namespace tissueguard::cloud

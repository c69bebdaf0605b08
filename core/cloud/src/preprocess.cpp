#include "tissueguard/cloud/preprocess.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/console/print.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <chrono>
#include <cmath>
#include <mutex>
#include <string>

#include "tissueguard/core/error.h"

namespace tissueguard::cloud {

namespace {
void require_points(long have, int need, const std::string& stage) {
  if (have < need)
    throw CloudError("cloud has " + std::to_string(have) + " valid points after " + stage +
                     ", fewer than the " + std::to_string(need) + " required");
}
/// Silences PCL's console while it lives. RANSAC prints an error for every degenerate
/// sample it draws and then draws again; the result is checked below, so those lines are
/// noise in the user's terminal. PCL's verbosity is process-wide, so overlapping guards
/// (frames filtered on several threads) share one count and the last restores the level.
class QuietPcl {
 public:
  QuietPcl() {
    std::lock_guard<std::mutex> lock(mutex());
    if (count()++ == 0) {
      saved() = pcl::console::getVerbosityLevel();
      pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    }
  }
  ~QuietPcl() {
    std::lock_guard<std::mutex> lock(mutex());
    if (--count() == 0) pcl::console::setVerbosityLevel(saved());
  }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;
  QuietPcl(QuietPcl&&) = delete;
  QuietPcl& operator=(QuietPcl&&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  static int& count() {
    static int n = 0;
    return n;
  }
  static pcl::console::VERBOSITY_LEVEL& saved() {
    static pcl::console::VERBOSITY_LEVEL level = pcl::console::L_INFO;
    return level;
  }
};
}  // namespace

Eigen::Matrix3Xf filter_frame(const CameraFrame& frame, const PreprocessOptions& o,
                              PreprocessReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  PreprocessReport r;
  r.input_points = static_cast<int>(frame.points_m.cols());
  if (r.input_points == 0) throw CloudError("cloud is empty");
  const Eigen::Matrix3f rot = frame.base_from_camera.rotation().cast<float>();
  const Eigen::Vector3f trans = frame.base_from_camera.translation().cast<float>();
  const Eigen::Vector3f lo = o.crop_min_m.cast<float>(), hi = o.crop_max_m.cast<float>();

  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(frame.points_m.cols());
  for (Eigen::Index i = 0; i < frame.points_m.cols(); ++i) {
    const Eigen::Vector3f c = frame.points_m.col(i);
    if (!c.allFinite()) continue;
    ++r.finite_points;
    const Eigen::Vector3f b = rot * c + trans;
    if ((b.array() < lo.array()).any() || (b.array() > hi.array()).any()) continue;
    cloud->push_back(pcl::PointXYZ(b.x(), b.y(), b.z()));
  }
  r.cropped_points = static_cast<int>(cloud->size());
  require_points(r.finite_points, o.min_valid_points, "dropping NaN/inf points");
  require_points(r.cropped_points, o.min_valid_points, "cropping to the workspace box");

  if (o.remove_table_plane) {
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setOptimizeCoefficients(true);
    seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setAxis(Eigen::Vector3f::UnitZ());
    seg.setEpsAngle(o.table_max_tilt_rad);
    seg.setDistanceThreshold(o.table_distance_m);
    seg.setMaxIterations(200);
    seg.setInputCloud(cloud);
    pcl::PointIndices::Ptr inliers(new pcl::PointIndices);
    pcl::ModelCoefficients coeff;
    {
      const QuietPcl quiet;
      seg.segment(*inliers, coeff);
    }
    // The table is the lowest large horizontal plane: a flat tissue top is also a plane,
    // so require that it holds many points and lies at the bottom of the crop box.
    bool is_table = false;
    if (!inliers->indices.empty() && coeff.values.size() == 4) {
      const double frac = static_cast<double>(inliers->indices.size()) / cloud->size();
      double zmean = 0;
      for (int idx : inliers->indices) zmean += (*cloud)[idx].z;
      zmean /= inliers->indices.size();
      double zmin = 1e9;
      for (const auto& p : *cloud) zmin = std::min(zmin, static_cast<double>(p.z));
      is_table = frac >= o.table_min_fraction && zmean - zmin < 2 * o.table_distance_m;
    }
    if (is_table) {
      pcl::ExtractIndices<pcl::PointXYZ> ex;
      ex.setInputCloud(cloud);
      ex.setIndices(inliers);
      ex.setNegative(true);
      pcl::PointCloud<pcl::PointXYZ>::Ptr rest(new pcl::PointCloud<pcl::PointXYZ>);
      ex.filter(*rest);
      r.table_points_removed = static_cast<int>(cloud->size() - rest->size());
      cloud = rest;
    }
    require_points(static_cast<long>(cloud->size()), o.min_valid_points, "removing the table plane");
  }

  if (o.remove_outliers) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(cloud);
    sor.setMeanK(o.outlier_neighbours);
    sor.setStddevMulThresh(o.outlier_stddev);
    pcl::PointCloud<pcl::PointXYZ>::Ptr rest(new pcl::PointCloud<pcl::PointXYZ>);
    sor.filter(*rest);
    r.outliers_removed = static_cast<int>(cloud->size() - rest->size());
    cloud = rest;
    require_points(static_cast<long>(cloud->size()), o.min_valid_points, "outlier removal");
  }

  Eigen::Matrix3Xf out(3, cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i)
    out.col(static_cast<Eigen::Index>(i)) = (*cloud)[i].getVector3fMap();
  r.kept_points = static_cast<int>(out.cols());
  r.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = r;
  return out;
}

}  // namespace tissueguard::cloud

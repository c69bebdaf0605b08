#include "tissueguard/cloud/preprocess.h"

#include <doctest/doctest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "test_data.h"
#include "tissueguard/cloud/cloud_file.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;
using tissueguard::test::test_data;

namespace {
// A 10 x 6 cm slab top at z = 2 cm on a 30 x 30 cm table at z = 0, points every 2.5 mm.
CameraFrame slab_on_table() {
  std::vector<Eigen::Vector3f> pts;
  for (float x = -0.15f; x <= 0.15f; x += 0.0025f)
    for (float y = -0.15f; y <= 0.15f; y += 0.0025f) {
      const bool on_slab = std::abs(x) < 0.05f && std::abs(y) < 0.03f;
      pts.emplace_back(x, y, on_slab ? 0.02f : 0.0f);
    }
  CameraFrame f;
  f.points_m.resize(3, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i)
    f.points_m.col(static_cast<Eigen::Index>(i)) = pts[i];
  f.stamp_s = 1.0;
  return f;
}
}  // namespace

TEST_CASE("the table plane is removed and the tissue top is kept") {
  cloud::PreprocessOptions o;
  o.crop_min_m = {-0.2, -0.2, -0.01};
  o.crop_max_m = {0.2, 0.2, 0.2};
  cloud::PreprocessReport r;
  auto pts = cloud::filter_frame(slab_on_table(), o, &r);
  CHECK(r.table_points_removed > 10000);
  CHECK(pts.cols() > 500);
  CHECK(pts.row(2).minCoeff() > 0.015f);  // only the slab at z = 2 cm remains
}

TEST_CASE("RANSAC's complaints about degenerate samples stay out of the terminal") {
  // Every sample of points on one line is degenerate: PCL reports each one on stderr.
  CameraFrame f;
  f.points_m.resize(3, 600);
  for (Eigen::Index i = 0; i < f.points_m.cols(); ++i)
    f.points_m.col(i) = Eigen::Vector3f(-0.1f + 0.0003f * static_cast<float>(i), 0.01f, 0.02f);
  cloud::PreprocessOptions o;
  o.remove_outliers = false;

  std::FILE* sink = std::tmpfile();
  REQUIRE(sink != nullptr);
  std::fflush(stderr);
  const int saved_stderr = ::dup(2);
  REQUIRE(saved_stderr >= 0);
  REQUIRE(::dup2(::fileno(sink), 2) >= 0);
  cloud::PreprocessReport r;
  const auto pts = cloud::filter_frame(f, o, &r);
  std::fflush(stderr);
  ::dup2(saved_stderr, 2);
  ::close(saved_stderr);
  std::rewind(sink);
  std::string printed;
  for (int c = std::fgetc(sink); c != EOF; c = std::fgetc(sink)) printed += static_cast<char>(c);
  std::fclose(sink);

  CHECK(printed.find("[pcl::") == std::string::npos);
  CHECK(r.table_points_removed == 0);  // a line is no table
  CHECK(pts.cols() == 600);
}

TEST_CASE("points are moved into the base frame by the extrinsics before cropping") {
  CameraFrame f = slab_on_table();
  // Camera 0.4 m above the base looking down (x kept, z flipped): base = T * camera.
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(0, 0, 0.4);
  for (Eigen::Index i = 0; i < f.points_m.cols(); ++i)
    f.points_m.col(i) = (t.inverse().cast<float>() * Eigen::Vector3f(f.points_m.col(i)));
  f.base_from_camera = t;
  cloud::PreprocessOptions o;
  auto pts = cloud::filter_frame(f, o);
  CHECK(pts.row(2).minCoeff() > 0.015f);
  CHECK(pts.row(2).maxCoeff() < 0.025f);
}

TEST_CASE("an organised real capture with NaN holes keeps exactly its valid points") {
  // table_scene_mug_stereo_textured.pcd: 307200 points, 209280 valid (README), camera frame
  // with z forward from 0.69 to 2.59 m. A crop that holds everything keeps all valid ones.
  auto f = cloud::load_cloud_file(test_data("table_scene_mug_stereo_textured.pcd"));
  CHECK(f.points_m.cols() == 307200);
  CHECK(f.width == 640);
  CHECK(f.height == 480);
  cloud::PreprocessOptions o;
  o.crop_min_m = {-5, -5, -5};
  o.crop_max_m = {5, 5, 5};
  o.remove_table_plane = false;
  o.remove_outliers = false;
  cloud::PreprocessReport r;
  auto pts = cloud::filter_frame(f, o, &r);
  CHECK(r.finite_points == 209280);
  CHECK(pts.cols() == 209280);
  CHECK(pts.allFinite());
}

TEST_CASE("too few valid points is a cloud error that names the stage") {
  CameraFrame f;
  f.points_m = Eigen::Matrix3Xf::Constant(3, 1000, NAN);
  f.points_m.leftCols(10).setZero();
  cloud::PreprocessOptions o;
  CHECK_THROWS_WITH_AS(cloud::filter_frame(f, o), doctest::Contains("after dropping NaN/inf"),
                       CloudError);
  CameraFrame far = slab_on_table();
  far.points_m.array() += 3.0f;  // absurd coordinates: all outside the workspace
  CHECK_THROWS_WITH_AS(cloud::filter_frame(far, o), doctest::Contains("cropping"), CloudError);
  CameraFrame empty;
  CHECK_THROWS_AS(cloud::filter_frame(empty, o), CloudError);
}

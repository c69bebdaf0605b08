#include "tissueguard/cloud/goal_file.h"

#include <doctest/doctest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "test_data.h"
#include "tissueguard/cloud/cloud_file.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;

namespace {

cloud::GoalFile sample_goal() {
  cloud::GoalFile g;
  g.points_m.resize(3, 400);
  for (int i = 0; i < 400; ++i)
    g.points_m.col(i) = Eigen::Vector3f(0.001f * static_cast<float>(i % 20),
                                        0.001f * static_cast<float>(i / 20), -0.13f);
  g.grasps_m = {Eigen::Vector3d(0.01, -0.02, -0.125)};
  Pose start;
  start.position_m = Eigen::Vector3d(0.0, 0.0, -0.12);
  start.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  g.start_pose = start;
  g.frame = "PSM1_base";
  g.captured_at = "2026-12-15T09:30:00Z";
  g.camera = "/camera/depth/color/points";
  g.camera_stamp_s = 12.25;
  g.preprocessed = true;
  return g;
}

std::string fresh(const std::string& name) {
  const std::string p = "/tmp/tg_goal_file_test_" + name;
  std::filesystem::remove(p);
  return p;
}

}  // namespace

TEST_CASE("a captured goal reads back with its points, grasp, start pose and provenance") {
  const std::string p = fresh("roundtrip.pcd");
  const cloud::GoalFile g = sample_goal();
  cloud::save_goal_file(p, g);
  const cloud::GoalFile r = cloud::load_goal_file(p);
  CHECK(r.has_metadata);
  CHECK(r.preprocessed);
  REQUIRE(r.points_m.cols() == 400);
  CHECK((r.points_m - g.points_m).cwiseAbs().maxCoeff() == 0.0f);
  REQUIRE(r.grasps_m.size() == 1);
  CHECK((r.grasps_m[0] - g.grasps_m[0]).norm() < 1e-9);
  REQUIRE(r.start_pose.has_value());
  CHECK((r.start_pose->position_m - g.start_pose->position_m).norm() < 1e-9);
  CHECK(r.start_pose->orientation.angularDistance(g.start_pose->orientation) < 1e-6);
  CHECK(r.frame == "PSM1_base");
  CHECK(r.captured_at == "2026-12-15T09:30:00Z");
  CHECK(r.camera == "/camera/depth/color/points");
  CHECK(r.camera_stamp_s == doctest::Approx(12.25));
  // Any PCD reader (here PCL through our loader) still reads it as a plain cloud.
  CHECK(cloud::load_cloud_file(p).points_m.cols() == 400);
}

TEST_CASE("a captured goal never replaces an existing file and leaves no temporary behind") {
  const std::string p = fresh("exists.pcd");
  cloud::save_goal_file(p, sample_goal());
  const auto size = std::filesystem::file_size(p);
  cloud::GoalFile other = sample_goal();
  other.points_m.conservativeResize(3, 10);
  CHECK_THROWS_AS(cloud::save_goal_file(p, other), FormatError);
  CHECK(std::filesystem::file_size(p) == size);
  for (const auto& e : std::filesystem::directory_iterator("/tmp"))
    CHECK(e.path().filename().string().find("tg_goal_file_test_exists.pcd.tmp") ==
          std::string::npos);
  CHECK_THROWS_AS(cloud::save_goal_file(fresh("no_points.pcd"), cloud::GoalFile{}), FormatError);
  CHECK_THROWS_AS(cloud::save_goal_file(fresh("wrong.ply"), sample_goal()), FormatError);
}

TEST_CASE("a plain PCD is a goal without metadata, and a malformed metadata line names its line") {
  const std::string plain = fresh("plain.pcd");
  cloud::save_cloud_file(plain, sample_goal().points_m);
  const cloud::GoalFile r = cloud::load_goal_file(plain);
  CHECK_FALSE(r.has_metadata);
  CHECK_FALSE(r.preprocessed);
  CHECK(r.grasps_m.empty());
  CHECK(r.points_m.cols() == 400);

  const std::string p = fresh("bad.pcd");
  cloud::save_goal_file(p, sample_goal());
  std::ifstream in(p, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string good = "# grasp_m: 0.01 -0.02 -0.125";
  REQUIRE(text.find(good) != std::string::npos);
  text.replace(text.find(good), good.size(), "# grasp_m: 0.01 nan -0.125");
  const std::string broken = fresh("broken.pcd");
  std::ofstream(broken, std::ios::binary) << text;
  try {
    (void)cloud::load_goal_file(broken);
    FAIL("a non-finite grasp loaded");
  } catch (const FormatError& e) {
    const std::string what = e.what();
    CHECK(what.find(broken + ":4: grasp_m") != std::string::npos);
  }
}

TEST_CASE("a link planted at a captured goal's temporary name is never written through") {
  const std::string p = fresh("planted.pcd");
  const std::string victim = fresh("victim.txt");
  std::ofstream(victim) << "keep me\n";
  const std::string tmp = p + ".tmp" + std::to_string(::getpid());
  std::filesystem::remove(tmp);
  std::filesystem::create_symlink(victim, tmp);
  CHECK_THROWS_AS(cloud::save_goal_file(p, sample_goal()), FormatError);
  std::ifstream in(victim);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  CHECK(text == "keep me\n");
  CHECK_FALSE(std::filesystem::exists(p));
  std::filesystem::remove(tmp);
}

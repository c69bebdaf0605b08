// The network's input path (tissueguard/core/sampling.h): farthest-point sampling and the
// manipulation channel, and that the dataset generator makes a sample's clouds from a frame
// exactly as the servo loop makes its input from the same frame.
#include "tissueguard/core/sampling.h"

#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/sample_generator.h"
#include "tissueguard/loop/session.h"
#include "tissueguard/loop/step_pipeline.h"

using namespace tissueguard;

namespace {

Eigen::Matrix3Xf line_of(int n) {
  Eigen::Matrix3Xf line = Eigen::Matrix3Xf::Zero(3, n);
  for (int i = 0; i < n; ++i) line(0, i) = static_cast<float>(i);
  return line;
}

// A depth camera's view of a bumpy, sloped 8 x 6 cm tissue, 30 cm above it and tilted, in the
// camera frame: sensor noise, dropped pixels (NaN) and a few flying pixels for the filter to
// remove.
CameraFrame tissue_frame(double bump_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.0004f);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  CameraFrame f;
  f.base_from_camera = Eigen::Isometry3d::Identity();
  f.base_from_camera.linear() =
      Eigen::AngleAxisd(M_PI - 0.3, Eigen::Vector3d::UnitX()).toRotationMatrix();
  f.base_from_camera.translation() = Eigen::Vector3d(0.0, -0.09, 0.29);
  const Eigen::Isometry3f camera_from_base = f.base_from_camera.inverse().cast<float>();
  const int nx = 80, ny = 60;
  f.points_m.resize(3, nx * ny);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const float x = -0.04f + 0.001f * i, y = -0.03f + 0.001f * j;
      // Sloped by 20 degrees along x, so that no horizontal plane holds enough of it to be
      // taken for the table.
      const float z = 0.015f + 0.364f * x +
                      static_cast<float>(bump_m) * std::exp(-(x * x + y * y) / 4e-4f) + noise(rng);
      Eigen::Vector3f p = camera_from_base * Eigen::Vector3f(x, y, z);
      const float u = unit(rng);
      if (u < 0.05f) p.setConstant(std::numeric_limits<float>::quiet_NaN());
      if (u > 0.995f) p *= 0.6f;  // a flying pixel between the tissue and the camera
      f.points_m.col(i * ny + j) = p;
    }
  f.stamp_s = 1.0;
  f.sequence = seed;
  return f;
}

// Remembers the input of its first prediction.
class CapturingPolicy : public Policy {
 public:
  NetworkInput seen;
  int calls{0};
  int points() const override { return 256; }
  int current_channels() const override { return 4; }
  int members() const override { return 2; }
  PolicyOutput predict(const NetworkInput& in) override {
    if (calls++ == 0) seen = in;
    PolicyOutput out;
    out.members.push_back({Eigen::Vector3d(2, 0, 0), Eigen::Matrix3d::Identity()});
    out.members.push_back({Eigen::Vector3d(3, 0, 0), Eigen::Matrix3d::Identity()});
    return out;
  }
  std::string describe() const override { return "capturing"; }
};

bool same_bits(const Eigen::MatrixXf& a, const Eigen::MatrixXf& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<std::size_t>(a.size())) == 0;
}

}  // namespace

TEST_CASE("farthest-point sampling returns spread-out distinct points") {
  // 11 points on a line 0..10: sampling 3 from index 0 gives 0, then 10, then 5.
  const Eigen::Matrix3Xf line = line_of(11);
  const auto s = farthest_points(line, 3);
  CHECK(s(0, 0) == 0.0f);
  CHECK(s(0, 1) == 10.0f);
  CHECK(s(0, 2) == 5.0f);
  CHECK(farthest_point_sample(line.data(), 11, 3) == std::vector<int>{0, 10, 5});
}

TEST_CASE("farthest-point sampling breaks ties towards the lower index") {
  // From the middle of 0..10 both ends are 5 away: the first end (index 0) comes first.
  const Eigen::Matrix3Xf line = line_of(11);
  CHECK(farthest_point_sample(line.data(), 11, 3, 5) == std::vector<int>{5, 0, 10});
}

// The greedy as a scalar loop, as it was before the vector one: the judge.
std::vector<int> scalar_farthest(const std::vector<float>& xyz, int count) {
  const int n = static_cast<int>(xyz.size() / 3);
  std::vector<int> out;
  std::vector<float> dist(static_cast<std::size_t>(n), std::numeric_limits<float>::infinity());
  int current = 0;
  for (int i = 0; i < count; ++i) {
    out.push_back(current);
    const float* c = &xyz[static_cast<std::size_t>(3 * current)];
    int best = 0;
    float best_d = -1.0f;
    for (int j = 0; j < n; ++j) {
      const float* p = &xyz[static_cast<std::size_t>(3 * j)];
      const float dx = p[0] - c[0], dy = p[1] - c[1], dz = p[2] - c[2];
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

TEST_CASE("the vector farthest-point sampling picks exactly the scalar loop's points") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.06f, 0.06f);
  // (points, count, on a 1 cm grid): the networks' sizes, a camera cloud, sizes that are no
  // multiple of 16, and grids where many distances are equal (ties across vector lanes).
  struct Size {
    int n, count;
    bool grid;
  };
  for (const Size sz : {Size{1024, 512, false}, Size{512, 128, false}, Size{5000, 1024, false},
                        Size{1000, 333, true}, Size{257, 64, true}, Size{17, 9, true}}) {
    CAPTURE(sz.n);
    CAPTURE(sz.grid);
    std::vector<float> xyz(static_cast<std::size_t>(3 * sz.n));
    for (float& v : xyz) v = sz.grid ? std::round(u(rng) * 100.0f) / 100.0f : u(rng);
    CHECK(farthest_point_sample(xyz.data(), sz.n, sz.count) == scalar_farthest(xyz, sz.count));
  }
}

TEST_CASE("a cloud no larger than the count is taken in order and then repeated") {
  const Eigen::Matrix3Xf line = line_of(4);
  CHECK(farthest_point_sample(line.data(), 4, 6, 2) == std::vector<int>{0, 1, 2, 3, 0, 1});
  CHECK(farthest_points(line, 4).row(0) == line.row(0));
}

TEST_CASE("farthest-point sampling refuses an empty cloud, a non-positive count and a bad start") {
  const Eigen::Matrix3Xf line = line_of(11);
  CHECK_THROWS_AS(farthest_point_sample(line.data(), 0, 3), CloudError);
  CHECK_THROWS_AS(farthest_point_sample(line.data(), 11, 0), CloudError);
  CHECK_THROWS_AS(farthest_points(line, 3, 11), CloudError);
  CHECK_THROWS_AS(farthest_points(line, 3, -1), CloudError);
}

TEST_CASE("draws start spread evenly over the cloud's point order") {
  CHECK(draw_start(11, 0, 4) == 0);
  CHECK(draw_start(100, 1, 4) == 25);
  CHECK(draw_start(100, 3, 4) == 75);
}

TEST_CASE("the manipulation channel flags the k nearest points to the grasp") {
  Eigen::Matrix3Xf line = Eigen::Matrix3Xf::Zero(3, 100);
  for (int i = 0; i < 100; ++i) line(0, i) = static_cast<float>(i) * 0.001f;
  const auto ch = manipulation_channel(line, Eigen::Vector3d(0.0204, 0, 0), 5);
  CHECK(ch.sum() == doctest::Approx(5.0));
  for (int i = 18; i <= 22; ++i) CHECK(ch[i] == 1.0f);  // 18..22 are nearest to 20.4 mm
  CHECK(ch[17] == 0.0f);
  const auto in =
      make_network_input(line, line, {Eigen::Vector3d::Zero(), Eigen::Vector3d(0.099, 0, 0)}, 50);
  CHECK(in.current.rows() == 5);  // bimanual: xyz + 2 channels
  CHECK(in.current.row(3).sum() == doctest::Approx(50.0));
  CHECK_THROWS_AS(make_network_input(line, line, {}, 5), CloudError);
}

TEST_CASE("a datagen sample of a frame is, bit for bit, the input the loop builds from it") {
  loop::ServoSettings servo;  // the shipped defaults: table removal, outlier removal, k = 50
  const cloud::PreprocessOptions pre = loop::preprocess_options(servo.cloud);
  const CameraFrame current = tissue_frame(0.004, 1), goal = tissue_frame(0.012, 2);
  const Eigen::Vector3d grasp(0.012, -0.004, 0.014);

  // The loop: the goal view filtered once (as the session does), then one step on `current`.
  CapturingPolicy policy;
  loop::StepPipeline pipeline(policy, servo, cloud::filter_frame(goal, pre));
  SlopeTracker slopes;
  Pose measured;
  measured.position_m = grasp;
  const loop::StepOutcome o = pipeline.run(current, {grasp}, measured, slopes);
  INFO(o.reason);
  REQUIRE(o.decided);
  REQUIRE(policy.calls == 1);
  // The frame exercises the filter: the loop drops pixels before it samples.
  CHECK(o.preprocess.outliers_removed > 0);
  CHECK(o.preprocess.finite_points < o.preprocess.input_points);

  // The dataset generator, with the same settings, from the same two frames.
  hw::sim::GeneratorOptions g;
  g.points = policy.points();
  g.input = pre;
  const Eigen::Matrix3Xf c = hw::sim::sample_frame(current, g.input, g.points);
  const Eigen::Matrix3Xf gc = hw::sim::sample_frame(goal, g.input, g.points);
  const NetworkInput sample = hw::sim::sample_input(c, gc, {grasp}, g);

  CHECK(sample.current.row(3).sum() == doctest::Approx(servo.cloud.manipulation_neighbours));
  CHECK(same_bits(sample.current, policy.seen.current));
  CHECK(same_bits(sample.goal, policy.seen.goal));
}

TEST_CASE("datagen refuses a frame the loop would refuse") {
  CameraFrame few = tissue_frame(0.004, 3);
  few.points_m.rightCols(few.points_m.cols() - 200).setConstant(NAN);
  const cloud::PreprocessOptions pre = loop::preprocess_options(loop::ServoSettings{}.cloud);
  CHECK_THROWS_AS(cloud::filter_frame(few, pre), CloudError);
  CHECK(hw::sim::sample_frame(few, pre, 64).cols() == 0);
}

// The PointCloud2 camera of the dVRK backend against the fake dVRK's RealSense-like cloud.
#include <doctest/doctest.h>
#include <std_msgs/Empty.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <utility>
#include <thread>

#include "point_cloud2_camera.h"
#include "test_support.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;
using namespace tissueguard::hw;
using tg_test::drive;
using tg_test::graph;
using tg_test::run_capture;
using tg_test::wait_until;

TEST_CASE("PointCloud2 frames become CameraFrames with the configured extrinsics") {
  graph().start_fake({"--start-enabled"});
  auto settings = tg_test::fake_settings();
  settings.base_from_camera = {0.01, -0.02, 0.4, 1, 0, 0, 0};  // 180 deg about x: looking down
  auto backend = ros1::make_ros1_backend(settings);
  ros1::DvrkCamera& cam = backend->camera();
  cam.configure();
  cam.activate();
  const auto f = cam.latest();
  REQUIRE(f.has_value());
  // The fake sends 64 x 48 organised points, 3 mm apart, x = (col - 32) * 3 mm,
  // y = (row - 24) * 3 mm, z = 0.40 m on the table and 0.38 m on the 8 x 6 cm slab.
  CHECK(f->points_m.cols() == 64 * 48);
  CHECK(f->width == 64);
  CHECK(f->height == 48);
  CHECK(std::isnan(f->points_m(2, 0)));  // its one hole
  const int k = 24 * 64 + 33;            // row 24, column 33: on the slab
  CHECK(f->points_m(0, k) == doctest::Approx(0.003));
  CHECK(f->points_m(1, k) == doctest::Approx(0.0));
  CHECK(f->points_m(2, k) == doctest::Approx(0.38));
  CHECK(f->points_m(2, 5 * 64 + 1) == doctest::Approx(0.40));  // far corner: table
  CHECK(f->frame_id == "camera_depth_optical_frame");
  CHECK(f->sequence >= 1);
  CHECK(cam.frame_age_s(backend->now_s()) < 0.5);
  CHECK_FALSE(cam.stale(backend->now_s()));
  // base_from_camera maps the slab point (0.003, 0, 0.38) to (0.013, -0.02, 0.02):
  // x' = 0.01 + x, y' = -0.02 - y, z' = 0.4 - z.
  const Eigen::Vector3d p = f->base_from_camera * f->points_m.col(k).cast<double>();
  CHECK(p.x() == doctest::Approx(0.013));
  CHECK(p.y() == doctest::Approx(-0.02));
  CHECK(p.z() == doctest::Approx(0.02));
  // Frames keep coming at 15 Hz: the sequence grows by about 15 per second.
  const long seq0 = f->sequence;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const long grown = cam.latest()->sequence - seq0;
  CHECK(grown >= 4);
  CHECK(grown <= 10);
}

TEST_CASE("a stale camera holds the arm: no servo_cp is sent and hold is") {
  graph().start_fake({"--start-enabled"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  std::atomic<int> holds{0};
  ros::NodeHandle nh;
  ros::Subscriber tap = nh.subscribe<std_msgs::Empty>(
      "/PSM1/hold", 10, [&](const std_msgs::Empty::ConstPtr&) { ++holds; });
  REQUIRE(wait_until([&] { return tap.getNumPublishers() > 0; }, 5));
  arm.read();
  Pose goal = arm.state().measured;
  goal.position_m.x() += 0.001;
  ArmCommand c;
  c.kind = CommandKind::kServo;
  c.goal = goal;

  tg_test::Hook pause("camera_pause");
  pause.set(true);
  // max_frame_age_s is 0.5 s: after 0.7 s without frames the camera is stale.
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  CHECK(backend->camera().stale(backend->now_s()));
  const int holds_before = holds.load();
  drive(arm, 0.2, [&] { arm.command(c); });
  CHECK(arm.commands_sent() == 0);
  CHECK(arm.state().error.find("camera frame") != std::string::npos);
  CHECK(arm.state().error.find("ros.max_frame_age_s") != std::string::npos);
  REQUIRE(wait_until([&] { return holds.load() > holds_before; }, 2));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  // One hold for the whole refused stretch (~20 ticks), not one per tick.
  CHECK(holds.load() - holds_before == 1);

  pause.set(false);
  REQUIRE(wait_until([&] { return !backend->camera().stale(backend->now_s()); }, 3));
  drive(arm, 0.2, [&] { arm.command(c); });
  CHECK(arm.commands_sent() > 0);
  CHECK(arm.state().error.empty());
}

TEST_CASE("clouds with a zero header stamp are dropped and the camera goes stale") {
  graph().start_fake({"--start-enabled"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  ros1::DvrkCamera& cam = backend->camera();
  cam.activate();
  tg_test::Hook zero("camera_zero_stamp");
  zero.set(true);
  const long frames0 = cam.frames_received();
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  // At 15 Hz about 10 zero-stamped clouds arrive in 0.7 s; none becomes a frame.
  CHECK(cam.zero_stamps_ignored() >= 5);
  CHECK(cam.frames_received() - frames0 <= 1);  // one may have been in flight
  CHECK(cam.stale(backend->now_s()));
  zero.set(false);
  CHECK(wait_until([&] { return !cam.stale(backend->now_s()); }, 3));
}

TEST_CASE("the realsense-ros topic name is configuration and rostopic sees the cloud") {
  graph().start_fake({"--start-enabled", "--camera-topic", "/camera/camera/depth/color/points"});
  auto settings = tg_test::fake_settings();
  settings.camera_topic = "/camera/camera/depth/color/points";
  auto backend = ros1::make_ros1_backend(settings);
  backend->camera().activate();
  CHECK(backend->camera().frames_received() > 0);
  const std::string w =
      run_capture("/usr/bin/rostopic echo -n 1 /camera/camera/depth/color/points/width", 20);
  CHECK(w.find("64") != std::string::npos);

  settings.camera_topic = "/camera/depth/color/points";  // nobody publishes there now
  settings.connect_timeout_s = 0.5;
  auto other = ros1::make_ros1_backend(settings);
  CHECK_THROWS_AS(other->camera().activate(), HardwareError);
}

TEST_CASE("full-resolution RealSense clouds (640 x 480 at 30 Hz) keep arriving whole") {
  graph().start_fake({"--start-enabled", "--camera-size", "640x480", "--camera-rate", "30"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  ros1::DvrkCamera& cam = backend->camera();
  cam.activate();
  const long n0 = cam.frames_received();
  const auto t0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double rate = static_cast<double>(cam.frames_received() - n0) / dt;
  const auto f = cam.latest();
  REQUIRE(f.has_value());
  CHECK(f->points_m.cols() == 640 * 480);
  MESSAGE("640x480 PointCloud2 (6.1 MB each) received at " << rate << " Hz, age "
                                                           << cam.frame_age_s(backend->now_s()) * 1000.0
                                                           << " ms");
  // 30 Hz offered. The rate seen depends on the machine's load (the fake builds and
  // serialises 6.1 MB per frame on the same cores); the backend's own cost per frame is
  // about 1 ms (xyz extraction 0.4 ms, frame copy 0.7 ms, measured separately), so this
  // only checks that full-size clouds keep arriving whole.
  CHECK(rate > 1.0);
}

namespace {

// A 2 x 1 cloud with x, y, z of `type` at offsets 0, size, 2*size and some padding.
sensor_msgs::PointCloud2 tiny_cloud(std::uint8_t type, std::uint32_t size) {
  sensor_msgs::PointCloud2 c;
  c.width = 2;
  c.height = 1;
  const char* names[] = {"z", "x", "y"};  // field order need not be x, y, z
  const std::uint32_t offsets[] = {2 * size, 0, size};
  for (int i = 0; i < 3; ++i) {
    sensor_msgs::PointField f;
    f.name = names[i];
    f.offset = offsets[i];
    f.datatype = type;
    f.count = 1;
    c.fields.push_back(f);
  }
  c.point_step = 3 * size + 4;
  c.row_step = c.point_step * 2;
  c.data.assign(c.row_step, 0);
  for (int p = 0; p < 2; ++p) {
    for (int k = 0; k < 3; ++k) {
      const double v = 0.1 * (p + 1) + 0.01 * k;  // point p: (0.1(p+1), +0.01, +0.02)
      std::uint8_t* dst = &c.data[static_cast<std::size_t>(p) * c.point_step + k * size];
      if (size == 4) {
        const float f = static_cast<float>(v);
        std::memcpy(dst, &f, 4);
      } else {
        std::memcpy(dst, &v, 8);
      }
    }
  }
  return c;
}

}  // namespace

TEST_CASE("xyz extraction reads FLOAT32 and FLOAT64 fields by name and refuses bad clouds") {
  using tissueguard::hw::ros1::xyz_from_cloud;
  for (auto [type, size] : {std::pair<std::uint8_t, std::uint32_t>{sensor_msgs::PointField::FLOAT32, 4},
                            {sensor_msgs::PointField::FLOAT64, 8}}) {
    const Eigen::Matrix3Xf m = xyz_from_cloud(tiny_cloud(type, size));
    REQUIRE(m.cols() == 2);
    CHECK(m(0, 1) == doctest::Approx(0.2));
    CHECK(m(1, 1) == doctest::Approx(0.21));
    CHECK(m(2, 1) == doctest::Approx(0.22));
  }
  auto no_z = tiny_cloud(sensor_msgs::PointField::FLOAT32, 4);
  no_z.fields.erase(no_z.fields.begin());
  CHECK_THROWS_AS(xyz_from_cloud(no_z), CloudError);
  auto ints = tiny_cloud(sensor_msgs::PointField::INT32, 4);
  CHECK_THROWS_AS(xyz_from_cloud(ints), CloudError);
  auto short_data = tiny_cloud(sensor_msgs::PointField::FLOAT32, 4);
  short_data.data.resize(short_data.data.size() - 1);
  CHECK_THROWS_AS(xyz_from_cloud(short_data), CloudError);
  auto big = tiny_cloud(sensor_msgs::PointField::FLOAT32, 4);
  big.is_bigendian = true;
  CHECK_THROWS_AS(xyz_from_cloud(big), CloudError);
}

TEST_CASE("the camera believes one node: another node's clouds never become a frame") {
  graph().start_fake({"--start-enabled"});
  auto settings = tg_test::fake_settings();
  auto backend = ros1::make_ros1_backend(settings);
  ros1::DvrkCamera& cam = backend->camera();
  cam.activate();  // the fake's clouds come first: its node is believed
  auto* pc2 = dynamic_cast<ros1::PointCloud2Camera*>(&cam);
  REQUIRE(pc2 != nullptr);
  // Another node publishes a one-point cloud on the same topic, 20 times a second.
  std::atomic<bool> done{false};
  std::thread forge([&] {
    run_capture("/usr/bin/rostopic pub -r 20 " + settings.camera_topic +
                    " sensor_msgs/PointCloud2 '{header: {stamp: now, frame_id: forged}, "
                    "height: 1, width: 1, fields: [{name: x, offset: 0, datatype: 7, count: 1}, "
                    "{name: y, offset: 4, datatype: 7, count: 1}, {name: z, offset: 8, "
                    "datatype: 7, count: 1}], point_step: 12, row_step: 12, "
                    "data: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 128, 63], is_dense: true}'",
                4);
    done = true;
  });
  bool forged_frame = false;
  while (!done) {
    const auto f = cam.latest();
    forged_frame = forged_frame || (f && f->frame_id == "forged");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  forge.join();
  CHECK_FALSE(forged_frame);
  CHECK(pc2->foreign_clouds_refused() > 0);
  CHECK(cam.latest()->width == 64);  // the believed node's frames still arrive
}

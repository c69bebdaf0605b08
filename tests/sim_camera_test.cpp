// The simulated depth camera: what it sees, how it agrees with itself, noise, faults.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>

#include "tissueguard/config/scenario.h"
#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/depth_renderer.h"
#include "tissueguard/hw/sim/sim_backend.h"
#include "tissueguard/hw/sim/tet_mesh.h"

using namespace tissueguard::hw::sim;

namespace {
TetMesh box() {
  SlabShape s;
  s.length_m = 0.15;
  s.width_m = 0.10;
  s.thickness_m = 0.025;
  return make_tet_mesh(s);
}
CameraModel oblique() {
  // The default scenario's camera: in front (-y), to the right (+x) and above.
  return CameraModel::look_at({0.17, -0.20, 0.20}, {0, 0, 0.01}, 256, 192, 58, 0.07, 0.6);
}
std::vector<Eigen::Vector3f> points(const CameraModel& cam, const TetMesh& m, RenderMethod how) {
  auto d = render_depth(how, cam, m.nodes, m.surface);
  return frame_points_base(depth_to_frame(cam, d, SensorNoise{0, 0, 1}, 1.0, 1));
}
}  // namespace

TEST_CASE("the camera sees only the visible surface of the tissue and no table") {
  const TetMesh m = box();
  const auto pts = points(oblique(), m, RenderMethod::kRaycast);
  REQUIRE(pts.size() > 2000);
  int top = 0;
  for (const auto& p : pts) {
    // Inside the tissue's bounding box (1 mm slack): nothing of the table around it.
    CHECK(std::abs(p.x()) <= 0.075 + 1e-3);
    CHECK(std::abs(p.y()) <= 0.05 + 1e-3);
    CHECK(p.z() >= -1e-3);
    CHECK(p.z() <= 0.025 + 1e-3);
    // The camera is at x > 0, y < 0: the faces x = -L/2 and y = +W/2 look away from it, so
    // no point lies on them below the top face's edge.
    const bool below_top = p.z() < 0.025 - 2e-3;
    CHECK_FALSE((below_top && p.x() < -0.075 + 1e-4));
    CHECK_FALSE((below_top && p.y() > 0.05 - 1e-4));
    // Nor on the bottom face (the table side).
    CHECK_FALSE((p.z() < 1e-4 && std::abs(p.x()) < 0.07 && std::abs(p.y()) < 0.045));
    if (p.z() > 0.025 - 1e-4) ++top;
  }
  // Most of what it sees is the top face; the two faces towards it make up the rest.
  CHECK(top > static_cast<int>(pts.size()) / 2);
}

TEST_CASE("straight down over the top face the depth is the camera height minus the thickness") {
  const TetMesh m = box();
  const auto cam = CameraModel::look_at({0, 0, 0.325}, {0, 0, 0}, 64, 48, 40, 0.07, 0.6);
  const auto d = render_depth(RenderMethod::kRaycast, cam, m.nodes, m.surface);
  // Camera at 0.325 m, top face at 0.025 m: every pixel on the top face reads 0.300 m.
  const float centre = d[static_cast<std::size_t>(24 * 64 + 32)];
  CHECK(centre == doctest::Approx(0.300).epsilon(1e-6));
  // The corners of a 40 deg view at 0.3 m span +-0.109 x +-0.082 m: beyond the 0.075 half-length,
  // so the left/right image edges see nothing (no table).
  CHECK(std::isnan(d[static_cast<std::size_t>(24 * 64 + 0)]));
  CHECK(std::isnan(d[static_cast<std::size_t>(24 * 64 + 63)]));
}

TEST_CASE("ray casting and the OSMesa depth buffer give the same depth image") {
  if (!osmesa_available()) return;
  const TetMesh m = box();
  const auto cam = oblique();
  const auto a = render_depth(RenderMethod::kRaycast, cam, m.nodes, m.surface);
  const auto b = render_depth(RenderMethod::kOsmesa, cam, m.nodes, m.surface);
  int both = 0, either = 0, close = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool va = std::isfinite(a[i]), vb = std::isfinite(b[i]);
    if (va || vb) ++either;
    if (va && vb) {
      ++both;
      if (std::abs(a[i] - b[i]) < 1e-3) ++close;  // 24-bit depth over 0.035..0.9 m: < 0.1 mm
    }
  }
  REQUIRE(either > 2000);
  // Only silhouette pixels may differ (rasterisation rules vs exact ray hits).
  CHECK(both > 0.97 * either);
  CHECK(close > 0.99 * both);
}

TEST_CASE("depth noise and drop-outs follow the sensor model") {
  const TetMesh m = box();
  // Straight down from 0.325 m: flat top at depth 0.300 m, where sigma = noise_m * (0.3/0.3)^2.
  const auto cam = CameraModel::look_at({0, 0, 0.325}, {0, 0, 0}, 64, 48, 20, 0.07, 0.6);
  const auto d = render_depth(RenderMethod::kRaycast, cam, m.nodes, m.surface);
  const auto f = depth_to_frame(cam, d, SensorNoise{0.001, 0.2, 42}, 1.0, 1);
  int valid = 0, total = 0;
  double s = 0, s2 = 0;
  for (Eigen::Index i = 0; i < f.points_m.cols(); ++i) {
    if (!std::isfinite(d[static_cast<std::size_t>(i)])) continue;
    ++total;
    if (!f.points_m.col(i).allFinite()) continue;
    ++valid;
    const double e = f.points_m(2, i) - 0.300;
    s += e;
    s2 += e * e;
  }
  REQUIRE(total > 1000);
  const double mean = s / valid, sd = std::sqrt(s2 / valid - mean * mean);
  CHECK(sd == doctest::Approx(0.001).epsilon(0.1));
  CHECK(std::abs(mean) < 2e-4);
  // 20 % dropped: the kept fraction is 0.8 within a few binomial standard deviations.
  CHECK(double(valid) / total == doctest::Approx(0.8).epsilon(0.05));
}

TEST_CASE("camera faults: drop-out empties, freeze repeats, latency delays") {
  auto sc = tissueguard::config::load_scenario(std::string(TG_SOURCE_DIR) +
                                               "/config/scenarios/default.yaml");
  tissueguard::hw::SimSettings sim;
  auto be = make_sim_backend(sc, sim, 3);
  auto& cam = be->camera();
  CHECK_FALSE(cam.latest().has_value());  // nothing before the first trigger
  be->advance(0.1);
  cam.trigger();
  REQUIRE(cam.latest().has_value());
  const long seq1 = cam.latest()->sequence;
  CHECK(cam.latest()->stamp_s == doctest::Approx(0.1));

  be->inject("camera_freeze", 0.5);
  be->advance(0.1);
  cam.trigger();
  CHECK(cam.latest()->sequence == seq1);  // same frame, same stamp
  CHECK(cam.latest()->stamp_s == doctest::Approx(0.1));

  be->inject("camera_dropout", 0.2);
  CHECK_FALSE(cam.latest().has_value());
  be->advance(0.6);  // both faults over (t = 0.8 s)
  cam.trigger();
  REQUIRE(cam.latest().has_value());
  CHECK(cam.latest()->sequence == seq1 + 1);

  be->inject("camera_latency", 0.3);
  cam.trigger();  // taken at 0.8 s, delivered at 1.1 s
  CHECK(cam.latest()->sequence == seq1 + 1);
  be->advance(0.35);
  CHECK(cam.latest()->sequence == seq1 + 2);
  CHECK(cam.latest()->stamp_s == doctest::Approx(0.8));
  CHECK_THROWS_AS(be->inject("camera_explodes", 1), tissueguard::HardwareError);
}

TEST_CASE("the goal frame shows the tissue moved by the goal motion") {
  auto sc = tissueguard::config::load_scenario(std::string(TG_SOURCE_DIR) +
                                               "/config/scenarios/default.yaml");
  tissueguard::hw::SimSettings sim;
  sim.depth_noise_m = 0;
  sim.dropout_fraction = 0;
  auto be = make_sim_backend(sc, sim, 5);
  const auto goal = frame_points_base(be->goal_frame());
  REQUIRE(goal.size() > 1024);
  // Reset to the initial state: the goal is some way off, and the surgeon gets there.
  const double before = be->chamfer_to_goal_mm();
  CHECK(before > 1.0);
  CHECK(be->node_distance_to_goal_mm() > 1.0);
  auto& arm = be->arm();
  arm.configure();
  arm.activate();
  for (int i = 0; i < 400 && !be->surgeon().finished(); ++i) {
    arm.read();
    auto g = be->surgeon().next_goal(arm.state().measured, be->time_s());
    if (!g) break;
    arm.command({tissueguard::hw::CommandKind::kServo, *g});
    arm.write();
    be->advance(0.25);
  }
  CHECK(be->surgeon().finished());
  be->settle(5.0);
  // Same gripper path end, same tissue: close to the goal (history only through friction).
  CHECK(be->node_distance_to_goal_mm() < 1.0);
  CHECK(be->chamfer_to_goal_mm() < 0.5 * before);
}

namespace {
/// Drives `arm` through servo goals from `next` until it returns nullopt, then settles.
template <class Next>
void drive(SimBackend& be, Next next) {
  auto& arm = be.arm();
  arm.configure();
  arm.activate();
  for (int i = 0; i < 600; ++i) {
    arm.read();
    auto g = next(arm.state().measured, be.time_s());
    if (!g) break;
    arm.command({tissueguard::hw::CommandKind::kServo, *g});
    arm.write();
    be.advance(0.25);
  }
  be.settle(5.0);
}
}  // namespace

TEST_CASE("a goal made by another grasp is out of this grasp's reach, and the surgeon regrasps") {
  auto sc = tissueguard::config::load_scenario(std::string(TG_SOURCE_DIR) +
                                               "/config/scenarios/misplaced_grasp.yaml");
  REQUIRE(sc.goal.made_with_grasp.has_value());
  tissueguard::hw::SimSettings sim;
  sim.depth_noise_m = 0;
  sim.dropout_fraction = 0;
  for (std::uint64_t seed : {1, 2, 3}) {
    CAPTURE(seed);
    // The best the trial's own grasp can do: the held nodes to their place in the goal.
    auto own = make_sim_backend(sc, sim, seed);
    const double before = own->chamfer_to_goal_mm();
    const auto target = own->right_goal_waypoints();
    REQUIRE(target.size() == 1);
    drive(*own, [&](const tissueguard::Pose& m, double) -> std::optional<tissueguard::Pose> {
      const Eigen::Isometry3d at = m.isometry();
      if ((at.translation() - target[0].translation()).norm() < 5e-4 &&
          rotation_angle(at.rotation(), target[0].rotation()) < 5e-3)
        return std::nullopt;
      return tissueguard::Pose::from_isometry(step_towards(at, target[0], 0.01, 0.2));
    });
    // Held elsewhere, the tissue does not take the goal shape (the mesh is millimetres off).
    CHECK(own->node_distance_to_goal_mm() > 2.0);
    // Taking over from there, the surgeon puts the tissue down, regrasps and reaches the goal.
    drive(*own,
          [&](const tissueguard::Pose& m, double t) { return own->surgeon().next_goal(m, t); });
    CHECK(own->surgeon().finished());
    CHECK(own->node_distance_to_goal_mm() < 1.0);
    CHECK(own->tissue().healthy());

    // From the start as well.
    auto be = make_sim_backend(sc, sim, seed);
    const std::vector<int> trial_hold = be->tissue().grasped_nodes(0);
    CHECK(be->surgeon().describe().find("regrasp") != std::string::npos);
    drive(*be, [&](const tissueguard::Pose& m, double t) { return be->surgeon().next_goal(m, t); });
    CHECK(be->surgeon().finished());
    CHECK(be->surgeon().describe().find("waypoint 1/1 (finished)") != std::string::npos);
    CHECK(be->tissue().grasped_nodes(0) != trial_hold);  // it holds elsewhere now
    CHECK(be->node_distance_to_goal_mm() < 1.0);
    CHECK(be->chamfer_to_goal_mm() < 0.5 * before);
    CHECK(be->tissue().healthy());
  }
}

TEST_CASE("every shipped scenario builds a trial whose goal differs from its start") {
  namespace fs = std::filesystem;
  for (const auto& e : fs::directory_iterator(std::string(TG_SOURCE_DIR) + "/config/scenarios")) {
    if (e.path().extension() != ".yaml") continue;
    CAPTURE(e.path().string());
    const auto sc = tissueguard::config::load_scenario(e.path().string());
    tissueguard::hw::SimSettings sim;
    auto be = make_sim_backend(sc, sim, 1);
    CHECK(be->arm_count() == (sc.bimanual() ? 2 : 1));
    CHECK((be->second_arm() != nullptr) == sc.bimanual());
    CHECK((be->left_surgeon() != nullptr) == sc.bimanual());
    CHECK(frame_points_base(be->goal_frame()).size() > 1024);
    // The goal is some way from the start (every goal moves the grasp by centimetres).
    CHECK(be->node_distance_to_goal_mm() > 0.5);
    CHECK(be->time_s() == 0.0);
    CHECK(be->tissue().healthy());
  }
}

// tissueguard-sim-dvrk (hw/sim_dvrk) on a real ROS graph: the test talks to the node over
// roscpp as the dvrk backend would, and builds the same simulated world in-process (same
// scenario, sim settings and trial seed: the world is deterministic) to know where the arm
// and the tissue must be. One node serves every case, in file order.
#include <crtk_msgs/OperatingState.h>
#include <crtk_msgs/StringStamped.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <doctest/doctest.h>
#include <geometry_msgs/PoseStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/Joy.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Empty.h>
#include <std_msgs/Int64.h>
#include <std_msgs/String.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>
#include <thread>
#include <vector>

#include "ros_graph.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/config/scenario.h"
#include "tissueguard/hw/sim/depth_renderer.h"
#include "tissueguard/hw/sim/gripper_motion.h"
#include "tissueguard/hw/sim/sim_backend.h"
#include "tissueguard/hw/sim_dvrk/sim_dvrk_node.h"

using namespace tissueguard;
using tg_test::graph;
using tg_test::wait_until;

namespace {

const std::string kSource = TG_SOURCE_DIR;
const std::string kConfig = kSource + "/config/default.yaml";
const std::string kScenario = kSource + "/config/scenarios/default.yaml";
const std::string kSimDvrkYaml = kSource + "/config/sim_dvrk.yaml";
constexpr double kAnswerAfterS = 0.3;

Eigen::Isometry3d pose_of(const geometry_msgs::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  t.linear() =
      Eigen::Quaterniond(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z)
          .normalized()
          .toRotationMatrix();
  return t;
}

Eigen::Isometry3d from_config(const std::vector<double>& v) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  t.linear() = Eigen::Quaterniond(v[6], v[3], v[4], v[5]).normalized().toRotationMatrix();
  return t;
}

/// The valid points of a cloud, transformed into the base frame by `base_from_camera`.
std::vector<Eigen::Vector3f> base_points(const sensor_msgs::PointCloud2& c,
                                         const Eigen::Isometry3d& base_from_camera) {
  std::vector<Eigen::Vector3f> out;
  const Eigen::Isometry3f t = base_from_camera.cast<float>();
  for (std::uint32_t r = 0; r < c.height; ++r)
    for (std::uint32_t col = 0; col < c.width; ++col) {
      float xyz[3];
      std::memcpy(xyz, &c.data[r * c.row_step + col * c.point_step], sizeof xyz);
      const Eigen::Vector3f p(xyz[0], xyz[1], xyz[2]);
      if (p.allFinite()) out.push_back(t * p);
    }
  return out;
}

/// Mean distance from (a thinning of) `from` to its nearest point in `to` [m].
double mean_nearest_m(const std::vector<Eigen::Vector3f>& from,
                      const std::vector<Eigen::Vector3f>& to) {
  if (from.empty() || to.empty()) return INFINITY;
  const std::size_t stride = std::max<std::size_t>(1, from.size() / 400);
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < from.size(); i += stride, ++n) {
    float best = INFINITY;
    for (const auto& q : to) best = std::min(best, (q - from[i]).squaredNorm());
    sum += std::sqrt(best);
  }
  return sum / static_cast<double>(n);
}

/// The node under test and the test's taps on its topics.
class Rig {
 public:
  Rig() {
    ros::M_string remap;
    remap["__master"] = graph().uri();
    ros::init(remap, "sim_dvrk_test",
              ros::init_options::NoSigintHandler | ros::init_options::AnonymousName |
                  ros::init_options::NoRosout);
    nh_ = std::make_unique<ros::NodeHandle>();
    spinner_ = std::make_unique<ros::AsyncSpinner>(2);
    spinner_->start();
    sub_.push_back(nh_->subscribe<geometry_msgs::PoseStamped>(
        "/PSM1/measured_cp", 10, [this](const geometry_msgs::PoseStamped::ConstPtr& m) {
          std::lock_guard<std::mutex> lock(mu_);
          measured_ = pose_of(m->pose);
          measured_stamp_ = m->header.stamp.toSec();
          measured_frame_ = m->header.frame_id;
          ++measured_count_;
        }));
    sub_.push_back(nh_->subscribe<crtk_msgs::OperatingState>(
        "/PSM1/operating_state", 10, [this](const crtk_msgs::OperatingState::ConstPtr& m) {
          std::lock_guard<std::mutex> lock(mu_);
          state_ = *m;
          have_state_ = true;
          if (m->is_busy) ever_busy_ = true;
        }));
    sub_.push_back(nh_->subscribe<std_msgs::String>("/PSM1/error", 10,
                                                    [this](const std_msgs::String::ConstPtr& m) {
                                                      std::lock_guard<std::mutex> lock(mu_);
                                                      errors_.push_back(m->data);
                                                    }));
    sub_.push_back(nh_->subscribe<sensor_msgs::PointCloud2>(
        "/camera/depth/color/points", 2, [this](const sensor_msgs::PointCloud2::ConstPtr& m) {
          std::lock_guard<std::mutex> lock(mu_);
          cloud_ = m;
          ++clouds_;
        }));
    sub_.push_back(nh_->subscribe<std_msgs::Bool>("/MTMR_PSM1/following", 10,
                                                  [this](const std_msgs::Bool::ConstPtr& m) {
                                                    std::lock_guard<std::mutex> lock(mu_);
                                                    following_ = m->data;
                                                  }));
    sub_.push_back(nh_->subscribe<std_msgs::Bool>("/console/teleop/enabled", 10,
                                                  [this](const std_msgs::Bool::ConstPtr& m) {
                                                    std::lock_guard<std::mutex> lock(mu_);
                                                    teleop_enabled_ = m->data;
                                                  }));
    auto pedal = [this](std::vector<std::pair<int, double>>* log) {
      return [this, log](const sensor_msgs::Joy::ConstPtr& m) {
        std::lock_guard<std::mutex> lock(mu_);
        if (!m->buttons.empty()) log->push_back({m->buttons[0], now()});
      };
    };
    sub_.push_back(
        nh_->subscribe<sensor_msgs::Joy>("/footpedals/bicoag", 10, pedal(&acknowledge_)));
    sub_.push_back(
        nh_->subscribe<sensor_msgs::Joy>("/footpedals/cam_minus", 10, pedal(&hand_back_)));
    sub_.push_back(
        nh_->subscribe<sensor_msgs::Joy>("/console/operator_present", 10, pedal(&present_)));
    sub_.push_back(nh_->subscribe<std_msgs::Empty>("/tissueguard/protocol/ready", 10,
                                                   [this](const std_msgs::Empty::ConstPtr&) {
                                                     std::lock_guard<std::mutex> lock(mu_);
                                                     ready_at_.push_back(now());
                                                   }));
    servo = nh_->advertise<geometry_msgs::PoseStamped>("/PSM1/servo_cp", 10);
    move = nh_->advertise<geometry_msgs::PoseStamped>("/PSM1/move_cp", 10);
    state_command = nh_->advertise<crtk_msgs::StringStamped>("/PSM1/state_command", 10);
    teleop_enable = nh_->advertise<std_msgs::Bool>("/console/teleop/enable", 10, true);
    teleop_select = nh_->advertise<std_msgs::String>("/console/teleop/select", 10, true);
    supervisor = nh_->advertise<diagnostic_msgs::DiagnosticArray>("/tissueguard/state", 10, true);
    lay_out = nh_->advertise<std_msgs::Int64>("/sim_dvrk/lay_out", 10);
    reset = nh_->advertise<std_msgs::String>("/tissueguard/protocol/reset", 10);

    const std::string ready = graph().dir() + "/sim_dvrk_ready";
    std::remove(ready.c_str());
    node_ =
        tg_test::Child({TG_SIM_DVRK, "--config", kConfig, "--scenario", kScenario, "--seeds", "1,2",
                        "--answer-after", std::to_string(kAnswerAfterS), "--ready-file", ready});
    // The start builds the world (settling and making the goal: seconds on a slow machine).
    if (!wait_until([&] { return ::access(ready.c_str(), F_OK) == 0; }, 40.0))
      throw std::runtime_error("tissueguard-sim-dvrk did not come up within 40 s");
    for (ros::Publisher* p : {&servo, &move, &state_command, &teleop_enable, &teleop_select,
                              &supervisor, &lay_out, &reset})
      if (!wait_until([p] { return p->getNumSubscribers() > 0; }, 10.0))
        throw std::runtime_error("the node did not subscribe to " + p->getTopic());
    if (!wait_until([this] { return measured_count() > 0 && have_state(); }, 10.0))
      throw std::runtime_error("no measured_cp / operating_state from the node");
  }
  ~Rig() {
    node_.stop();
    spinner_->stop();
  }

  /// Stops the node (SIGTERM); how long it took to exit [s].
  double stop_node() {
    const double t0 = now();
    node_.stop();
    return now() - t0;
  }

  static double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  Eigen::Isometry3d measured() const {
    std::lock_guard<std::mutex> lock(mu_);
    return measured_;
  }
  /// measured_cp as published after this call: operating_state and measured_cp are separate
  /// connections (no order between them), and a loaded machine delivers either late.
  Eigen::Isometry3d measured_now(double timeout_s = 3.0) const {
    const double asked = ros::Time::now().toSec();
    if (!wait_until(
            [&] {
              std::lock_guard<std::mutex> lock(mu_);
              return measured_stamp_ >= asked;
            },
            timeout_s))
      throw std::runtime_error("no measured_cp stamped after the question within the timeout");
    return measured();
  }
  std::string measured_frame() const {
    std::lock_guard<std::mutex> lock(mu_);
    return measured_frame_;
  }
  long measured_count() const {
    std::lock_guard<std::mutex> lock(mu_);
    return measured_count_;
  }
  bool have_state() const {
    std::lock_guard<std::mutex> lock(mu_);
    return have_state_;
  }
  crtk_msgs::OperatingState state() const {
    std::lock_guard<std::mutex> lock(mu_);
    return state_;
  }
  bool ever_busy() const {
    std::lock_guard<std::mutex> lock(mu_);
    return ever_busy_;
  }
  void clear_busy() {
    std::lock_guard<std::mutex> lock(mu_);
    ever_busy_ = false;
  }
  std::vector<std::string> errors() const {
    std::lock_guard<std::mutex> lock(mu_);
    return errors_;
  }
  sensor_msgs::PointCloud2::ConstPtr cloud() const {
    std::lock_guard<std::mutex> lock(mu_);
    return cloud_;
  }
  long clouds() const {
    std::lock_guard<std::mutex> lock(mu_);
    return clouds_;
  }
  bool following() const {
    std::lock_guard<std::mutex> lock(mu_);
    return following_;
  }
  bool teleop_enabled() const {
    std::lock_guard<std::mutex> lock(mu_);
    return teleop_enabled_;
  }
  std::vector<std::pair<int, double>> acknowledge() const {
    std::lock_guard<std::mutex> lock(mu_);
    return acknowledge_;
  }
  std::vector<std::pair<int, double>> hand_back() const {
    std::lock_guard<std::mutex> lock(mu_);
    return hand_back_;
  }
  std::vector<std::pair<int, double>> present() const {
    std::lock_guard<std::mutex> lock(mu_);
    return present_;
  }
  std::vector<double> ready_at() const {
    std::lock_guard<std::mutex> lock(mu_);
    return ready_at_;
  }

  void command(const std::string& cmd) {
    crtk_msgs::StringStamped m;
    m.header.stamp = ros::Time::now();
    m.string = cmd;
    state_command.publish(m);
  }
  bool wait_state(const std::string& s, double timeout_s = 3.0) {
    return wait_until([&] { return state().state == s; }, timeout_s);
  }
  /// ENABLED and homed, as the dvrk backend needs the arm.
  void make_ready() {
    // Only when needed: an `enable` still in flight would clear the fault a case provokes next
    // (state_command and the motion topics are separate connections: no order between them).
    if (state().state != "ENABLED") {
      command("enable");
      REQUIRE(wait_state("ENABLED"));
    }
    if (!state().is_homed) {
      command("home");
      REQUIRE(wait_until([&] { return state().is_homed && !state().is_busy; }, 3.0));
    }
  }
  void send(ros::Publisher& pub, const Eigen::Isometry3d& goal) {
    geometry_msgs::PoseStamped m;
    m.header.stamp = ros::Time::now();
    m.header.frame_id = "PSM1_base";
    const Eigen::Quaterniond q(goal.rotation());
    m.pose.position.x = goal.translation().x();
    m.pose.position.y = goal.translation().y();
    m.pose.position.z = goal.translation().z();
    m.pose.orientation.x = q.x();
    m.pose.orientation.y = q.y();
    m.pose.orientation.z = q.z();
    m.pose.orientation.w = q.w();
    pub.publish(m);
  }
  /// The newest cloud after `after` clouds had arrived.
  sensor_msgs::PointCloud2::ConstPtr next_cloud(long after, double timeout_s = 3.0) {
    if (!wait_until([&] { return clouds() > after; }, timeout_s)) return nullptr;
    return cloud();
  }

  ros::Publisher servo, move, state_command, teleop_enable, teleop_select, supervisor, lay_out,
      reset;

 private:
  std::unique_ptr<ros::NodeHandle> nh_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  std::vector<ros::Subscriber> sub_;
  tg_test::Child node_;
  mutable std::mutex mu_;
  Eigen::Isometry3d measured_{Eigen::Isometry3d::Identity()};
  double measured_stamp_{0};
  std::string measured_frame_;
  long measured_count_{0};
  crtk_msgs::OperatingState state_;
  bool have_state_{false};
  bool ever_busy_{false};
  std::vector<std::string> errors_;
  sensor_msgs::PointCloud2::ConstPtr cloud_;
  long clouds_{0};
  bool following_{false};
  bool teleop_enabled_{false};
  std::vector<std::pair<int, double>> acknowledge_, hand_back_, present_;
  std::vector<double> ready_at_;
};

Rig& rig() {
  static Rig r;
  return r;
}

/// The node's world, built here too: same scenario, sim settings (config/default.yaml's)
/// and trial seed.
struct World {
  hw::Scenario scenario = config::load_scenario(kScenario);
  hw::SimSettings sim = config::load_app_config(kConfig).sim;
  std::unique_ptr<hw::sim::SimBackend> make(std::uint64_t seed) const {
    return hw::sim::make_sim_backend(scenario, sim, seed);
  }
};

std::vector<Eigen::Vector3f> frame_points(const CameraFrame& f) {
  return hw::sim::frame_points_base(f);
}

double distance_m(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

}  // namespace

TEST_CASE("the node comes up DISABLED and not homed, and ignores motion until enabled and homed") {
  Rig& r = rig();
  const auto st = r.state();
  CHECK(st.state == "DISABLED");
  CHECK_FALSE(st.is_homed);
  CHECK(r.measured_frame() == "PSM1_base");
  const Eigen::Isometry3d before = r.measured_now();
  Eigen::Isometry3d goal = before;
  goal.translation().z() += 0.002;
  r.send(r.servo, goal);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  CHECK(distance_m(r.measured_now(), before) < 1e-4);
  CHECK(r.state().state == "DISABLED");  // ignored, not faulted

  // The operator sits at the console from the start (the head sensor, latched).
  REQUIRE(wait_until([&] { return !r.present().empty(); }, 2.0));
  CHECK(r.present().back().first == 1);
}

TEST_CASE("enable and home make the PSM ENABLED and homed") {
  Rig& r = rig();
  r.command("enable");
  REQUIRE(r.wait_state("ENABLED"));
  CHECK_FALSE(r.state().is_homed);
  r.command("home");
  CHECK(wait_until([&] { return r.state().is_homed && !r.state().is_busy; }, 3.0));
  CHECK(r.state().state == "ENABLED");
}

TEST_CASE("the PSM starts at the grasp of the trial's initial state, where the simulator has it") {
  Rig& r = rig();
  World w;
  auto world = w.make(1);
  const Eigen::Isometry3d grasp = world->sim_arm(0).pose();
  CHECK(distance_m(r.measured_now(), grasp) < 2e-4);
  CHECK(hw::sim::rotation_angle(r.measured_now().rotation(), grasp.rotation()) < 1e-3);
}

TEST_CASE(
    "config/sim_dvrk.yaml's camera pose is the simulated camera's extrinsic and its boxes are "
    "the simulated world's") {
  const config::AppConfig c = config::load_app_config(kSimDvrkYaml);
  const config::AppConfig d = config::load_app_config(kConfig);
  CHECK(c.backend == "dvrk");
  CHECK(c.ros.camera_topic == "/camera/depth/color/points");
  CHECK(c.ros.base_frame == "PSM1_base");
  const hw::Scenario sc = config::load_scenario(kScenario);
  const auto& cam = sc.camera;
  const hw::sim::CameraModel model = hw::sim::CameraModel::look_at(
      {cam.position_m[0], cam.position_m[1], cam.position_m[2]},
      {cam.target_m[0], cam.target_m[1], cam.target_m[2]}, cam.width_px, cam.height_px,
      cam.fov_y_deg, cam.min_range_m, cam.max_range_m);
  REQUIRE(c.ros.base_from_camera.size() == 7);
  const Eigen::Isometry3d yaml = from_config(c.ros.base_from_camera);
  CHECK((yaml.translation() - model.base_from_camera.translation()).norm() < 1e-6);
  CHECK(hw::sim::rotation_angle(yaml.rotation(), model.base_from_camera.rotation()) < 1e-5);
  // The same views as the sim backend: its crop box and loop workspace; the dvrk backend's
  // box is the simulated arm's, so the backend refuses what the arm would fault on.
  CHECK(c.servo.cloud.crop_min_m == d.servo.cloud.crop_min_m);
  CHECK(c.servo.cloud.crop_max_m == d.servo.cloud.crop_max_m);
  CHECK(c.servo.limits.workspace_min_m == d.servo.limits.workspace_min_m);
  CHECK(c.servo.limits.workspace_max_m == d.servo.limits.workspace_max_m);
  CHECK(c.ros.workspace_min_m == sc.arm.workspace_min_m);
  CHECK(c.ros.workspace_max_m == sc.arm.workspace_max_m);
  CHECK(c.sim.camera_rate_hz == d.sim.camera_rate_hz);
  CHECK(c.sim.depth_noise_m == d.sim.depth_noise_m);
}

TEST_CASE(
    "the camera's clouds, in the base frame by config/sim_dvrk.yaml, hold the tissue where the "
    "simulated world has it") {
  Rig& r = rig();
  const auto c = r.next_cloud(r.clouds());
  REQUIRE(c != nullptr);
  CHECK(c->header.frame_id == "camera_depth_optical_frame");
  CHECK_FALSE(c->header.stamp.isZero());
  REQUIRE(c->fields.size() == 3);
  for (int i = 0; i < 3; ++i) {
    CHECK(c->fields[static_cast<std::size_t>(i)].name == std::string(1, "xyz"[i]));
    CHECK(c->fields[static_cast<std::size_t>(i)].datatype == sensor_msgs::PointField::FLOAT32);
  }
  World w;
  // Organised as the simulated camera's image, with its holes.
  CHECK(c->width == static_cast<std::uint32_t>(w.scenario.camera.width_px));
  CHECK(c->height == static_cast<std::uint32_t>(w.scenario.camera.height_px));
  CHECK_FALSE(c->is_dense);
  REQUIRE(c->data.size() == static_cast<std::size_t>(c->row_step) * c->height);

  const config::AppConfig cfg = config::load_app_config(kSimDvrkYaml);
  const auto pts = base_points(*c, from_config(cfg.ros.base_from_camera));
  REQUIRE(pts.size() > 2000);
  // On the table (z = 0) up to the tissue's top.
  auto world = w.make(1);
  const double thickness = world->instance().shape.thickness_m;
  std::vector<float> z;
  for (const auto& p : pts) z.push_back(p.z());
  std::sort(z.begin(), z.end());
  CHECK(z.front() > -0.004);
  CHECK(z.back() < thickness + 0.006);
  CHECK(z[z.size() * 9 / 10] == doctest::Approx(thickness).epsilon(0.25));
  // Point for point the simulator's own view of the same state (its sensor noise apart).
  const auto clean = frame_points(world->sim_camera().render_now(false));
  CHECK(mean_nearest_m(pts, clean) < 0.0015);
  // And the gripper holds the tissue where the camera sees it.
  const Eigen::Vector3f grasp = r.measured_now().translation().cast<float>();
  float nearest = INFINITY;
  for (const auto& p : pts) nearest = std::min(nearest, (p - grasp).norm());
  CHECK(nearest < 0.006);
  // A stream, at about the camera's rate.
  const long n0 = r.clouds();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  CHECK(r.clouds() - n0 >= 5);
}

TEST_CASE("a small servo_cp step moves measured_cp by that step") {
  Rig& r = rig();
  r.make_ready();
  const Eigen::Isometry3d start = r.measured_now();
  Eigen::Isometry3d goal = start;
  goal.translation() += Eigen::Vector3d(0.001, 0.0, 0.002);
  r.send(r.servo, goal);
  CHECK(wait_until([&] { return distance_m(r.measured(), goal) < 2e-4; }, 3.0));
  CHECK(r.state().state == "ENABLED");
}

TEST_CASE("move_cp is the arm's own planned move: busy until the arm arrives") {
  Rig& r = rig();
  r.make_ready();
  r.clear_busy();
  Eigen::Isometry3d goal = r.measured_now();
  goal.translation() += Eigen::Vector3d(0.0, 0.01, 0.01);  // 14 mm: beyond one servo_cp
  r.send(r.move, goal);
  CHECK(wait_until([&] { return r.ever_busy(); }, 2.0));
  CHECK(wait_until([&] { return !r.state().is_busy; }, 5.0));
  CHECK(distance_m(r.measured_now(), goal) < 2e-4);  // arrived when it says so
  CHECK(r.state().state == "ENABLED");
}

TEST_CASE("a servo_cp farther than the tracking limit faults the PSM with an error") {
  Rig& r = rig();
  r.make_ready();
  const std::size_t errors = r.errors().size();
  const Eigen::Isometry3d start = r.measured_now();
  Eigen::Isometry3d goal = start;
  goal.translation().z() += 0.008;  // 8 mm > 5 mm
  r.send(r.servo, goal);
  REQUIRE(r.wait_state("FAULT"));
  REQUIRE(wait_until([&] { return r.errors().size() > errors; }, 2.0));
  CHECK(r.errors().back().find("tracking error") != std::string::npos);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  CHECK(distance_m(r.measured_now(), start) < 5e-4);  // the arm stayed
}

TEST_CASE("a goal the simulated arm refuses faults the PSM with the arm's reason") {
  Rig& r = rig();
  r.make_ready();  // enable clears the fault
  const std::size_t errors = r.errors().size();
  Eigen::Isometry3d goal = r.measured_now();
  goal.translation().z() = 0.5;  // above the scenario's workspace
  r.send(r.move, goal);
  REQUIRE(r.wait_state("FAULT"));
  REQUIRE(wait_until([&] { return r.errors().size() > errors; }, 2.0));
  CHECK(r.errors().back().find("outside the workspace") != std::string::npos);
}

TEST_CASE("a servo_cp with a non-unit quaternion faults the PSM") {
  Rig& r = rig();
  r.make_ready();
  const std::size_t errors = r.errors().size();
  const Eigen::Vector3d at = r.measured_now().translation();
  geometry_msgs::PoseStamped m;
  m.header.stamp = ros::Time::now();
  m.header.frame_id = "PSM1_base";
  m.pose.position.x = at.x();
  m.pose.position.y = at.y();
  m.pose.position.z = at.z();
  m.pose.orientation.w = 2.0;  // not a rotation
  r.servo.publish(m);
  REQUIRE(r.wait_state("FAULT"));
  REQUIRE(wait_until([&] { return r.errors().size() > errors; }, 2.0));
  CHECK(r.errors().back().find("non-unit quaternion") != std::string::npos);
}

TEST_CASE("the surgeon taps the acknowledge pedal once per request, after its reaction time") {
  Rig& r = rig();
  auto publish = [&](const std::string& state) {
    diagnostic_msgs::DiagnosticArray a;
    diagnostic_msgs::DiagnosticStatus s;
    s.message = state;
    a.status.push_back(s);
    r.supervisor.publish(a);
  };
  publish("AUTONOMOUS");
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  CHECK(r.acknowledge().empty());
  const double asked = Rig::now();
  publish("REQUESTED");
  REQUIRE(wait_until([&] { return r.acknowledge().size() >= 2; }, 3.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  const auto taps = r.acknowledge();
  REQUIRE(taps.size() == 2);  // one press, one release
  CHECK(taps[0].first == 1);
  CHECK(taps[1].first == 0);
  CHECK(taps[0].second - asked >= kAnswerAfterS - 0.05);
  CHECK(taps[1].second - taps[0].second == doctest::Approx(0.2).epsilon(0.5));
  publish("TELEOP");
}

TEST_CASE(
    "selecting the pair and enabling teleop makes it follow; the surgeon drives the PSM to the "
    "goal shape and taps hand-back") {
  Rig& r = rig();
  r.make_ready();
  // Lay out seed 1 afresh: the surgeon drives from the initial state.
  World w;
  auto world = w.make(1);
  const Eigen::Isometry3d grasp = world->sim_arm(0).pose();
  std_msgs::Int64 seed;
  seed.data = 1;
  r.lay_out.publish(seed);
  REQUIRE(wait_until([&] { return distance_m(r.measured(), grasp) < 2e-4; }, 10.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const config::AppConfig cfg = config::load_app_config(kSimDvrkYaml);
  const Eigen::Isometry3d base_from_camera = from_config(cfg.ros.base_from_camera);
  const auto goal_view = frame_points(world->goal_frame());
  const auto before = r.next_cloud(r.clouds());
  REQUIRE(before != nullptr);
  const double before_mm =
      1000.0 * mean_nearest_m(base_points(*before, base_from_camera), goal_view);
  REQUIRE(before_mm > 2.0);  // the trial's goal is visibly elsewhere

  std_msgs::String pair;
  pair.data = "MTMR_PSM1";
  r.teleop_select.publish(pair);
  std_msgs::Bool on;
  on.data = true;
  r.teleop_enable.publish(on);
  REQUIRE(wait_until([&] { return r.following(); }, 3.0));
  CHECK(r.teleop_enabled());
  CHECK(wait_until([&] { return distance_m(r.measured(), grasp) > 0.005; }, 3.0));
  // Done when its Teleop says finished: one tap of the hand-back pedal.
  REQUIRE(wait_until([&] { return r.hand_back().size() >= 2; }, 20.0));
  CHECK(r.hand_back()[0].first == 1);
  CHECK(r.hand_back()[1].first == 0);
  CHECK(distance_m(r.measured_now(), world->right_goal_waypoints().back()) < 1e-3);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the tissue settles
  const auto after = r.next_cloud(r.clouds());
  REQUIRE(after != nullptr);
  const double after_mm = 1000.0 * mean_nearest_m(base_points(*after, base_from_camera), goal_view);
  CHECK(after_mm < 1.5);
  CHECK(after_mm < before_mm / 2);
  CHECK(r.hand_back().size() == 2);

  std_msgs::Bool off;
  off.data = false;
  r.teleop_enable.publish(off);
  CHECK(wait_until([&] { return !r.following(); }, 3.0));
}

TEST_CASE(
    "lay_out lays the tissue out afresh: the gripper is back at its grasp, the PSM as it was") {
  Rig& r = rig();
  World w;
  const Eigen::Isometry3d grasp = w.make(1)->sim_arm(0).pose();
  REQUIRE(distance_m(r.measured_now(), grasp) > 0.005);  // moved by the previous case
  const std::string state = r.state().state;
  std_msgs::Int64 seed;
  seed.data = 1;
  r.lay_out.publish(seed);
  CHECK(wait_until([&] { return distance_m(r.measured(), grasp) < 2e-4; }, 10.0));
  CHECK(r.state().state == state);
}

TEST_CASE("a protocol reset to goal-002 lays out the second trial seed, then says ready") {
  Rig& r = rig();
  World w;
  const Eigen::Isometry3d grasp2 = w.make(2)->sim_arm(0).pose();
  REQUIRE(distance_m(r.measured_now(), grasp2) > 1e-3);  // seed 2 grasps elsewhere
  std_msgs::String goal;
  goal.data = "/tmp/run/goals/goal-002.pcd";
  r.reset.publish(goal);
  REQUIRE(wait_until([&] { return !r.ready_at().empty(); }, 10.0));
  CHECK(distance_m(r.measured_now(), grasp2) < 2e-4);
  CHECK(r.ready_at().size() == 1);
}

TEST_CASE("a goal file names the trial seed its reset lays out") {
  using hw::sim_dvrk::seed_for_goal_file;
  const std::vector<std::uint64_t> seeds{7, 8, 9};
  CHECK(seed_for_goal_file("/a/goals/goal-002.pcd", seeds) == 8);
  CHECK(seed_for_goal_file("goal-3.pcd", seeds) == 9);
  CHECK(seed_for_goal_file("goal-001.pcd", seeds) == 7);
  CHECK(seed_for_goal_file("/a/goals/start.pcd", seeds) == 7);      // no number: the first
  CHECK(seed_for_goal_file("/a/goal-9/goal-004.pcd", seeds) == 7);  // beyond the list
  CHECK(seed_for_goal_file("/a/goal-2/view.pcd", seeds) == 7);  // the file's name, not the folder's
}

TEST_CASE("bad flags and files stop the node with exit 2 and a message naming them") {
  const std::string bin = TG_SIM_DVRK;
  struct Case {
    std::string args, names;
  };
  const std::string bad = graph().dir() + "/bad_scenario.yaml";
  std::ofstream(bad) << "name: bad\ntissue:\n  lenght_m: 0.1\n";
  for (const Case& c : std::vector<Case>{{"--rate fast", "--rate"},
                                         {"--seeds 1,x", "--seeds"},
                                         {"--tracking-limit -1", "--tracking-limit"},
                                         {"--bogus", "--bogus"},
                                         {"--scenario /nonexistent/s.yaml", "/nonexistent/s.yaml"},
                                         {"--config /nonexistent/c.yaml", "/nonexistent/c.yaml"},
                                         {"--scenario " + bad, bad + ":3"}}) {
    int status = -1;
    const std::string out = tg_test::run_capture(bin + " " + c.args, 20, &status);
    INFO(c.args << " -> " << out);
    CHECK(status == 2);
    CHECK(out.find(c.names) != std::string::npos);
  }
}

TEST_CASE("SIGTERM shuts the node down cleanly: it unregisters from the master") {
  Rig& r = rig();
  auto publishes_measured = [] {
    ros::master::V_TopicInfo topics;
    ros::master::getTopics(topics);
    return std::any_of(topics.begin(), topics.end(), [](const ros::master::TopicInfo& t) {
      return t.name == "/PSM1/measured_cp";
    });
  };
  REQUIRE(publishes_measured());
  // Child::stop sends SIGTERM and kills only after 3 s: a clean exit is well before.
  CHECK(r.stop_node() < 2.5);
  CHECK_FALSE(publishes_measured());
}

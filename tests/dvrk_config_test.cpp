// config/dvrk.yaml, the configuration for a real dVRK PSM: it loads, it fits the PSM base
// frame, its step limits keep servo_cp below the arm's tracking limit, and it stays a full
// copy of config/default.yaml apart from the dVRK's own values. Also the checks that refuse
// a servo clamp the dvrk backend would not send, and the headless script keys for the robot.
#include <doctest/doctest.h>

#include <fstream>
#include <map>
#include <set>

#include "tissueguard/cloud/cloud_file.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/config/section.h"
#include "tissueguard/core/error.h"
#include "tissueguard/core/servo_step.h"
#include "tissueguard/hw/ros1/ros1_backend.h"
#include "tissueguard/io/yaml_file.h"
#include "tissueguard/loop/backend.h"
#include "tissueguard/loop/goal_capture.h"
#include "tissueguard/run/headless.h"
#include "tissueguard/run/open_session.h"

using namespace tissueguard;

namespace {

const std::string kDvrk = std::string(TG_SOURCE_DIR) + "/config/dvrk.yaml";
const std::string kDefault = std::string(TG_SOURCE_DIR) + "/config/default.yaml";

/// Every leaf of a YAML map as "a.b.c" -> its text (sequences joined by ',').
void leaves(const YAML::Node& n, const std::string& path, std::map<std::string, std::string>& out) {
  if (n.IsMap()) {
    for (const auto& kv : n)
      leaves(kv.second, path.empty() ? kv.first.Scalar() : path + "." + kv.first.Scalar(), out);
  } else if (n.IsSequence()) {
    std::string s;
    for (const auto& e : n) s += (s.empty() ? "" : ",") + e.Scalar();
    out[path] = "[" + s + "]";
  } else {
    out[path] = n.Scalar();
  }
}

std::map<std::string, std::string> leaves_of(const std::string& file) {
  std::map<std::string, std::string> out;
  leaves(io::load_yaml_file(file), "", out);
  return out;
}

bool inside(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
}

Eigen::Vector3d vec(const std::vector<double>& v) { return {v[0], v[1], v[2]}; }

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = "/tmp/tg_dvrk_config_test_" + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST_CASE("config/dvrk.yaml loads and names the dvrk backend, with no sim scenario") {
  const config::AppConfig c = config::load_app_config(kDvrk);
  CHECK(c.backend == "dvrk");
  CHECK(c.scenario.empty());
  CHECK(c.ros.base_frame == "PSM1_base");
  CHECK(c.ros.teleop_select == "auto");
}

TEST_CASE(
    "the PSM's start poses in PSM1_base lie inside both workspace boxes and a first step plans") {
  const config::AppConfig c = config::load_app_config(kDvrk);
  for (double z : {-0.10, -0.12}) {
    const Eigen::Vector3d start(0, 0, z);
    CHECK(inside(start, c.servo.limits.workspace_min_m, c.servo.limits.workspace_max_m));
    CHECK(inside(start, vec(c.ros.workspace_min_m), vec(c.ros.workspace_max_m)));
    Pose measured;
    measured.position_m = start;
    EnsembleEstimate action;
    action.translation_mm = Eigen::Vector3d(20, 0, -5);
    action.rotation = Eigen::Matrix3d::Identity();
    const StepPlan plan = plan_step(measured, action, c.servo.limits);
    CHECK((plan.goal.position_m - start).norm() ==
          doctest::Approx(c.servo.limits.max_translation_m));
  }
  // The servo loop's box lies inside the backend's, so the loop never plans a refused goal.
  CHECK(inside(c.servo.limits.workspace_min_m, vec(c.ros.workspace_min_m),
               vec(c.ros.workspace_max_m)));
  CHECK(inside(c.servo.limits.workspace_max_m, vec(c.ros.workspace_min_m),
               vec(c.ros.workspace_max_m)));
}

TEST_CASE("the camera pose and crop box put a tissue 13-15 cm below the RCM inside the crop") {
  const config::AppConfig c = config::load_app_config(kDvrk);
  const auto& b = c.ros.base_from_camera;
  Eigen::Isometry3d base_from_camera = Eigen::Isometry3d::Identity();
  base_from_camera.translation() = Eigen::Vector3d(b[0], b[1], b[2]);
  base_from_camera.linear() =
      Eigen::Quaterniond(b[6], b[3], b[4], b[5]).normalized().toRotationMatrix();
  const Eigen::Vector3d lo = vec(c.servo.cloud.crop_min_m), hi = vec(c.servo.cloud.crop_max_m);
  // The fake dVRK's scene: a slab 38 cm and a table 40 cm in front of the camera.
  for (double depth : {0.38, 0.40}) {
    const Eigen::Vector3d p = base_from_camera * Eigen::Vector3d(0.02, -0.01, depth);
    CHECK(inside(p, lo, hi));
    CHECK(p.z() < -0.12);  // below the tool's start pose
  }
}

TEST_CASE("config/dvrk.yaml's servo steps stay a margin below the PSM's 5 mm tracking limit") {
  const config::AppConfig c = config::load_app_config(kDvrk);
  CHECK(c.ros.max_step_m <= 0.8 * 0.005);
  CHECK_FALSE(hw::ros1::step_settings_problem(c.ros).has_value());
  // The loop's steps beyond the servo step (translation or rotation) go on move_cp.
  CHECK(c.ros.command_topic == "servo_cp");
  CHECK(c.ros.max_step_m < c.servo.limits.max_translation_m);
  CHECK(c.ros.max_step_rad < c.servo.limits.max_rotation_rad);
}

TEST_CASE(
    "config/dvrk.yaml has every setting of config/default.yaml, equal except the dVRK's own") {
  const auto dvrk = leaves_of(kDvrk);
  const auto def = leaves_of(kDefault);
  // What a dVRK needs different from the simulated default (docs/dvrk.md).
  const std::set<std::string> own = {"backend",
                                     "scenario",
                                     "servo.limits.workspace_min_m",
                                     "servo.limits.workspace_max_m",
                                     "servo.cloud.crop_min_m",
                                     "servo.cloud.crop_max_m",
                                     "servo.rate_hz",
                                     "servo.real_time",
                                     "servo.capture.max_return_m",
                                     "ros.base_from_camera",
                                     "ros.workspace_min_m",
                                     "ros.workspace_max_m",
                                     "ros.max_step_m",
                                     "ros.max_step_rad",
                                     "servo.meta_policy.thresholds_file"};
  for (const auto& [key, value] : def) {
    INFO(key);
    REQUIRE(dvrk.count(key) == 1);
    if (own.count(key) == 0) CHECK(dvrk.at(key) == value);
  }
  for (const auto& [key, value] : dvrk) {
    INFO(key);
    CHECK((def.count(key) == 1 || own.count(key) == 1));
  }
}

TEST_CASE(
    "the dvrk backend refuses limits that would fault the arm or refuse goals, before it "
    "connects") {
  loop::BackendOptions o;
  o.goal_file = "/nonexistent/goal.pcd";
  o.grasps_m = {Eigen::Vector3d(0, 0, -0.13)};
  // A servo_cp step of 10 mm would fault a real PSM.
  config::AppConfig c = config::load_app_config(kDefault);
  c.backend = "dvrk";
  c.ros.max_step_m = 0.01;
  CHECK_THROWS_WITH_AS(run::make_backend(c, o), doctest::Contains("tracking limit"), ConfigError);
  c = config::load_app_config(kDvrk);
  c.servo.limits.workspace_max_m.z() = 0.05;  // above the backend's box
  CHECK_THROWS_WITH_AS(run::make_backend(c, o), doctest::Contains("inside ros.workspace"),
                       ConfigError);
}

TEST_CASE(
    "a headless script for the robot names its goal cloud, or captures one; the grasp comes from "
    "it or the script") {
  const auto ok = run::load_headless_script(write_file(
      "ok.yaml",
      "config: config/dvrk.yaml\nbackend: dvrk\ngoal: goal.pcd\ngrasp: [0.01, 0, -0.13]\n"));
  CHECK(ok.backend == "dvrk");
  CHECK(ok.goal == "goal.pcd");
  REQUIRE(ok.grasps_m.size() == 1);
  CHECK(ok.grasps_m[0].z() == doctest::Approx(-0.13));
  CHECK_THROWS_WITH_AS(
      run::load_headless_script(write_file("nogoal.yaml", "backend: dvrk\ngrasp: [0, 0, -0.13]\n")),
      doctest::Contains("goal"), ConfigError);
  // A captured goal carries its grasp point; a plain cloud without --grasp is refused.
  CHECK(run::load_headless_script(write_file("nograsp.yaml", "backend: dvrk\ngoal: g.pcd\n"))
            .grasps_m.empty());
  const std::string plain = "/tmp/tg_dvrk_config_test_plain.pcd";
  cloud::save_cloud_file(plain, Eigen::Matrix3Xf::Zero(3, 10));
  loop::Backend be;
  CHECK_THROWS_WITH_AS(loop::apply_goal_file(be, plain), doctest::Contains("--grasp"), ConfigError);
  loop::apply_goal_file(be, plain, {Eigen::Vector3d(0, 0, -0.13)});
  CHECK(be.goal_file == plain);
  CHECK_FALSE(be.goal_preprocessed);
  const auto cap = run::load_headless_script(
      write_file("capture.yaml", "backend: dvrk\ncapture: {teleop_s: 2, return: surgeon}\n"));
  REQUIRE(cap.capture.has_value());
  CHECK(cap.capture->teleop_s == 2.0);
  CHECK(cap.capture->return_mode == "surgeon");
  CHECK_THROWS_WITH_AS(run::load_headless_script(
                           write_file("both.yaml", "backend: dvrk\ngoal: g.pcd\ncapture: {}\n")),
                       doctest::Contains("exclude"), ConfigError);
  CHECK_THROWS_WITH_AS(run::load_headless_script(
                           write_file("badreturn.yaml", "backend: dvrk\ncapture: {return: fly}\n")),
                       doctest::Contains("return"), ConfigError);
  CHECK_THROWS_WITH_AS(run::load_headless_script(write_file(
                           "badgrasp.yaml", "backend: dvrk\ngoal: g.pcd\ngrasp: [0, 0, 0, 1]\n")),
                       doctest::Contains("grasp"), ConfigError);
}

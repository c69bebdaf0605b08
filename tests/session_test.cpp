// The session's safety invariants, driven through its real loop with a scripted policy
// and an in-memory arm and camera (the unit-test seam; the simulated backend is tested
// end to end by the headless tests).
#include "tissueguard/loop/session.h"

#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>

#include "grid_frame.h"
#include "loop_fakes.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_record.h"

using namespace tissueguard;

namespace {

using namespace tg_loop_fakes;
using tg_test_support::grid_frame;

struct Rig {
  Clock clock;
  FakeArm arm{clock};
  FakeCamera camera{clock};
  ScriptedPolicy* policy{nullptr};
  std::unique_ptr<loop::Session> session;
  std::string dir;

  explicit Rig(const std::string& name, std::function<void(ScriptedPolicy&)> setup = {},
               std::function<void(loop::ServoSettings&)> tune = {},
               std::function<void(loop::Backend&, Clock&)> wire = {}) {
    loop::ServoSettings cfg;
    cfg.cloud.remove_table_plane = false;
    cfg.cloud.min_valid_points = 100;
    cfg.max_steps = 6;
    cfg.termination_mm = 0.5;
    if (tune) tune(cfg);
    loop::Backend be;
    be.kind = "fake";
    be.fast = true;
    be.simulated = true;
    be.arm = &arm;
    be.camera = &camera;
    be.clock = &clock;
    be.goal = grid_frame(0.5, 0);
    be.grasps_m = {Eigen::Vector3d(0, 0, 0.02)};
    if (wire) wire(be, clock);
    auto p = std::make_unique<ScriptedPolicy>();
    policy = p.get();
    if (setup) setup(*p);
    dir = "/tmp/tg_session_test_" + name;
    std::filesystem::remove_all(dir);
    loop::SessionOptions so;
    so.run_dir = dir;
    so.scenario_name = name;
    session = std::make_unique<loop::Session>(cfg, std::move(be), std::move(p), so);
  }
  void run(int ticks) {
    for (int i = 0; i < ticks && session->tick(); ++i) {
    }
  }
};

}  // namespace

TEST_CASE("a falling variance lets the robot servo until the step limit") {
  Rig r("healthy");
  r.run(20);
  CHECK(r.session->state() == SupervisorState::kDone);
  CHECK(r.arm.motions.size() == 6);  // max_steps
  // Each command is the measured pose plus the ensemble mean (3 mm along x).
  CHECK(r.arm.motions.back().goal.position_m.x() == doctest::Approx(0.018));
}

TEST_CASE("a rising variance at t = 1 requests the surgeon and nothing moves afterwards") {
  Rig r("request", [](ScriptedPolicy& p) { p.spread = [](int call) { return 1.0 + call; }; });
  r.run(10);
  CHECK(r.session->state() == SupervisorState::kRequested);
  // t = 0 commanded one step; the decision at t = 1 requested: no further motion.
  CHECK(r.arm.motions.size() == 1);
  CHECK(r.arm.holds > 0);
  CHECK_FALSE(r.arm.teleop);
}

TEST_CASE("teleoperation starts only after the surgeon acknowledges") {
  Rig r("ack", [](ScriptedPolicy& p) { p.spread = [](int call) { return 1.0 + call; }; });
  r.run(5);
  REQUIRE(r.session->state() == SupervisorState::kRequested);
  CHECK_FALSE(r.arm.teleop);
  r.session->acknowledge();
  r.run(1);
  CHECK(r.session->state() == SupervisorState::kTeleop);
  CHECK(r.arm.teleop);
  const auto before = r.arm.motions.size();
  r.session->jog(Eigen::Vector3d(0, 0, 0.002), Eigen::Vector3d::Zero());
  r.run(1);
  CHECK(r.arm.motions.size() == before + 1);  // the surgeon's jog, not the policy
}

TEST_CASE("hand-back returns to autonomy and restarts u(t) and the first-step progress at t = 0") {
  Rig r("handback", [](ScriptedPolicy& p) {
    p.spread = [](int call) { return call < 3 ? 1.0 + call : 4.0 / call; };
  });
  r.run(5);
  REQUIRE(r.session->state() == SupervisorState::kRequested);
  // The same 3 mm prediction after a 3 mm step: |p-hat| did not fall at all.
  CHECK(r.session->snapshot().progress1 == doctest::Approx(0.0));
  r.session->acknowledge();
  r.run(1);
  r.session->hand_back();
  r.run(1);
  CHECK(r.session->state() == SupervisorState::kAutonomous);
  auto snap = r.session->snapshot();
  CHECK(snap.var_position_mm2.size() == 1);  // a fresh series: only the new t = 0
  CHECK(snap.slope_position_mm2.empty());
  CHECK(std::isnan(snap.progress1));
}

TEST_CASE("a silent camera holds the arm with the reason") {
  Rig r("silent");
  r.run(2);
  r.camera.silent = true;
  r.clock.t += 1.0;
  const auto before = r.arm.motions.size();
  r.run(3);
  CHECK(r.session->state() == SupervisorState::kHold);
  CHECK(r.session->snapshot().state_reason.find("camera stale") != std::string::npos);
  CHECK(r.arm.motions.size() == before);
}

TEST_CASE("a frozen frame is never decided on twice") {
  Rig r("frozen");
  r.run(2);
  r.camera.frozen = true;
  const auto before = r.arm.motions.size();
  r.run(3);
  CHECK(r.session->state() == SupervisorState::kHold);
  CHECK(r.session->snapshot().state_reason.find("frozen") != std::string::npos);
  CHECK(r.arm.motions.size() == before);
}

TEST_CASE("a late frame beyond the age limit is stale") {
  Rig r("late");
  r.camera.lag = 2.0;
  r.run(3);
  CHECK(r.session->state() == SupervisorState::kHold);
  CHECK(r.arm.motions.empty());
}

TEST_CASE("a member returning NaN holds the arm") {
  Rig r("nan", [](ScriptedPolicy& p) { p.nan_member = true; });
  r.run(3);
  CHECK(r.session->state() == SupervisorState::kHold);
  CHECK(r.session->snapshot().state_reason.find("policy output rejected") != std::string::npos);
  CHECK(r.arm.motions.empty());
}

TEST_CASE("a cloud of NaN points holds the arm instead of guessing") {
  Rig r("nancloud");
  r.camera.nan_cloud = true;
  r.run(3);
  CHECK(r.session->state() == SupervisorState::kHold);
  CHECK(r.session->snapshot().state_reason.find("bad camera cloud") != std::string::npos);
  CHECK(r.arm.motions.empty());
}

TEST_CASE("an arm fault and a lost heartbeat hold the arm") {
  Rig a("armfault");
  a.run(1);
  a.arm.fault = true;
  a.run(2);
  CHECK(a.session->state() == SupervisorState::kHold);
  CHECK(a.session->snapshot().state_reason.find("FAULT") != std::string::npos);
  Rig b("heartbeat");
  b.run(1);
  b.arm.frozen = true;
  b.clock.t += 2.0;
  const auto before = b.arm.motions.size();
  b.run(2);
  CHECK(b.session->state() == SupervisorState::kHold);
  CHECK(b.session->snapshot().state_reason.find("heartbeat") != std::string::npos);
  CHECK(b.arm.motions.size() == before);
}

TEST_CASE("an arm that reports no orientation (a non-unit quaternion) is held, not servoed") {
  for (const Eigen::Vector4d& q : {Eigen::Vector4d(0, 0, 0, 0), Eigen::Vector4d(5, 0, 0, 0)}) {
    Rig r("quaternion");
    r.run(1);
    const auto before = r.arm.motions.size();
    r.arm.orientation_xyzw = q;
    r.run(2);
    INFO(q.transpose());
    CHECK(r.session->state() == SupervisorState::kHold);
    CHECK(r.session->snapshot().state_reason.find("not a unit quaternion") != std::string::npos);
    CHECK(r.arm.motions.size() == before);
  }
}

TEST_CASE("with presence required, resume counts only while the operator is present, e-stop always") {
  Rig r("resume_presence", {}, [](loop::ServoSettings& s) { s.surgeon.presence_required = true; });
  r.run(1);
  r.session->set_operator_present(false);
  r.session->estop();
  r.run(2);
  REQUIRE(r.session->state() == SupervisorState::kHold);  // the e-stop counts, present or not
  r.session->resume();
  r.run(2);
  CHECK(r.session->state() == SupervisorState::kHold);
  const auto before = r.arm.motions.size();
  r.run(2);
  CHECK(r.arm.motions.size() == before);
  r.session->set_operator_present(true);
  r.session->resume();
  r.run(1);
  CHECK(r.session->state() == SupervisorState::kAutonomous);
  const auto lines = io::read_episode_record(r.dir + "/episode.jsonl");
  int refused = 0, accepted = 0;
  for (const auto& l : lines)
    if (l.value("kind", "") == "surgeon_input" && l.value("action", "") == "resume")
      (l.value("accepted", false) ? accepted : refused)++;
  CHECK(refused == 1);
  CHECK(accepted == 1);
}

TEST_CASE("the e-stop holds and resume needs the surgeon") {
  Rig r("estop");
  r.run(1);
  r.session->estop();
  r.run(3);
  CHECK(r.session->state() == SupervisorState::kHold);
  const auto before = r.arm.motions.size();
  r.run(3);
  CHECK(r.arm.motions.size() == before);
  r.session->resume();
  r.run(1);
  CHECK(r.session->state() == SupervisorState::kAutonomous);
}

TEST_CASE("convergence ends the episode with a summary line in the record") {
  Rig r("converge", [](ScriptedPolicy& p) { p.action_mm = {0.1, 0, 0}; });
  r.run(5);
  CHECK(r.session->state() == SupervisorState::kDone);
  CHECK(r.arm.motions.empty());
  auto lines = io::read_episode_record(r.session->record_path());
  REQUIRE(lines.size() >= 3);
  CHECK(lines.front()["kind"] == "header");
  CHECK(lines.back()["kind"] == "summary");
  CHECK(lines.back()["summary"]["final_state"] == "DONE");
}

TEST_CASE("every step line records members, aggregates, slopes, decision and command") {
  Rig r("record");
  r.run(3);
  auto lines = io::read_episode_record(r.session->record_path());
  int steps = 0;
  for (const auto& l : lines) {
    if (l["kind"] != "step") continue;
    ++steps;
    CHECK(l["members"].size() == 3);
    CHECK(l.contains("var_p_mm2"));
    CHECK(l.contains("u_p_mm2"));
    CHECK(l["decision"].contains("reason"));
    CHECK(l["command"]["kind"] == "servo");
  }
  CHECK(steps == 3);
}

TEST_CASE(
    "a final view that is the goal view measures zero, below the camera's floor, and is on "
    "record") {
  // The fake camera shows the goal's grid at every frame; a second capture of the goal is the
  // grid shaken by 0.5 mm, so the floor of the measure is above zero.
  Rig r("floor", {}, {}, [](loop::Backend& be, Clock& world) {
    be.sim = &world;
    world.again = [] {
      CameraFrame f = grid_frame(0.5, 0);
      for (Eigen::Index i = 0; i < f.points_m.cols(); ++i)
        f.points_m(2, i) += (i % 2 ? 5e-4f : -5e-4f);
      return f;
    };
    world.node_mm = 0.25;
  });
  r.run(20);
  REQUIRE(r.session->state() == SupervisorState::kDone);
  auto lines = io::read_episode_record(r.session->record_path());
  const auto& s = lines.back()["summary"];
  CHECK(s["final_distance_mm"].get<double>() == doctest::Approx(0.0));
  CHECK(s["final_distance_sampled_mm"].get<double>() == doctest::Approx(0.0));
  CHECK(s["camera_floor_mm"].get<double>() > 0.4);
  CHECK(s["final_distance_mm"].get<double>() < s["camera_floor_mm"].get<double>());
  CHECK(s["final_node_distance_mm"].get<double>() == doctest::Approx(0.25));
  CHECK(s["success"] == true);
  // The judged view is a frame of its own on record, after the last step.
  bool found = false;
  for (const auto& l : lines)
    if (l["kind"] == "final_frame") {
      found = true;
      CHECK(l["frame_index"] == s["final_frame_index"]);
      CHECK(l["frame_index"].get<long>() == 7);  // goal 0, six decision frames 1-6, then this
    }
  CHECK(found);
}

TEST_CASE("success is judged on every kept point, not on a sample of them") {
  // A final view shifted by 2 mm along z from the goal grid: every point is 2 mm away.
  Rig r("full_resolution", {}, [](loop::ServoSettings& c) { c.success_chamfer_mm = 1.5; });
  r.run(3);
  r.camera.shift_z_m = 0.002;
  r.run(20);
  REQUIRE(r.session->state() == SupervisorState::kDone);
  const auto lines = io::read_episode_record(r.session->record_path());
  const auto& s = lines.back()["summary"];
  CHECK(s["final_distance_mm"].get<double>() == doctest::Approx(2.0).epsilon(0.01));
  CHECK(s["success"] == false);
}

TEST_CASE("while the screen cannot show the state, autonomy commands nothing") {
  Rig r("screen_hold");
  r.session->set_screen_hold(true);
  r.run(10);
  CHECK(r.arm.motions.empty());
  CHECK(r.session->state() == SupervisorState::kAutonomous);
  CHECK(r.session->snapshot().screen_hold);
  r.session->set_screen_hold(false);
  r.run(2);
  CHECK(r.arm.motions.size() == 2);
}

namespace {
// A simulated tissue that tears at the `at`-th settling of the world.
std::function<void(loop::Backend&, Clock&)> tears_at_settle(int at) {
  return [at](loop::Backend& be, Clock& world) {
    be.sim = &world;
    world.tear_at = at;
  };
}
}  // namespace

TEST_CASE("a tear under the policy is recorded with its step and fails the trial") {
  Rig r("torn_autonomous", {}, {}, tears_at_settle(3));
  r.run(20);
  REQUIRE(r.session->state() == SupervisorState::kDone);
  const auto s = io::summary_from_json(
      io::read_episode_record(r.session->record_path()).back()["summary"], "record");
  CHECK(s.tissue_torn);
  REQUIRE(s.tissue_torn_at_step.has_value());
  // The third motion (commanded at t = 2) tears it: the step count is 3 when it is seen,
  // as for every event after a motion.
  CHECK(*s.tissue_torn_at_step == 3);
  CHECK(s.tissue_torn_while == "AUTONOMOUS");
  REQUIRE(s.success.has_value());
  CHECK_FALSE(*s.success);
}

TEST_CASE("a tear under the surgeon's hands is put down to teleoperation") {
  Rig r(
      "torn_teleop", [](ScriptedPolicy& p) { p.spread = [](int call) { return 1.0 + call; }; }, {},
      tears_at_settle(2));
  r.run(5);
  REQUIRE(r.session->state() == SupervisorState::kRequested);
  r.session->acknowledge();
  r.run(1);
  REQUIRE(r.session->state() == SupervisorState::kTeleop);
  r.session->jog(Eigen::Vector3d(0, 0, 0.002), Eigen::Vector3d::Zero());
  r.run(1);
  const io::EpisodeSummary s = r.session->summary();
  CHECK(s.tissue_torn_at_step == 1);
  CHECK(s.tissue_torn_while == "TELEOP");
}

TEST_CASE("a tissue that never tears leaves no tear on record") {
  Rig r("not_torn", {}, {}, tears_at_settle(1000));
  r.run(20);
  const auto j = io::read_episode_record(r.session->record_path()).back()["summary"];
  CHECK(j["tissue_torn"] == false);
  CHECK(j["tissue_torn_at_step"].is_null());
  CHECK_FALSE(io::summary_from_json(j, "record").tissue_torn_at_step.has_value());
}

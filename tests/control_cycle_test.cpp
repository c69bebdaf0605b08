// The control cycle on its own: each cycle's typed result (commanded, refused with the
// arm's reason, requested, held, idle) against an in-memory arm, camera and record.
#include "tissueguard/loop/control_cycle.h"

#include <doctest/doctest.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "loop_fakes.h"
#include "tissueguard/cloud/preprocess.h"
#include "tissueguard/loop/session.h"

using namespace tissueguard;
using namespace tg_loop_fakes;
using loop::CycleAction;
using loop::CycleResult;

namespace {

// The record in memory: every line, and a write that can be made to fail.
class MemoryRecord : public loop::CycleRecord {
 public:
  std::optional<std::string> write(const nlohmann::json& line) override {
    if (fail) return std::string("disk full");
    lines.push_back(line);
    return std::nullopt;
  }
  std::optional<std::string> write_step(const io::StepRecord& line) override {
    return write(io::to_json(line));
  }
  long append_frame(const CameraFrame&, std::optional<std::string>&) override { return frames++; }
  std::vector<nlohmann::json> of_kind(const std::string& kind) const {
    std::vector<nlohmann::json> out;
    for (const auto& l : lines)
      if (l.value("kind", "") == kind) out.push_back(l);
    return out;
  }
  std::vector<nlohmann::json> lines;
  long frames{1};
  bool fail{false};
};

struct CycleRig {
  Clock clock;
  FakeArm arm{clock};
  FakeCamera camera{clock};
  ScriptedPolicy policy;
  loop::ServoSettings servo;
  loop::Backend be;
  MemoryRecord record;
  loop::CycleObserver observer;  // sees nothing: the cycle's result is what is checked
  Eigen::Matrix3Xf goal;
  std::unique_ptr<loop::ControlCycle> cycle;

  CycleRig() {
    servo.cloud.remove_table_plane = false;
    servo.cloud.min_valid_points = 100;
    servo.max_steps = 6;
    servo.termination_mm = 0.5;
    be.kind = "fake";
    be.fast = true;
    be.simulated = true;
    be.arm = &arm;
    be.camera = &camera;
    be.clock = &clock;
    be.grasps_m = {Eigen::Vector3d(0, 0, 0.02)};
    goal = cloud::filter_frame(tg_test_support::grid_frame(0.5, 0),
                               loop::preprocess_options(servo.cloud));
    cycle = std::make_unique<loop::ControlCycle>(servo, be, policy, goal, record, observer);
  }
  CycleResult run(bool hold_autonomy = false) {
    cycle->start_tick();
    return cycle->run(hold_autonomy);
  }
};

}  // namespace

TEST_CASE("a step the policy decides is sent and comes back commanded, with the command") {
  CycleRig r;
  const CycleResult c = r.run();
  CHECK(c.action == CycleAction::kCommanded);
  CHECK(c.decided);
  REQUIRE(c.command.has_value());
  CHECK(c.command->kind == hw::CommandKind::kServo);
  REQUIRE(r.arm.motions.size() == 1);
  CHECK(r.arm.motions[0].goal.position_m.x() == doctest::Approx(c.command->goal.position_m.x()));
  CHECK(c.step == 1);
  CHECK(c.state == SupervisorState::kAutonomous);
  CHECK(r.record.of_kind("step").size() == 1);
}

TEST_CASE("a step the arm refuses comes back refused with the arm's reason and holds the arm") {
  CycleRig r;
  r.arm.refuse = "goal outside the workspace box";
  const CycleResult c = r.run();
  CHECK(c.action == CycleAction::kRefused);
  CHECK(c.reason == "arm FAKE refused servo: goal outside the workspace box (nothing was sent)");
  REQUIRE(c.command.has_value());  // what was not sent
  CHECK(r.arm.motions.empty());
  CHECK(c.step == 0);
  CHECK(c.state == SupervisorState::kHold);
  // On record: the step (recorded before it was sent), then what became of it.
  const auto not_sent = r.record.of_kind("not_sent");
  REQUIRE(not_sent.size() == 1);
  CHECK(not_sent[0]["command"] == "servo");
  CHECK(not_sent[0]["reason"] == "goal outside the workspace box");
  CHECK(r.record.of_kind("transition").back()["to"] == "HOLD");
}

TEST_CASE("a rising variance comes back requested with the meta-policy's reason") {
  CycleRig r;
  r.policy.spread = [](int call) { return 1.0 + call; };
  CHECK(r.run().action == CycleAction::kCommanded);  // t = 0 is never checked
  const CycleResult c = r.run();
  CHECK(c.action == CycleAction::kRequested);
  CHECK(c.decided);
  CHECK_FALSE(c.command.has_value());
  CHECK(c.reason.find("meta-policy") != std::string::npos);
  CHECK(c.state == SupervisorState::kRequested);
  CHECK(r.arm.motions.size() == 1);
  // Asked and not answered: the next cycles hold and ask again.
  const CycleResult again = r.run();
  CHECK(again.action == CycleAction::kRequested);
  CHECK_FALSE(again.decided);
  CHECK(r.arm.motions.size() == 1);
}

TEST_CASE("a silent camera comes back held with the frame gate's reason, and so do later cycles") {
  CycleRig r;
  r.camera.silent = true;
  const CycleResult c = r.run();
  CHECK(c.action == CycleAction::kHeld);
  CHECK_FALSE(c.decided);
  CHECK(c.reason.find("camera") != std::string::npos);
  CHECK(c.state == SupervisorState::kHold);
  const int holds = r.arm.holds;
  const CycleResult later = r.run();
  CHECK(later.action == CycleAction::kHeld);
  CHECK(later.reason == r.cycle->supervisor().reason());
  CHECK(r.arm.holds > holds);
  CHECK(r.arm.motions.empty());
}

TEST_CASE("a record that cannot be written holds the arm before the step is sent") {
  CycleRig r;
  r.record.fail = true;
  const CycleResult c = r.run();
  CHECK(c.action == CycleAction::kHeld);
  CHECK(c.state == SupervisorState::kHold);
  CHECK(r.arm.motions.empty());
  CHECK(r.cycle->supervisor().reason().find("episode record failed: disk full") !=
        std::string::npos);
}

TEST_CASE("while autonomy is held the cycle sends nothing and comes back idle") {
  CycleRig r;
  const CycleResult c = r.run(true);
  CHECK(c.action == CycleAction::kIdle);
  CHECK_FALSE(c.decided);
  CHECK(r.arm.motions.empty());
  CHECK(r.record.lines.empty());
  CHECK(r.run().action == CycleAction::kCommanded);
}

TEST_CASE(
    "in real time a decision waits for a frame taken settle_s after the arm came to rest, and "
    "an arm that never comes to rest is a fault") {
  CycleRig r;
  r.be.fast = false;  // the world and the camera run on their own
  r.servo.settle_s = 0.2;
  r.servo.rest_timeout_s = 2.0;
  auto tick = [&](double rested_s_before_frame) {
    r.cycle->start_tick();  // one period of the world
    if (rested_s_before_frame >= 0) r.arm.rest_since_s = r.clock.t - rested_s_before_frame;
    r.camera.trigger();  // the newest frame, taken now
    return r.cycle->run(false);
  };
  // At rest long before the first frame: decided and sent.
  CHECK(tick(5.0).action == CycleAction::kCommanded);
  REQUIRE(r.arm.motions.size() == 1);
  // The step's move still runs: no decision on a frame of it.
  r.arm.busy = true;
  CycleResult c = tick(-1);
  CHECK(c.action == CycleAction::kIdle);
  CHECK_FALSE(c.decided);
  CHECK(c.reason.find("move is still running") != std::string::npos);
  // Arrived, but the frame is 0.1 s after the arm stopped: the tissue still settles.
  r.arm.busy = false;
  c = tick(0.1);
  CHECK(c.action == CycleAction::kIdle);
  CHECK(c.reason.find("came to rest") != std::string::npos);
  CHECK(r.arm.motions.size() == 1);
  CHECK(c.state == SupervisorState::kAutonomous);
  // A frame 0.25 s after: decided on, the next step sent.
  c = tick(0.25);
  CHECK(c.action == CycleAction::kCommanded);
  CHECK(c.decided);
  CHECK(r.arm.motions.size() == 2);
  CHECK(r.record.of_kind("step").size() == 2);  // the waits decided nothing and logged no step
  // A move that never ends: a fault after rest_timeout_s, the arm held.
  r.arm.busy = true;
  for (int k = 0; k < 8 && c.state == SupervisorState::kAutonomous; ++k) c = tick(-1);
  CHECK(c.state == SupervisorState::kHold);
  CHECK(c.reason.find("not at rest") != std::string::npos);
  CHECK(r.arm.motions.size() == 2);
}

TEST_CASE("fast mode never waits for rest: the world settles inside the cycle") {
  CycleRig r;
  r.arm.busy = true;  // a simulated arm is done by the time the world has settled
  CHECK(r.run().action == CycleAction::kCommanded);
}

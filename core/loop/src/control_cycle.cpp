#include "tissueguard/loop/control_cycle.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <utility>

#include "tissueguard/core/frame_gate.h"
#include "tissueguard/core/servo_step.h"

namespace tissueguard::loop {

using nlohmann::json;
using S = SupervisorState;
using E = SupervisorEvent;

const char* to_string(CycleAction a) {
  switch (a) {
    case CycleAction::kCommanded:
      return "commanded";
    case CycleAction::kRefused:
      return "refused";
    case CycleAction::kRequested:
      return "requested";
    case CycleAction::kHeld:
      return "held";
    case CycleAction::kTeleop:
      return "teleop";
    case CycleAction::kIdle:
      return "idle";
  }
  return "unknown";
}

namespace {

/// The record's step line for a decided outcome (the caller fills in the step, the state
/// and the command).
io::StepRecord step_record(const StepOutcome& o, const CameraFrame& frame, double read_at_s,
                           double age_s, long frame_index, double latency_ms,
                           const Pose& measured) {
  io::StepRecord r;
  r.time_s = read_at_s;
  r.t = o.t;
  r.frame_age_s = age_s;
  r.frame_sequence = frame.sequence;
  r.frame_index = frame_index;
  r.frame_stamp_s = frame.stamp_s;
  const auto& p = o.preprocess;
  r.points = {p.input_points,         p.finite_points,    p.cropped_points,
              p.table_points_removed, p.outliers_removed, p.kept_points};
  r.members = o.policy.members;
  r.p_hat_mm = o.estimate.translation_mm;
  r.r_hat = o.estimate.rotation;
  r.var_p_mm2 = o.estimate.var_position_mm2;
  r.var_r_rad = o.estimate.var_rotation_rad;
  if (o.slope) {
    r.u_p_mm2 = o.slope->position_mm2;
    r.u_r_rad = o.slope->rotation_rad;
  }
  r.checked = o.decision.checked;
  r.request = o.decision.request;
  r.reason = o.decision.reason;
  const auto& t = o.policy.timings;
  r.timings_ms = {p.elapsed_ms, t.geometry_ms, t.encoder_ms, t.head_ms, t.total_ms, latency_ms};
  r.measured = measured;
  r.grasps_m = o.grasps_m;
  return r;
}

}  // namespace

// A fresh frame, checked and logged, ready for the pipeline.
struct ControlCycle::Sensed {
  CameraFrame frame;
  double read_at_s{0};
  double age_s{0};
  long frame_index{-1};
  std::chrono::steady_clock::time_point t0;
};

ControlCycle::ControlCycle(const ServoSettings& settings, Backend& backend, Policy& policy,
                           const Eigen::Matrix3Xf& goal_full, CycleRecord& record,
                           CycleObserver& observer)
    : servo_(settings), be_(backend), record_(record), obs_(observer) {
  pipeline_ = std::make_unique<StepPipeline>(policy, servo_, goal_full);
}

ControlCycle::~ControlCycle() = default;

const Eigen::Matrix3Xf& ControlCycle::goal_sample() const { return pipeline_->goal_sample(); }

void ControlCycle::set_last_view(Eigen::Matrix3Xf full, Eigen::Matrix3Xf sampled) {
  last_full_ = std::move(full);
  last_cloud_ = std::move(sampled);
}

// How the world advances. Fast mode: only through the loop (a frame is taken on demand,
// the tissue settles after each motion, an idle tick runs one period). Real time: the
// world runs one period per tick and the camera streams on its own.
void ControlCycle::start_tick() {
  if (!be_.fast && be_.clock) be_.clock->advance(1.0 / servo_.rate_hz);
  obs_.on_world_advanced();
}

void ControlCycle::world_before_sensing() {
  if (be_.fast && be_.camera) be_.camera->trigger();
}

void ControlCycle::world_after_motion() {
  if (be_.fast && be_.clock) be_.clock->settle(10.0);
  obs_.on_world_advanced();
}

void ControlCycle::world_idle() {
  if (be_.fast && be_.clock) be_.clock->advance(1.0 / servo_.rate_hz);
  obs_.on_world_advanced();
}

bool ControlCycle::write(const json& line) {
  if (auto failure = record_.write(line)) {
    transition(E::kFault, "episode record failed: " + *failure);
    return false;
  }
  return true;
}

bool ControlCycle::write_step(const io::StepRecord& line) {
  if (auto failure = record_.write_step(line)) {
    transition(E::kFault, "episode record failed: " + *failure);
    return false;
  }
  return true;
}

bool ControlCycle::transition(E ev, const std::string& reason) {
  const S from = sup_.state();
  if (!sup_.handle(ev, now(), step_, reason)) return false;
  const S to = sup_.state();
  event(std::string(to_string(from)) + " -> " + to_string(to) + ": " + reason);
  obs_.on_transition({from, to, ev, reason, step_, now()});
  write({{"kind", "transition"},
         {"time_s", now()},
         {"step", step_},
         {"from", to_string(from)},
         {"to", to_string(to)},
         {"event", to_string(ev)},
         {"reason", reason}});
  if (to == S::kRequested || to == S::kHold || to == S::kDone) hold_arm();
  return true;
}

void ControlCycle::hold_arm() {
  autonomous_motion_ = false;
  if (!be_.arm) return;
  const hw::CommandResult r = be_.arm->send({hw::CommandKind::kHold, be_.arm->state().measured});
  if (!r.was_sent()) event("hold failed: " + r.reason);
}

void ControlCycle::engage_teleop(hw::Teleop* keyboard, bool keyboard_teleop) {
  teleop_ = (keyboard_teleop && be_.simulated) ? keyboard : be_.surgeon;
  if (!teleop_) teleop_ = keyboard;
  teleop_engaged_ = false;
  teleop_requested_at_ = now();
}

bool ControlCycle::release_teleop() {
  // The backend may still be taking the arm back (dVRK: waiting for the teleop to stop
  // following).
  if (be_.arm && !be_.arm->set_teleop(false)) return false;
  teleop_engaged_ = false;
  return true;
}

bool ControlCycle::delegate_to_simulated_surgeon() {
  if (!be_.surgeon) return false;
  teleop_ = be_.surgeon;
  return true;
}

/// Arm health: returns a reason when the arm may not be used, in words that say what the
/// surgeon can do about it.
std::optional<std::string> ControlCycle::arm_fault(const hw::ArmState& a) const {
  const std::string arm = be_.arm->name();
  if (!a.connected)
    return "arm " + arm + " disconnected: no arm state within the timeout (check that the " +
           (be_.kind == "dvrk"
                ? std::string("dVRK console is running and this PC reaches its ROS master")
                : std::string("arm backend is running")) +
           ", then press r to resume)";
  if (a.operating == hw::OperatingState::kFault)
    return "arm " + arm + " in FAULT" + (a.error.empty() ? "" : ": " + a.error);
  // A not-ready arm ignores every motion command: hold and say so, rather than count steps
  // that never move it.
  if (a.operating == hw::OperatingState::kDisabled)
    return std::string("arm not ready: DISABLED (enable it on the dVRK console); then press r");
  if (a.operating == hw::OperatingState::kPaused)
    return std::string("arm not ready: PAUSED (resume it on the dVRK console); then press r");
  if (!a.homed)
    return std::string("arm not ready: not homed (home it on the dVRK console); then press r");
  if (!(a.stamp_s > 0)) return std::string("arm state has a zero stamp (invalid)");
  if (now() - a.stamp_s > servo_.arm_heartbeat_s) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "arm heartbeat lost: state %.2f s old (limit %.2f s)",
                  now() - a.stamp_s, servo_.arm_heartbeat_s);
    return std::string(buf);
  }
  if (!a.measured.finite()) return std::string("arm pose is not finite");
  if (!a.measured.valid())
    return "arm orientation is not a unit quaternion (norm " +
           std::to_string(a.measured.orientation.norm()) + ")";
  if (sup_.state() == S::kAutonomous && a.teleop_following)
    return "the console's teleop is following " + arm +
           " (the surgeon drives it): autonomy sends nothing; disable teleop on the dVRK "
           "console, then press r to resume";
  return std::nullopt;
}

CycleResult ControlCycle::held(const std::string& why) {
  CycleResult r;
  r.action = CycleAction::kHeld;
  r.reason = why;
  return r;
}

CycleResult ControlCycle::run(bool hold_autonomy) {
  be_.arm->read();
  const hw::ArmState a = be_.arm->state();
  if (auto fault = arm_fault(a); fault && sup_.state() != S::kHold && sup_.state() != S::kDone)
    transition(E::kFault, *fault);
  left_arm_cycle();
  CycleResult r;
  switch (sup_.state()) {
    case S::kAutonomous:
      if (hold_autonomy) {
        world_idle();
        r.reason = "autonomy held (paused or the screen cannot show the state)";
        break;
      }
      r = autonomous_step(a);
      break;
    case S::kTeleop:
      r = teleop_cycle(a);
      break;
    case S::kRequested:
    case S::kHold:
      hold_arm();
      world_idle();
      r = held(sup_.reason());
      if (sup_.state() == S::kRequested) r.action = CycleAction::kRequested;
      break;
    case S::kDone:
      r.reason = sup_.reason();
      break;
  }
  r.state = sup_.state();
  r.step = step_;
  r.arm = a;
  return r;
}

// A fresh frame, checked against the frame gate and logged; nothing (and the cycle's
// result filled in) on a fault, which is then already in HOLD.
std::optional<ControlCycle::Sensed> ControlCycle::sense(CycleResult& r,
                                                        const hw::ArmState& arm_state) {
  Sensed s;
  s.t0 = std::chrono::steady_clock::now();
  world_before_sensing();
  if (be_.camera) be_.camera->read();
  auto frame = be_.camera ? be_.camera->latest() : std::nullopt;
  s.read_at_s = now();
  const FrameVerdict verdict =
      check_frame(frame ? &*frame : nullptr, s.read_at_s, servo_.max_frame_age_s,
                  {last_sequence_, last_frame_stamp_});
  if (!verdict.ok) {
    transition(E::kFault, verdict.reason);
    r = held(verdict.reason);
    return std::nullopt;
  }
  // Real time: the step before may still be running, or the tissue still moving after it; a
  // decision on such a frame plans from a state that is not the one the arm will start from.
  if (!be_.fast) {
    if (auto why = not_at_rest(arm_state, frame->stamp_s)) {
      if (rest_wait_since_s_ < 0) rest_wait_since_s_ = s.read_at_s;
      const double waited_s = s.read_at_s - rest_wait_since_s_;
      if (waited_s > servo_.rest_timeout_s) {
        char buf[96];
        std::snprintf(buf, sizeof buf, " for %.1f s (limit %.1f s)", waited_s,
                      servo_.rest_timeout_s);
        const std::string reason = "not at rest: " + *why + buf;
        transition(E::kFault, reason);
        r = held(reason);
        return std::nullopt;
      }
      if (!rest_wait_reported_) {
        event("step " + std::to_string(step_) + " waits: " + *why);
        rest_wait_reported_ = true;
      }
      world_idle();
      r.action = CycleAction::kIdle;
      r.reason = "waiting: " + *why;
      return std::nullopt;
    }
    rest_wait_since_s_ = -1;
    rest_wait_reported_ = false;
  }
  s.age_s = verdict.age_s;
  s.frame = std::move(*frame);
  std::optional<std::string> failure;
  s.frame_index = record_.append_frame(s.frame, failure);
  if (failure) {
    transition(E::kFault, "frame log failed: " + *failure);
    r = held("frame log failed: " + *failure);
    return std::nullopt;
  }
  return s;
}

/// Why a frame at `frame_stamp_s` may not be decided on yet: an arm's move still running, or
/// the frame taken before every arm had rested servo.settle_s; nothing when it may. A backend
/// that cannot say when its arm came to rest (0) is taken at its busy flag.
std::optional<std::string> ControlCycle::not_at_rest(const hw::ArmState& a,
                                                     double frame_stamp_s) const {
  auto check = [&](const hw::ArmState& st, const std::string& name) -> std::optional<std::string> {
    if (st.busy) return "arm " + name + "'s move is still running";
    if (st.at_rest_since_s > 0 && frame_stamp_s < st.at_rest_since_s + servo_.settle_s) {
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "the newest frame is %.2f s after arm %s came to rest (the tissue settles "
                    "for %.2f s)",
                    frame_stamp_s - st.at_rest_since_s, name.c_str(), servo_.settle_s);
      return std::string(buf);
    }
    return std::nullopt;
  };
  if (auto why = check(a, be_.arm->name())) return why;
  if (be_.second_arm) return check(be_.second_arm->state(), be_.second_arm->name());
  return std::nullopt;
}

/// Sense and decide on a fresh frame, then act on the decision.
CycleResult ControlCycle::autonomous_step(const hw::ArmState& arm_state) {
  if (sup_.needs_rearm()) {
    slopes_.reset();
    sup_.rearmed();
    event("meta-policy re-armed: u(t) restarts at t = 0 on the next frame");
  }
  CycleResult r;
  std::optional<Sensed> s = sense(r, arm_state);
  if (!s) return r;
  StepOutcome o = pipeline_->run(s->frame, be_.current_grasps_m(), arm_state.measured, slopes_);
  // The clouds are taken, not copied: the outcome's own are not read again.
  if (o.view_m.cols() > 0) last_full_ = std::move(o.view_m);
  if (o.sampled_m.cols() > 0) last_cloud_ = std::move(o.sampled_m);
  if (!o.decided) {
    transition(E::kFault, o.reason);
    return held(o.reason);
  }
  const double decided_at = now();
  const double latency_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - s->t0).count();
  last_sequence_ = s->frame.sequence;
  last_frame_stamp_ = s->frame.stamp_s;
  io::StepRecord line = step_record(o, s->frame, s->read_at_s, s->age_s, s->frame_index, latency_ms,
                                    arm_state.measured);
  line.step = step_;
  line.state = to_string(sup_.state());
  line.view_distance_mm = o.view_distance_mm;
  // Ground truth beside the decision, for the study of when a failure became irreversible;
  // nothing here reads it.
  if (be_.sim && be_.probe_knows_goal) line.node_distance_mm = be_.sim->node_distance_mm();
  obs_.on_decision(o, slopes_, s->age_s, latency_ms);
  if (o.decision.checked) event(o.decision.reason);
  r = act(o, *s, line, decided_at);
  r.decided = true;
  return r;
}

// The decision's consequence: ask, stop, hold, or command the step.
CycleResult ControlCycle::act(const StepOutcome& o, const Sensed& s, io::StepRecord& line,
                              double decided_at) {
  switch (o.action) {
    case StepAction::kRequest: {
      line.command.kind = "hold";
      write_step(line);
      transition(E::kRequest, o.reason);
      CycleResult r = held(o.reason);
      r.action = CycleAction::kRequested;
      return r;
    }
    case StepAction::kConverged:
      line.command.kind = "none";
      line.command.why = "converged";
      write_step(line);
      transition(E::kConverged, o.reason);
      return held(o.reason);
    case StepAction::kFault:
      line.command.kind = "hold";
      write_step(line);
      transition(E::kFault, o.reason);
      return held(o.reason);
    case StepAction::kCommand:
      break;
  }
  // The gate: AUTONOMOUS, a fresh frame, a decision made on that very frame, and a
  // decision that is itself fresh.
  const double t_cmd = now();
  if (!sup_.may_command_autonomously(t_cmd, s.frame.stamp_s, last_frame_stamp_,
                                     servo_.max_frame_age_s) ||
      t_cmd - decided_at > servo_.max_decision_age_s) {
    line.command.kind = "hold";
    write_step(line);
    const std::string why = "decision too old to act on (frame or decision age over limit)";
    transition(E::kFault, why);
    return held(why);
  }
  return send_step(*o.plan, line);
}

// The step goes on record, then to the arm; what the arm made of it is the result.
CycleResult ControlCycle::send_step(const StepPlan& plan, io::StepRecord& line) {
  hw::ArmCommand c;
  c.kind = be_.steps_as_moves ? hw::CommandKind::kMove : hw::CommandKind::kServo;
  c.goal = plan.goal;
  line.command.kind = hw::to_string(c.kind);
  line.command.goal = plan.goal;
  line.command.note = plan.note;
  // Recorded before it is sent: a crash never hides a command.
  if (!write_step(line) || sup_.state() != S::kAutonomous)
    return held("episode record failed: the step was not sent");
  CycleResult r;
  r.command = c;
  const hw::CommandResult sent = be_.arm->send(c);
  if (!sent.was_sent()) {
    r.action = CycleAction::kRefused;
    if (sent.status == hw::CommandResult::Status::kError) {
      r.reason = "arm refused the command: " + sent.reason;
    } else {
      // The arm's own rules kept the goal from the device: the record says that nothing
      // was sent, and the loop stops rather than keep recording goals that never leave.
      write({{"kind", "not_sent"},
             {"time_s", now()},
             {"step", step_},
             {"command", hw::to_string(c.kind)},
             {"reason", sent.reason}});
      r.reason = "arm " + be_.arm->name() + " refused " + hw::to_string(c.kind) + ": " +
                 sent.reason + " (nothing was sent)";
    }
    transition(E::kFault, r.reason);
    return r;
  }
  r.action = CycleAction::kCommanded;
  autonomous_motion_ = true;
  ++step_;
  world_after_motion();
  autonomous_motion_ = false;
  if (step_ >= servo_.max_steps) {
    const Decision d = decide_step_limit(servo_.meta, step_);
    if (d.checked) event(d.reason);
    if (d.request)
      transition(E::kRequest, "meta-policy: " + d.reason);
    else
      transition(E::kStepLimit, "step limit " + std::to_string(servo_.max_steps) + " reached");
  }
  return r;
}

CycleResult ControlCycle::teleop_cycle(const hw::ArmState& arm_state) {
  CycleResult r;
  r.action = CycleAction::kTeleop;
  if (!teleop_engaged_) {
    if (be_.arm->set_teleop(true)) {
      teleop_engaged_ = true;
      event(std::string("teleoperation engaged: ") + (teleop_ ? teleop_->describe() : "none"));
    } else if (now() - teleop_requested_at_ > servo_.handover_timeout_s) {
      transition(E::kFault, "hand-over to teleoperation timed out");
      return held("hand-over to teleoperation timed out");
    } else {
      r.reason = "waiting for the hand-over to teleoperation";
      return r;
    }
  }
  if (!teleop_) return r;
  if (auto goal = teleop_->next_goal(arm_state.measured, now())) {
    const hw::ArmCommand c{hw::CommandKind::kServo, *goal};
    r.command = c;
    if (const hw::CommandResult sent = be_.arm->send(c); !sent.was_sent()) {
      transition(E::kFault, "teleop command refused: " + sent.reason);
      r.action = CycleAction::kRefused;
      r.reason = "teleop command refused: " + sent.reason;
      return r;
    }
    write({{"kind", "teleop"},
           {"time_s", now()},
           {"step", step_},
           {"source", teleop_->describe()},
           {"goal", io::to_json(*goal)}});
    world_after_motion();
  } else {
    world_idle();
  }
  if (teleop_->finished()) transition(E::kFinished, teleop_->describe() + " finished the task");
  return r;
}

void ControlCycle::left_arm_cycle() {
  if (!be_.second_arm || !be_.left_surgeon) return;
  be_.second_arm->read();
  auto goal = be_.left_surgeon->next_goal(be_.second_arm->state().measured, now());
  if (!goal) return;
  if (const hw::CommandResult r = be_.second_arm->send({hw::CommandKind::kServo, *goal});
      !r.was_sent())
    event("left arm command refused: " + r.reason);
}

}  // namespace tissueguard::loop

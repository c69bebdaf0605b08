#include "tissueguard/loop/session.h"
#include "tissueguard/loop/tick_pacer.h"

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <utility>
#include <nlohmann/json.hpp>

#include "tissueguard/cloud/preprocess.h"
#include "tissueguard/cloud/shape_distance.h"
#include "tissueguard/core/error.h"
#include "tissueguard/core/frame_gate.h"
#include "tissueguard/core/pedal.h"
#include "tissueguard/core/servo_step.h"
#include "tissueguard/core/uncertainty.h"
#include "tissueguard/io/episode_record.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/io/frame_log.h"
#include "tissueguard/io/output.h"
#include "tissueguard/loop/step_pipeline.h"

namespace tissueguard::loop {

using nlohmann::json;
using S = SupervisorState;
using E = SupervisorEvent;

namespace {

/// Keyboard jogging in TELEOP: each jog moves the goal once by the given delta.
class KeyboardTeleop : public hw::Teleop {
 public:
  std::optional<Pose> next_goal(const Pose& measured, double) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pending_pos_.isZero() && pending_rot_.isZero()) return std::nullopt;
    Pose goal = measured;
    goal.position_m += pending_pos_;
    if (!pending_rot_.isZero()) {
      Eigen::AngleAxisd aa(pending_rot_.norm(), pending_rot_.normalized());
      goal.orientation = Eigen::Quaterniond(aa * measured.orientation).normalized();
    }
    pending_pos_.setZero();
    pending_rot_.setZero();
    return goal;
  }
  bool finished() const override { return false; }
  std::string describe() const override { return "keyboard"; }
  void jog(const Eigen::Vector3d& dp, const Eigen::Vector3d& dr) {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_pos_ += dp;
    pending_rot_ += dr;
  }

 private:
  std::mutex mutex_;
  Eigen::Vector3d pending_pos_{Eigen::Vector3d::Zero()};
  Eigen::Vector3d pending_rot_{Eigen::Vector3d::Zero()};
};

enum class Input { kAcknowledge, kHandBack, kEstop, kResume, kDelegate };

// Where a surgeon input came from, for the record: console (a key or a headless script),
// pedal, or topic (an acting topic, ros.acting_topics), with the ROS topic and the node that
// published it (empty when not over ROS).
struct InputOrigin {
  std::string source{"console"};
  std::string topic{};
  std::string publisher{};
};

// An input waiting for the next tick, with where it came from; `retry`: a hand-back the
// backend asked to retry, whose gates were passed already.
struct QueuedInput {
  Input input;
  InputOrigin origin{};
  bool retry{false};
};

struct PedalSample {
  PedalAction action;
  bool pressed;
  double stamp_s{-1};  // on the session clock; < 0: when applied
  InputOrigin origin{"pedal"};
};

}  // namespace

cloud::PreprocessOptions preprocess_options(const CloudSettings& c) {
  cloud::PreprocessOptions o;
  o.crop_min_m = {c.crop_min_m[0], c.crop_min_m[1], c.crop_min_m[2]};
  o.crop_max_m = {c.crop_max_m[0], c.crop_max_m[1], c.crop_max_m[2]};
  o.remove_table_plane = c.remove_table_plane;
  o.table_distance_m = c.table_distance_m;
  o.remove_outliers = c.remove_outliers;
  o.outlier_neighbours = c.outlier_neighbours;
  o.outlier_stddev = c.outlier_stddev;
  o.min_valid_points = c.min_valid_points;
  o.manipulation_neighbours = c.manipulation_neighbours;
  return o;
}

struct Session::Impl {
  ServoSettings servo;
  Backend be;
  std::unique_ptr<Policy> policy;
  SessionOptions opt;
  Supervisor sup;
  SlopeTracker slopes;
  KeyboardTeleop keyboard;
  hw::Teleop* teleop{nullptr};  // the active source in TELEOP
  std::unique_ptr<io::EpisodeRecordWriter> record;
  std::unique_ptr<io::FrameLogWriter> frames;  // the frames decided on, for replay
  std::string record_path;
  cloud::PreprocessOptions pre;

  mutable std::mutex mutex;  // guards snap, inputs
  SessionSnapshot snap;
  std::deque<QueuedInput> inputs;
  std::deque<PedalSample> pedal_samples;
  std::deque<bool> presence_samples;     // operator-present samples not yet applied, oldest first
  std::optional<bool> operator_present;  // unknown until the first sample
  PedalGesture acknowledge_pedal, hand_back_pedal;  // set from servo.surgeon in the constructor
  InputOrigin acknowledge_press{"pedal"}, hand_back_press{"pedal"};  // each gesture's last press
  bool paused{false};
  bool screen_hold{false};  // the console cannot show the state: no autonomous command

  std::thread thread;
  std::atomic<bool> running{false};
  bool finished{false};
  int step{0};             // servo steps commanded or decided in this episode
  long last_sequence{-1};  // camera frame sequence last decided on
  double last_frame_stamp{-1};
  Eigen::Matrix3Xf goal_full;   // pre-processed goal [m], every kept point (success test)
  Eigen::Matrix3Xf goal_cloud;  // the same, sampled to the network's P points
  std::unique_ptr<StepPipeline> pipeline;  // made once the goal view is known
  Eigen::Matrix3Xf last_full;              // last pre-processed current cloud, every kept point
  Eigen::Matrix3Xf last_cloud;             // ... sampled to P points
  bool teleop_engaged{false};
  double teleop_requested_at{0};
  std::optional<bool> success;
  double final_distance_mm{std::nan("")};          // full resolution: what success is judged on
  double final_distance_sampled_mm{std::nan("")};  // the same views, sampled to P points
  double final_node_distance_mm{std::nan("")};     // sim ground truth (surface nodes)
  long final_frame_index{-1};                      // frames.bin index of the judged view
  double camera_floor_mm{std::nan("")};            // sim: two captures of the goal state
  double camera_floor_sampled_mm{std::nan("")};
  bool tissue_torn{false};  // sim ground truth, reported in the summary
  std::optional<int> torn_at_step;  // when the tear was first seen, and who was driving
  std::string torn_while;
  double final_reference_m{std::nan("")};
  std::optional<int> requested_at_step;
  std::vector<io::HandoverRecord> handovers;
  // Detection's inputs: the first autonomous segment's Var(0) and u(1).
  double var0_p_mm2{std::nan("")}, var0_r_rad{std::nan("")};
  double u1_p_mm2{std::nan("")}, u1_r_rad{std::nan("")};
  double var_final_p_mm2{std::nan("")};  // at the segment's last decided step
  double progress1{std::nan("")};        // the segment's first-step progress ratio
  bool autonomous_motion{false};

  double now() const { return be.now_s ? be.now_s() : 0.0; }

  // How the world advances. Fast mode: only through the loop (a frame is taken on demand,
  // the tissue settles after each motion, an idle tick runs one period). Real time: the
  // world runs one period per tick and the camera streams on its own.
  double period_s() const { return 1.0 / servo.rate_hz; }
  void world_tick_started() {
    if (!be.fast && be.advance) be.advance(period_s());
    note_tear();
  }
  void world_before_sensing() {
    if (be.fast && be.camera) be.camera->trigger();
  }
  void world_after_motion() {
    if (be.fast && be.settle) be.settle(10.0);
    note_tear();
  }
  void world_idle() {
    if (be.fast && be.advance) be.advance(period_s());
    note_tear();
  }

  void event(const std::string& text) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%8.2f s  step %2d  ", now(), step);
    std::lock_guard<std::mutex> lock(mutex);
    snap.events.push_back(buf + text);
    if (snap.events.size() > 200) snap.events.erase(snap.events.begin());
    ++snap.revision;
  }

  // The supervision topics (dVRK) carry what the record says, taken from the record's own
  // lines so that the two can never differ.
  void mirror(const json& line) {
    if (!be.supervision) return;
    const std::string kind = line.value("kind", "");
    const double t = line.value("time_s", now());
    const int st = line.value("step", step);
    if (kind == "header") {
      be.supervision->state(to_string(sup.state()), "episode started", step, now());
    } else if (kind == "transition") {
      const std::string to = line.value("to", "");
      be.supervision->state(to, line.value("reason", ""), st, t);
      be.supervision->event(line.value("event", "transition"),
                            line.value("from", "") + " -> " + to + ": " + line.value("reason", ""),
                            st, t);
    } else if (kind == "surgeon_input") {
      be.supervision->event(
          "surgeon_input",
          line.value("source", "") + " " + line.value("action", "") +
              (line.value("accepted", false) ? " accepted"
                                             : " not counted: " + line.value("reason", "")),
          st, t);
    } else if (kind == "presence") {
      be.supervision->event(
          "presence", line.value("present", false) ? "operator present" : "operator away", st, t);
    }
  }

  void write_record(const io::StepRecord& line) {
    if (be.supervision) {
      hw::SupervisionStep s;
      s.time_s = line.time_s;
      s.step = line.step;
      s.t = line.t;
      s.var_p_mm2 = line.var_p_mm2;
      s.var_r_rad = line.var_r_rad;
      s.u_p_mm2 = line.u_p_mm2.value_or(std::nan(""));
      s.u_r_rad = line.u_r_rad.value_or(std::nan(""));
      s.threshold_p_mm2 = servo.meta.position_threshold_mm2;
      s.threshold_r_rad = servo.meta.rotation_threshold_rad;
      s.checked = line.checked;
      s.request = line.request;
      be.supervision->step(s);
    }
    write_line(io::to_json(line));
  }

  void write_record(const json& line) {
    mirror(line);
    write_line(line);
  }

  void write_line(const json& line) {
    if (!record) return;
    try {
      record->write(line);
    } catch (const FormatError& e) {
      // Nothing moves without a record: the arm is held and the surgeon asked.
      record.reset();
      transition(E::kFault, std::string("episode record failed: ") + e.what());
    }
  }

  bool transition(E ev, const std::string& reason) {
    const S from = sup.state();
    if (!sup.handle(ev, now(), step, reason)) return false;
    const S to = sup.state();
    const std::string text = std::string(to_string(from)) + " -> " + to_string(to) + ": " + reason;
    event(text);
    handovers.push_back({step, to_string(from), to_string(to), to_string(ev), reason, now()});
    write_record({{"kind", "transition"},
                  {"time_s", now()},
                  {"step", step},
                  {"from", to_string(from)},
                  {"to", to_string(to)},
                  {"event", to_string(ev)},
                  {"reason", reason}});
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (to == S::kRequested) snap.request_steps.push_back(step);
      if (to == S::kTeleop || (from == S::kTeleop && to == S::kAutonomous))
        snap.handover_steps.push_back(step);
    }
    if (to == S::kRequested && !requested_at_step) requested_at_step = step;
    if (to == S::kRequested || to == S::kHold || to == S::kDone) hold_arm();
    arm_pedals();
    return true;
  }

  // The pedals answer the question the state asks, and only a press after it was asked.
  void arm_pedals() {
    const S s = sup.state();
    if (s == S::kRequested || s == S::kHold)
      acknowledge_pedal.arm(now());
    else
      acknowledge_pedal.disarm();
    if (s == S::kTeleop)
      hand_back_pedal.arm(now());
    else
      hand_back_pedal.disarm();
  }

  void record_input(const InputOrigin& from, const std::string& action, bool accepted,
                    const std::string& reason) {
    json line = {{"kind", "surgeon_input"}, {"time_s", now()},  {"step", step},
                 {"source", from.source},   {"action", action}, {"accepted", accepted},
                 {"reason", reason}};
    // Over ROS any node can publish: the record says which one acted.
    if (!from.topic.empty()) line["topic"] = from.topic;
    if (!from.publisher.empty()) line["publisher"] = from.publisher;
    write_record(line);
  }

  // Why an acting input must not count now (presence_required and the operator not seen at
  // the console), or nothing.
  std::optional<std::string> operator_absent() const {
    if (!servo.surgeon.presence_required || operator_present == true) return std::nullopt;
    return std::string(operator_present ? "the operator is not at the console (head sensor)"
                                        : "no operator-present signal yet (head sensor)");
  }

  // Pedal samples and the operator-present signal, before the queued inputs.
  void apply_pedals_and_presence() {
    std::deque<PedalSample> samples;
    std::deque<bool> presence;
    {
      std::lock_guard<std::mutex> lock(mutex);
      samples.swap(pedal_samples);
      presence.swap(presence_samples);
    }
    // The backend's console (dVRK: the foot-pedal and head-sensor topics), after the
    // scripted ones: both go through the same gates.
    if (be.console_inputs)
      for (const hw::ConsoleInput& c : be.console_inputs->drain()) {
        using K = hw::ConsoleInput::Kind;
        if (c.kind == K::kOperatorPresent)
          presence.push_back(c.value);
        else if (c.kind == K::kTissueReady || c.kind == K::kVerdict)
          continue;  // a protocol's answers between episodes: nothing to do in one
        else
          samples.push_back(
              {c.kind == K::kAcknowledgePedal ? PedalAction::kAcknowledge : PedalAction::kHandBack,
               c.value, c.stamp_s,
               InputOrigin{c.source.empty() ? "pedal" : c.source, c.topic, c.publisher}});
      }
    for (bool present : presence) {
      if (operator_present == present) continue;  // every change, not every sample
      operator_present = present;
      const std::string text =
          present
              ? "operator present at the console"
              : std::string("operator left the console") +
                    (sup.state() == S::kTeleop
                         ? " during TELEOP (the dVRK console decides what its teleoperation does)"
                         : "");
      event(text);
      write_record({{"kind", "presence"},
                    {"time_s", now()},
                    {"step", step},
                    {"present", present},
                    {"state", to_string(sup.state())}});
      std::lock_guard<std::mutex> lock(mutex);
      snap.operator_present = present;
    }
    // A gesture is credited to where its press came from.
    auto fired = [&](const PedalSample& p) {
      const bool ack = p.action == PedalAction::kAcknowledge;
      PedalGesture& g = ack ? acknowledge_pedal : hand_back_pedal;
      if (p.pressed) (ack ? acknowledge_press : hand_back_press) = p.origin;
      if (g.update(p.pressed, p.stamp_s >= 0 ? p.stamp_s : now())) return true;
      if (g.refused()) {
        const char* name = ack ? "acknowledge" : "hand_back";
        event(p.origin.source + " " + name + " not counted: " + g.last_refusal());
        record_input(p.origin, name, false, g.last_refusal());
      }
      return false;
    };
    std::vector<QueuedInput> gestures;
    for (const PedalSample& p : samples)
      if (fired(p))
        gestures.push_back(p.action == PedalAction::kAcknowledge
                               ? QueuedInput{Input::kAcknowledge, acknowledge_press}
                               : QueuedInput{Input::kHandBack, hand_back_press});
    if (acknowledge_pedal.poll(now())) gestures.push_back({Input::kAcknowledge, acknowledge_press});
    if (hand_back_pedal.poll(now())) gestures.push_back({Input::kHandBack, hand_back_press});
    for (const QueuedInput& q : gestures) apply_input(q);
  }

  void hold_arm() {
    autonomous_motion = false;
    if (!be.arm) return;
    const hw::CommandResult r = be.arm->send({hw::CommandKind::kHold, be.arm->state().measured});
    if (!r.was_sent()) event("hold failed: " + r.reason);
  }

  /// Arm health: returns a reason when the arm may not be used, in words that say what the
  /// surgeon can do about it.
  std::optional<std::string> arm_fault(const hw::ArmState& a) const {
    const std::string arm = be.arm->name();
    if (!a.connected)
      return "arm " + arm + " disconnected: no arm state within the timeout (check that the " +
             (be.kind == "dvrk"
                  ? std::string("dVRK console is running and this PC reaches its ROS master")
                  : std::string("arm backend is running")) +
             ", then press r to resume)";
    if (a.operating == hw::OperatingState::kFault)
      return "arm " + arm + " in FAULT" + (a.error.empty() ? "" : ": " + a.error);
    // A not-ready arm ignores every motion command: hold and say so, rather than count
    // steps that never move it.
    if (a.operating == hw::OperatingState::kDisabled)
      return std::string("arm not ready: DISABLED (enable it on the dVRK console); then press r");
    if (a.operating == hw::OperatingState::kPaused)
      return std::string("arm not ready: PAUSED (resume it on the dVRK console); then press r");
    if (!a.homed)
      return std::string("arm not ready: not homed (home it on the dVRK console); then press r");
    if (!(a.stamp_s > 0)) return std::string("arm state has a zero stamp (invalid)");
    if (now() - a.stamp_s > servo.arm_heartbeat_s) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "arm heartbeat lost: state %.2f s old (limit %.2f s)",
                    now() - a.stamp_s, servo.arm_heartbeat_s);
      return std::string(buf);
    }
    if (!a.measured.finite()) return std::string("arm pose is not finite");
    if (!a.measured.valid())
      return "arm orientation is not a unit quaternion (norm " +
             std::to_string(a.measured.orientation.norm()) + ")";
    if (sup.state() == S::kAutonomous) {
      if (a.teleop_following)
        return "the console's teleop is following " + arm +
               " (the surgeon drives it): autonomy sends nothing; disable teleop on the dVRK "
               "console, then press r to resume";
    }
    return std::nullopt;
  }

  void apply_inputs() {
    std::deque<QueuedInput> todo;
    {
      std::lock_guard<std::mutex> lock(mutex);
      todo.swap(inputs);
    }
    for (const QueuedInput& q : todo) apply_input(q);
  }

  // One surgeon input, with where it came from. Every input that hands the arm over (a
  // key, a pedal, an acting topic) counts only while the operator is at the console when
  // servo.surgeon.presence_required is on.
  void apply_input(const QueuedInput& q) {
    const InputOrigin& from = q.origin;
    const std::string by = from.source == "console" ? "" : " (" + from.source + ")";
    switch (q.input) {
      case Input::kAcknowledge: {
        const bool open = sup.state() == S::kRequested || sup.state() == S::kHold;
        if (!open) break;
        if (auto why = operator_absent()) {
          event("acknowledge not counted: " + *why + "; the arm stays held");
          record_input(from, "acknowledge", false, *why);
          acknowledge_pedal.arm(now());  // the question is still open
          break;
        }
        if (transition(E::kAcknowledge, "surgeon took over" + by)) {
          record_input(from, "acknowledge", true, "");
          engage_teleop();
        }
        break;
      }
      case Input::kHandBack:
        if (sup.state() == S::kTeleop) {
          if (!q.retry) {
            if (auto why = operator_absent()) {
              event("hand_back not counted: " + *why + "; the arm stays with the surgeon");
              record_input(from, "hand_back", false, *why);
              hand_back_pedal.arm(now());  // the surgeon may still hand back
              break;
            }
          }
          if (be.arm && !be.arm->set_teleop(false)) {
            // The backend is still taking the arm back (dVRK: waiting for the teleop to
            // stop following); retry at the next tick.
            std::lock_guard<std::mutex> lock(mutex);
            inputs.push_back({Input::kHandBack, from, true});
            break;
          }
          teleop_engaged = false;
          if (transition(E::kHandBack, "surgeon handed the arm back to autonomy" + by))
            record_input(from, "hand_back", true, "");
        }
        break;
      case Input::kEstop:
        transition(E::kEstop, "surgeon e-stop");
        break;
      case Input::kResume:
        // Resuming hands the arm to autonomy: gated as a hand-back is. An e-stop never is.
        if (auto why = operator_absent()) {
          event("resume not counted: " + *why + "; the arm stays held");
          record_input(from, "resume", false, *why);
          break;
        }
        if (transition(E::kResume, "surgeon resumed autonomy" + by))
          record_input(from, "resume", true, "");
        break;
      case Input::kDelegate:
        if (be.surgeon) {
          teleop = be.surgeon;
          event("the simulated surgeon finishes the task");
        }
        break;
    }
  }

  void engage_teleop() {
    teleop =
        (opt.keyboard_teleop && be.simulated) ? static_cast<hw::Teleop*>(&keyboard) : be.surgeon;
    if (!teleop) teleop = &keyboard;
    teleop_engaged = false;
    teleop_requested_at = now();
  }

  // Sim ground truth, recorded and never acted on: the step at which the tissue tore and
  // who was driving then (checked after each advance of the world), so that a failure can
  // be put down to the policy or to the surgeon.
  void note_tear() {
    if (torn_at_step || !be.tissue_torn || !be.tissue_torn()) return;
    torn_at_step = step;
    torn_while = to_string(sup.state());
    event("the simulated tissue tore (the FEM mesh broke down) while " + torn_while +
          "; the trial is a failure");
  }

  void finish_episode(const std::string& why) {
    if (finished) return;
    finished = true;
    // Success is judged on the final view as the camera shows it, pre-processed, with every
    // kept point of it and of the goal (a sample of each would measure the sampling too).
    // The judged frame goes on record, so that the outcome can be recomputed and replayed.
    try {
      world_before_sensing();
      if (be.camera) be.camera->read();
      auto f = be.camera ? be.camera->latest() : std::nullopt;
      if (f && f->sequence != last_sequence) {
        if (frames) {
          try {
            final_frame_index = frames->append(*f);
          } catch (const FormatError& e) {
            frames.reset();
            event(std::string("frame log failed: ") + e.what());
          }
        }
        write_record({{"kind", "final_frame"},
                      {"time_s", now()},
                      {"step", step},
                      {"frame_index", final_frame_index},
                      {"stamp_s", f->stamp_s},
                      {"sequence", f->sequence}});
        last_full = cloud::filter_frame(*f, pre);
        last_cloud = cloud::farthest_points(last_full, policy->points());
      } else if (last_full.cols() > 0) {
        event("no new frame after the last step: success is judged on the last decided view");
      }
      if (last_full.cols() > 0 && goal_full.cols() > 0) {
        final_distance_mm = cloud::shape_distance(last_full, goal_full).chamfer_mm;
        const auto sampled = cloud::shape_distance(last_cloud, goal_cloud);
        final_distance_sampled_mm = sampled.chamfer_mm;
        final_reference_m = sampled.reference_m;
        success = final_distance_mm < servo.success_chamfer_mm;
      }
    } catch (const std::exception& e) {
      event(std::string("final distance unavailable: ") + e.what());
    }
    if (be.node_distance_mm) final_node_distance_mm = be.node_distance_mm();
    note_tear();
    if (torn_at_step) {
      // A torn tissue is a failed task whatever the view shows.
      tissue_torn = true;
      success = false;
    }
    char buf[160];
    std::snprintf(buf, sizeof buf, "episode finished (%s): %s, Chamfer %.2f mm (threshold %.2f mm)",
                  why.c_str(), success ? (*success ? "success" : "failure") : "unknown",
                  final_distance_mm, servo.success_chamfer_mm);
    event(buf);
    write_record({{"kind", "summary"}, {"summary", io::to_json(summary())}});
    std::lock_guard<std::mutex> lock(mutex);
    snap.finished = true;
    snap.success = success;
    snap.final_distance_mm = final_distance_mm;
    snap.final_node_distance_mm = final_node_distance_mm;
    ++snap.revision;
  }

  io::EpisodeSummary summary() const {
    io::EpisodeSummary s;
    s.scenario = opt.scenario_name;
    s.steps = step;
    s.requested_at_step = requested_at_step;
    s.handover = handovers;
    s.success = success;
    s.success_chamfer_mm = servo.success_chamfer_mm;
    s.final_distance_mm = final_distance_mm;
    s.final_distance_sampled_mm = final_distance_sampled_mm;
    s.final_node_distance_mm = final_node_distance_mm;
    s.final_frame_index = final_frame_index;
    s.camera_floor_mm = camera_floor_mm;
    s.camera_floor_sampled_mm = camera_floor_sampled_mm;
    s.final_reference_distance_m = final_reference_m;
    s.final_state = to_string(sup.state());
    s.tissue_torn = tissue_torn;
    s.tissue_torn_at_step = torn_at_step;
    s.tissue_torn_while = torn_while;
    s.record = record_path;
    s.var0_p_mm2 = var0_p_mm2;
    s.var0_r_rad = var0_r_rad;
    s.u1_p_mm2 = u1_p_mm2;
    s.u1_r_rad = u1_r_rad;
    s.var_final_p_mm2 = var_final_p_mm2;
    s.progress1 = progress1;
    return s;
  }

  /// The screen's copy of a decision: the frame's age, the latency, Var and u(t) so far, and
  /// the segment's first-step progress once judged.
  void publish_decision(const StepOutcome& o, double age_s, double latency_ms) {
    std::lock_guard<std::mutex> lock(mutex);
    if (o.t == 0) snap.progress1 = std::nan("");
    if (o.progress) snap.progress1 = o.progress->ratio();
    snap.frame_age_s = age_s;
    snap.decision_latency_ms = latency_ms;
    snap.var_position_mm2 = slopes.var_position_mm2();
    snap.var_rotation_rad = slopes.var_rotation_rad();
    snap.slope_position_mm2.clear();
    snap.slope_rotation_rad.clear();
    for (const auto& u : slopes.slopes()) {
      snap.slope_position_mm2.push_back(u.position_mm2);
      snap.slope_rotation_rad.push_back(u.rotation_rad);
    }
    snap.current_cloud_m = last_cloud;
    ++snap.revision;
  }

  /// The record's step line for a decided outcome (its command is filled in by the caller).
  io::StepRecord step_record(const StepOutcome& o, const CameraFrame& frame, double read_at_s,
                             double age_s, long frame_index, double latency_ms,
                             const Pose& measured) const {
    io::StepRecord r;
    r.time_s = read_at_s;
    r.step = step;
    r.t = o.t;
    r.state = to_string(sup.state());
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

  /// Sense and decide on a fresh frame; returns false on a fault (already in HOLD).
  void autonomous_step(const hw::ArmState& arm_state) {
    if (sup.needs_rearm()) {
      slopes.reset();
      sup.rearmed();
      event("meta-policy re-armed: u(t) restarts at t = 0 on the next frame");
    }
    const auto t0 = std::chrono::steady_clock::now();
    world_before_sensing();
    if (be.camera) be.camera->read();
    auto frame = be.camera ? be.camera->latest() : std::nullopt;
    const double t_now = now();
    const FrameVerdict verdict = check_frame(
        frame ? &*frame : nullptr, t_now, servo.max_frame_age_s, {last_sequence, last_frame_stamp});
    if (!verdict.ok) {
      transition(E::kFault, verdict.reason);
      return;
    }
    const double age = verdict.age_s;
    long frame_index = -1;
    if (frames) {
      try {
        frame_index = frames->append(*frame);
      } catch (const FormatError& e) {
        frames.reset();
        transition(E::kFault, std::string("frame log failed: ") + e.what());
        return;
      }
    }
    StepOutcome o = pipeline->run(*frame, be.live_grasps_m ? be.live_grasps_m() : be.grasps_m,
                                  arm_state.measured, slopes);
    // The clouds are taken, not copied: the outcome's own are not read again.
    if (o.view_m.cols() > 0) last_full = std::move(o.view_m);
    if (o.sampled_m.cols() > 0) last_cloud = std::move(o.sampled_m);
    if (!o.decided) {
      transition(E::kFault, o.reason);
      return;
    }
    const double decided_at = now();
    const double latency_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    last_sequence = frame->sequence;
    last_frame_stamp = frame->stamp_s;

    io::StepRecord line =
        step_record(o, *frame, t_now, age, frame_index, latency_ms, arm_state.measured);
    if (o.t == 0 && std::isnan(var0_p_mm2)) {
      var0_p_mm2 = o.estimate.var_position_mm2;
      var0_r_rad = o.estimate.var_rotation_rad;
    }
    if (!requested_at_step) var_final_p_mm2 = o.estimate.var_position_mm2;
    if (o.t == 1 && o.slope && std::isnan(u1_p_mm2)) {
      u1_p_mm2 = o.slope->position_mm2;
      u1_r_rad = o.slope->rotation_rad;
      if (o.progress) progress1 = o.progress->ratio();
    }
    publish_decision(o, age, latency_ms);
    if (o.decision.checked) event(o.decision.reason);

    switch (o.action) {
      case StepAction::kRequest:
        line.command.kind = "hold";
        write_record(line);
        transition(E::kRequest, o.reason);
        return;
      case StepAction::kConverged:
        line.command.kind = "none";
        line.command.why = "converged";
        write_record(line);
        transition(E::kConverged, o.reason);
        return;
      case StepAction::kFault:
        line.command.kind = "hold";
        write_record(line);
        transition(E::kFault, o.reason);
        return;
      case StepAction::kCommand:
        break;
    }
    const StepPlan& plan = *o.plan;
    // The gate: AUTONOMOUS, a fresh frame, a decision made on that very frame, and a
    // decision that is itself fresh.
    const double t_cmd = now();
    if (!sup.may_command_autonomously(t_cmd, frame->stamp_s, last_frame_stamp,
                                      servo.max_frame_age_s) ||
        t_cmd - decided_at > servo.max_decision_age_s) {
      line.command.kind = "hold";
      write_record(line);
      transition(E::kFault, "decision too old to act on (frame or decision age over limit)");
      return;
    }
    hw::ArmCommand c;
    c.kind = be.steps_as_moves ? hw::CommandKind::kMove : hw::CommandKind::kServo;
    c.goal = plan.goal;
    line.command.kind = c.kind == hw::CommandKind::kMove ? "move" : "servo";
    line.command.goal = plan.goal;
    line.command.note = plan.note;
    write_record(line);  // recorded before it is sent: a crash never hides a command
    if (sup.state() != S::kAutonomous) return;  // the record failed: now in HOLD
    const hw::CommandResult sent = be.arm->send(c);
    if (sent.status == hw::CommandResult::Status::kError) {
      transition(E::kFault, "arm refused the command: " + sent.reason);
      return;
    }
    if (sent.was_refused()) {
      // The arm's own rules kept the goal from the device: the record says that nothing was
      // sent, and the loop stops rather than keep recording goals that never leave.
      write_record({{"kind", "not_sent"},
                    {"time_s", now()},
                    {"step", step},
                    {"command", hw::to_string(c.kind)},
                    {"reason", sent.reason}});
      transition(E::kFault, "arm " + be.arm->name() + " refused " + hw::to_string(c.kind) + ": " +
                                sent.reason + " (nothing was sent)");
      return;
    }
    autonomous_motion = true;
    ++step;
    world_after_motion();
    autonomous_motion = false;
    if (step >= servo.max_steps) {
      const Decision d = decide_step_limit(servo.meta, step);
      if (d.checked) event(d.reason);
      if (d.request)
        transition(E::kRequest, "meta-policy: " + d.reason);
      else
        transition(E::kStepLimit, "step limit " + std::to_string(servo.max_steps) + " reached");
    }
  }

  void teleop_tick(const hw::ArmState& arm_state) {
    if (!teleop_engaged) {
      if (be.arm->set_teleop(true)) {
        teleop_engaged = true;
        event(std::string("teleoperation engaged: ") + (teleop ? teleop->describe() : "none"));
      } else if (now() - teleop_requested_at > servo.handover_timeout_s) {
        transition(E::kFault, "hand-over to teleoperation timed out");
        return;
      } else {
        return;
      }
    }
    if (!teleop) return;
    auto goal = teleop->next_goal(arm_state.measured, now());
    if (goal) {
      hw::ArmCommand c;
      c.kind = hw::CommandKind::kServo;
      c.goal = *goal;
      if (const hw::CommandResult r = be.arm->send(c); !r.was_sent()) {
        transition(E::kFault, "teleop command refused: " + r.reason);
        return;
      }
      write_record({{"kind", "teleop"},
                    {"time_s", now()},
                    {"step", step},
                    {"source", teleop->describe()},
                    {"goal", io::to_json(*goal)}});
      world_after_motion();
    } else {
      world_idle();
    }
    if (teleop->finished()) transition(E::kFinished, teleop->describe() + " finished the task");
  }

  void left_arm_tick() {
    if (!be.second_arm || !be.left_surgeon) return;
    be.second_arm->read();
    auto goal = be.left_surgeon->next_goal(be.second_arm->state().measured, now());
    if (!goal) return;
    hw::ArmCommand c;
    c.kind = hw::CommandKind::kServo;
    c.goal = *goal;
    if (const hw::CommandResult r = be.second_arm->send(c); !r.was_sent())
      event("left arm command refused: " + r.reason);
  }

  bool tick() {
    if (finished) return false;
    // Real-time simulation: the world runs one control period per tick (the camera streams
    // at its own rate inside); fast mode advances only through settle() and idle ticks.
    world_tick_started();
    apply_pedals_and_presence();
    apply_inputs();
    bool is_paused;
    {
      std::lock_guard<std::mutex> lock(mutex);
      is_paused = paused || screen_hold;
    }
    be.arm->read();
    const hw::ArmState a = be.arm->state();
    if (auto fault = arm_fault(a); fault && sup.state() != S::kHold && sup.state() != S::kDone)
      transition(E::kFault, *fault);
    left_arm_tick();
    switch (sup.state()) {
      case S::kAutonomous:
        if (is_paused) {
          world_idle();
          break;
        }
        autonomous_step(a);
        break;
      case S::kTeleop:
        teleop_tick(a);
        break;
      case S::kRequested:
      case S::kHold:
        hold_arm();
        world_idle();
        break;
      case S::kDone:
        break;
    }
    update_snapshot(a);
    if (sup.state() == S::kDone) {
      finish_episode(sup.reason());
      return false;
    }
    return true;
  }

  void update_snapshot(const hw::ArmState& a) {
    std::lock_guard<std::mutex> lock(mutex);
    snap.now_s = now();
    // The true age of the last frame decided on: it keeps growing when the camera stops.
    if (last_frame_stamp > 0) snap.frame_age_s = snap.now_s - last_frame_stamp;
    snap.state = sup.state();
    snap.state_reason = sup.reason();
    snap.state_since_s = sup.entered_at_s();
    snap.step = step;
    snap.meta = servo.meta;
    snap.tool_tips_m.clear();
    snap.tool_tips_m.push_back(a.measured.position_m);
    if (be.second_arm) snap.tool_tips_m.push_back(be.second_arm->state().measured.position_m);
    auto grasps = be.live_grasps_m ? be.live_grasps_m() : be.grasps_m;
    if (!grasps.empty()) snap.grasp_point_m = grasps.front();
    // DONE holds the arm: only a trajectory still running (move_cp) is motion then.
    snap.arm_moving = sup.state() == S::kDone
                          ? a.busy
                          : autonomous_motion || a.busy || sup.state() == S::kAutonomous;
    snap.paused = paused;
    snap.teleop_following = a.teleop_following;  // the console's own flag, nothing inferred
    snap.teleop_source = sup.state() == S::kTeleop && teleop ? teleop->describe() : "";
    ++snap.revision;
  }
};

Session::Session(ServoSettings settings, Backend backend, std::unique_ptr<Policy> policy,
                 SessionOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.servo = std::move(settings);
  m.be = std::move(backend);
  m.policy = std::move(policy);
  m.opt = std::move(options);
  if (!m.be.arm || !m.be.camera) throw HardwareError("backend has no arm or no camera");
  if (!m.policy) throw ModelError("session started without a policy");
  m.pre = preprocess_options(m.servo.cloud);
  m.acknowledge_pedal = PedalGesture(m.servo.surgeon.pedal);
  m.hand_back_pedal = PedalGesture(m.servo.surgeon.pedal);
  if (m.be.goal_preprocessed) {
    // A captured goal is the pre-processed view already: a second table fit would take the
    // tissue's own top for the table.
    m.goal_full = m.be.goal.points_m;
    if (m.goal_full.cols() < m.pre.min_valid_points)
      throw CloudError(m.be.goal_file + ": the captured goal has " +
                       std::to_string(m.goal_full.cols()) +
                       " points, fewer than servo.cloud.min_valid_points (" +
                       std::to_string(m.pre.min_valid_points) + ")");
  } else {
    m.goal_full = cloud::filter_frame(m.be.goal, m.pre);
  }
  m.pipeline = std::make_unique<StepPipeline>(*m.policy, m.servo, m.goal_full);
  m.goal_cloud = m.pipeline->goal_sample();
  if (m.be.goal_frame_again) {
    // The floor of the success measure: two captures of the same settled goal state.
    const Eigen::Matrix3Xf again = cloud::filter_frame(m.be.goal_frame_again(), m.pre);
    m.camera_floor_mm = cloud::shape_distance(again, m.goal_full).chamfer_mm;
    m.camera_floor_sampled_mm =
        cloud::shape_distance(cloud::farthest_points(again, m.policy->points()), m.goal_cloud)
            .chamfer_mm;
  }

  std::filesystem::create_directories(m.opt.run_dir);
  m.record_path = (std::filesystem::path(m.opt.run_dir) / "episode.jsonl").string();
  m.record = std::make_unique<io::EpisodeRecordWriter>(m.record_path);
  io::EpisodeHeader h;
  h.config_file = m.opt.config_file;
  h.backend = m.be.kind;
  h.backend_description = m.be.description;
  h.scenario = m.opt.scenario_name;
  h.trial_seed = m.opt.backend.trial_seed;
  h.policy = m.policy->describe();
  h.points = m.policy->points();
  h.members = m.policy->members();
  h.meta_requests = to_string(m.servo.meta.requests);
  h.meta_mode = to_string(m.servo.meta.mode);
  h.meta_steps = to_string(m.servo.meta.steps);
  h.meta_step_list = m.servo.meta.step_list;
  h.position_threshold_mm2 = m.servo.meta.position_threshold_mm2;
  h.rotation_threshold_rad = m.servo.meta.rotation_threshold_rad;
  h.completion_check = m.servo.meta.completion_check;
  h.completion_threshold_mm2 = m.servo.meta.completion_threshold_mm2;
  h.progress_check = m.servo.meta.progress_check;
  h.progress_min_ratio = m.servo.meta.progress_min_ratio;
  h.thresholds_file = m.servo.thresholds_file;
  h.max_translation_m = m.servo.limits.max_translation_m;
  h.max_rotation_rad = m.servo.limits.max_rotation_rad;
  h.max_steps = m.servo.max_steps;
  h.termination_mm = m.servo.termination_mm;
  h.step_gain = m.servo.step_gain;
  h.input_draws = m.servo.cloud.input_draws;
  h.success_chamfer_mm = m.servo.success_chamfer_mm;
  h.goal_file = m.be.goal_file;
  h.goal_captured_at = m.be.goal_captured_at;
  h.config_crc32 = m.opt.config_crc32;
  h.scenario_crc32 = m.opt.scenario_crc32;
  h.thresholds_crc32 = m.opt.thresholds_crc32;
  const json header = io::to_json(h);
  m.record->write(header);
  m.mirror(header);
  m.frames = std::make_unique<io::FrameLogWriter>(
      (std::filesystem::path(m.opt.run_dir) / "frames.bin").string());
  m.frames->append(m.be.goal);  // index 0: the goal

  m.be.arm->configure();
  m.be.camera->configure();
  if (m.be.second_arm) m.be.second_arm->configure();
  m.be.arm->activate();
  m.be.camera->activate();
  if (m.be.second_arm) m.be.second_arm->activate();
  // Autonomy starts only once the backend has taken the arm from teleoperation.
  m.be.arm->set_teleop(false);

  std::lock_guard<std::mutex> lock(m.mutex);
  m.snap.goal_cloud_m = m.goal_cloud;
  m.snap.backend = m.be.description;
  m.snap.scenario = m.opt.scenario_name;
  m.snap.policy = m.policy->describe();
  m.snap.policy_identity = m.policy->identity();
  m.snap.simulated_backend = m.be.simulated;
  m.snap.presence_required = m.servo.surgeon.presence_required;
  m.snap.meta = m.servo.meta;
  m.snap.record_path = m.record_path;
}

Session::~Session() {
  stop();
  try {
    impl_->hold_arm();
    impl_->be.arm->deactivate();
    impl_->be.camera->deactivate();
    if (impl_->be.second_arm) impl_->be.second_arm->deactivate();
  } catch (...) {
    // Destructors must not throw; the backends hold on deactivate themselves.
  }
}

bool Session::tick() { return impl_->tick(); }

void Session::start() {
  if (impl_->running.exchange(true)) return;
  impl_->thread = std::thread([this] {
    Impl& m = *impl_;
    // Paced at servo.rate_hz even in fast mode, so that a surgeon can follow the steps;
    // the simulated world's clock advances by one period per idle tick as well.
    TickPacer pacer(m.servo.rate_hz);
    while (m.running) {
      bool more = true;
      try {
        more = m.tick();
      } catch (const std::exception& e) {
        m.transition(E::kFault, std::string("unexpected error: ") + e.what());
      }
      if (!more) {
        // Keep serving inputs-free snapshots; the episode is over.
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        continue;
      }
      pacer.wait();
    }
  });
}

void Session::stop() {
  if (!impl_->running.exchange(false)) return;
  if (impl_->thread.joinable()) impl_->thread.join();
}

SessionSnapshot Session::snapshot() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->snap;
}

namespace {
void push(Session::Impl& m, Input in) {
  std::lock_guard<std::mutex> lock(m.mutex);
  m.inputs.push_back({in});
}
}  // namespace

void Session::acknowledge() { push(*impl_, Input::kAcknowledge); }
void Session::hand_back() { push(*impl_, Input::kHandBack); }
void Session::estop() { push(*impl_, Input::kEstop); }
void Session::resume() { push(*impl_, Input::kResume); }
void Session::delegate_to_simulated_surgeon() { push(*impl_, Input::kDelegate); }
void Session::pedal(PedalAction action, bool pressed) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->pedal_samples.push_back({action, pressed});
}
void Session::set_operator_present(bool present) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->presence_samples.push_back(present);
}
void Session::set_paused(bool paused) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->paused = paused;
}
void Session::interrupt(const std::string& reason) {
  Impl& m = *impl_;
  if (m.finished) return;
  m.transition(E::kFault, "interrupted: " + reason);
  io::EpisodeSummary s = m.summary();
  s.interrupted = reason;
  m.write_record({{"kind", "summary"}, {"summary", io::to_json(s)}});
}

void Session::set_screen_hold(bool held) {
  bool changed;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    changed = impl_->screen_hold != held;
    impl_->screen_hold = held;
    impl_->snap.screen_hold = held;
    ++impl_->snap.revision;
  }
  if (changed)
    impl_->event(held ? "autonomy held: the screen cannot show the state"
                      : "the screen shows the state: autonomy may continue");
}
void Session::jog(const Eigen::Vector3d& dpos_m, const Eigen::Vector3d& drot_rad) {
  impl_->keyboard.jog(dpos_m, drot_rad);
}
void Session::inject_fault(const std::string& fault, double value) {
  if (!impl_->be.inject) throw HardwareError("this backend cannot inject faults");
  impl_->be.inject(fault, value);
  impl_->event("fault injected: " + fault);
}

std::string Session::write_state_json(const std::string& path) const {
  SessionSnapshot s = snapshot();
  json j = {{"time_s", s.now_s},
            {"state", to_string(s.state)},
            {"reason", s.state_reason},
            {"state_since_s", s.state_since_s},
            {"step", s.step},
            {"frame_age_s", s.frame_age_s},
            {"decision_latency_ms", s.decision_latency_ms},
            {"var_p_mm2", s.var_position_mm2},
            {"var_r_rad", s.var_rotation_rad},
            {"u_p_mm2", s.slope_position_mm2},
            {"u_r_rad", s.slope_rotation_rad},
            {"thresholds",
             {{"position_mm2", s.meta.position_threshold_mm2},
              {"rotation_rad", s.meta.rotation_threshold_rad},
              {"mode", to_string(s.meta.mode)}}},
            {"events", s.events},
            {"backend", s.backend},
            {"scenario", s.scenario},
            {"policy", s.policy},
            {"record", s.record_path}};
  io::write_file(path, j.dump(2) + "\n");
  return path;
}

io::EpisodeSummary Session::summary() const { return impl_->summary(); }
SupervisorState Session::state() const { return impl_->sup.state(); }
int Session::step() const { return impl_->step; }
bool Session::finished() const { return impl_->finished; }
const std::string& Session::record_path() const { return impl_->record_path; }
double Session::now_s() const { return impl_->now(); }

void SurgeonDriver::before_tick(Session& session) {
  const double now = session.now_s();
  const SupervisorState st = session.state();
  if (st == SupervisorState::kRequested) {
    if (requested_at_ < 0) requested_at_ = now;
    if (steps_at_first_request_ < 0) steps_at_first_request_ = session.step();
    if (o_.answers && now - requested_at_ >= o_.acknowledge_after_s) session.acknowledge();
  } else {
    requested_at_ = -1;
  }
  if (st == SupervisorState::kTeleop) {
    if (teleop_at_ < 0) teleop_at_ = now;
    if (o_.hand_back && now - teleop_at_ >= o_.teleop_for_s) session.hand_back();
  } else {
    teleop_at_ = -1;
  }
}

}  // namespace tissueguard::loop

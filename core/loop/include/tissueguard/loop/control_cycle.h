#pragma once
// One control cycle of the supervised loop (after libfranka's control_loop): read the arm,
// check it, then by the supervisor's state sense -> decide -> command (AUTONOMOUS), pass
// the surgeon's goal on (TELEOP) or hold (REQUESTED, HOLD). run() returns what the cycle
// did and why, typed (CycleResult); what it did also goes, as it happens, to the record
// (CycleRecord) and to the observers (CycleObserver: the episode's bookkeeping, the
// screen). The cycle owns the control state only: the supervisor, u(t), the frames decided
// on and the teleoperation source. Everything runs on the thread that ticks.
#include <Eigen/Core>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/core/arm.h"
#include "tissueguard/core/supervisor.h"
#include "tissueguard/core/teleop.h"
#include "tissueguard/core/uncertainty.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/loop/backend.h"
#include "tissueguard/loop/servo_settings.h"
#include "tissueguard/loop/step_pipeline.h"

namespace tissueguard::loop {

/// What a cycle did.
enum class CycleAction {
  kCommanded,  ///< an autonomous step went to the arm (command)
  kRefused,    ///< the arm refused the step or failed it: nothing was sent (reason)
  kRequested,  ///< the meta-policy asked the surgeon to take over (reason)
  kHeld,       ///< the arm is held: a fault, a stale decision, convergence or the state (reason)
  kTeleop,     ///< the surgeon drives the arm (command: the goal passed on, if any)
  kIdle,       ///< nothing to do: paused, the screen holds autonomy, the arm or tissue still moving
               ///< (real time), or the episode is over
};
const char* to_string(CycleAction a);  ///< commanded | refused | requested | held | teleop | idle

/// A cycle's typed result.
struct CycleResult {
  CycleAction action{CycleAction::kIdle};
  std::string reason;                     ///< why: a refusal's, a request's, a hold's
  std::optional<hw::ArmCommand> command;  ///< what was sent (or, refused, what was not)
  bool decided{false};                    ///< a decision was made on a fresh frame
  SupervisorState state{SupervisorState::kAutonomous};  ///< after the cycle
  int step{0};                                          ///< servo steps so far
  hw::ArmState arm;                                     ///< the arm's state as the cycle read it
};

/// A supervisor transition as it happened.
struct CycleTransition {
  SupervisorState from{SupervisorState::kAutonomous}, to{SupervisorState::kAutonomous};
  SupervisorEvent event{SupervisorEvent::kFault};
  std::string reason;
  int step{0};
  double time_s{0};
};

/// Where the cycle's record lines go (the session: episode.jsonl and frames.bin). A write
/// that fails returns why: the cycle then holds the arm, for nothing moves without a record.
class CycleRecord {
 public:
  virtual ~CycleRecord() = default;
  virtual std::optional<std::string> write(const nlohmann::json& line) = 0;
  virtual std::optional<std::string> write_step(const io::StepRecord& line) = 0;
  /// Appends a frame decided on; its index in frames.bin (-1 without a frame log), or why
  /// it could not be written.
  virtual long append_frame(const CameraFrame& frame, std::optional<std::string>& failure) = 0;
};

/// What the cycle tells as it happens. Every call is on the thread that ticks.
class CycleObserver {
 public:
  virtual ~CycleObserver() = default;
  virtual void on_event(const std::string& text) { (void)text; }
  /// After the supervisor moved; before its record line is written.
  virtual void on_transition(const CycleTransition& t) { (void)t; }
  /// A decision on a fresh frame, with the frame's age [s] and the latency [ms].
  virtual void on_decision(const StepOutcome& o, const SlopeTracker& slopes, double age_s,
                           double latency_ms) {
    (void)o, (void)slopes, (void)age_s, (void)latency_ms;
  }
  /// The simulated world ran (a tick's period, a settle after a motion, an idle period).
  virtual void on_world_advanced() {}
};

class ControlCycle {
 public:
  /// `goal_full` is the pre-processed goal view (every kept point); the backend, policy,
  /// record and observer outlive the cycle.
  ControlCycle(const ServoSettings& settings, Backend& backend, Policy& policy,
               const Eigen::Matrix3Xf& goal_full, CycleRecord& record, CycleObserver& observer);
  ~ControlCycle();
  ControlCycle(const ControlCycle&) = delete;
  ControlCycle& operator=(const ControlCycle&) = delete;

  /// The world's part of a tick, before the surgeon's inputs are applied: real-time
  /// simulation runs one control period (fast mode advances only through the cycle).
  void start_tick();
  /// The rest of the tick: reads and checks the arm, drives the left arm, then acts by the
  /// state. `hold_autonomy`: the session is paused or the screen holds autonomy.
  CycleResult run(bool hold_autonomy);

  /// Moves the supervisor (recorded, observed); the arm is held on REQUESTED, HOLD and DONE.
  /// Returns false when the supervisor did not take the event.
  bool transition(SupervisorEvent event, const std::string& reason);
  /// Holds the arm where it is (a failed hold is an event, never an exception).
  void hold_arm();
  /// The arm goes to the surgeon: the teleoperation source is chosen and the hand-over
  /// starts at the next TELEOP cycle.
  void engage_teleop(hw::Teleop* keyboard, bool keyboard_teleop);
  /// The arm comes back from teleoperation; false while the backend is still taking it.
  bool release_teleop();
  /// The simulated surgeon finishes the task (TELEOP); false without one.
  bool delegate_to_simulated_surgeon();

  /// The supervisor, for the session's inputs and the snapshot.
  const Supervisor& supervisor() const { return sup_; }
  int step() const { return step_; }
  double now() const { return be_.now_s(); }
  /// The active teleoperation source in TELEOP (null: none).
  const hw::Teleop* teleop() const { return teleop_; }
  bool moving() const { return autonomous_motion_; }
  /// The goal view sampled to the policy's points (success test, the screen).
  const Eigen::Matrix3Xf& goal_sample() const;
  /// The last pre-processed view decided on: every kept point, and sampled.
  const Eigen::Matrix3Xf& last_view() const { return last_full_; }
  const Eigen::Matrix3Xf& last_sample() const { return last_cloud_; }
  void set_last_view(Eigen::Matrix3Xf full, Eigen::Matrix3Xf sampled);
  long last_sequence() const { return last_sequence_; }
  double last_frame_stamp() const { return last_frame_stamp_; }
  /// Fast mode: the camera takes a frame now (before a decision or the final view).
  void world_before_sensing();

 private:
  struct Sensed;
  void world_after_motion();
  void world_idle();
  std::optional<std::string> arm_fault(const hw::ArmState& a) const;
  bool write(const nlohmann::json& line);
  bool write_step(const io::StepRecord& line);
  void event(const std::string& text) { obs_.on_event(text); }
  CycleResult autonomous_step(const hw::ArmState& arm_state);
  std::optional<Sensed> sense(CycleResult& r, const hw::ArmState& arm_state);
  std::optional<std::string> not_at_rest(const hw::ArmState& a, double frame_stamp_s) const;
  CycleResult act(const StepOutcome& o, const Sensed& s, io::StepRecord& line, double decided_at);
  CycleResult send_step(const StepPlan& plan, io::StepRecord& line);
  CycleResult teleop_cycle(const hw::ArmState& arm_state);
  void left_arm_cycle();
  CycleResult held(const std::string& why);

  const ServoSettings& servo_;
  Backend& be_;
  CycleRecord& record_;
  CycleObserver& obs_;
  Supervisor sup_;
  SlopeTracker slopes_;
  std::unique_ptr<StepPipeline> pipeline_;
  hw::Teleop* teleop_{nullptr};  // the active source in TELEOP
  bool teleop_engaged_{false};
  double teleop_requested_at_{0};
  int step_{0};             // servo steps commanded or decided in this episode
  long last_sequence_{-1};  // camera frame sequence last decided on
  double last_frame_stamp_{-1};
  Eigen::Matrix3Xf last_full_;   // last pre-processed current cloud, every kept point
  Eigen::Matrix3Xf last_cloud_;  // ... sampled to P points
  bool autonomous_motion_{false};
  double rest_wait_since_s_{-1};  // real time: since when a decision waits for rest; < 0 none
  bool rest_wait_reported_{false};
};

}  // namespace tissueguard::loop

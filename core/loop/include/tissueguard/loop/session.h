#pragma once
// A session runs the supervised shape-servo loop: sense -> pre-process -> ensemble ->
// aggregate -> u(t) -> meta-policy -> (command | hold | hand over). The console and the
// headless runner share it. tick() does one iteration: the control cycle (control_cycle.h),
// whose results the episode's observers record (episode_observer.h); start() runs ticks on
// a thread at the configured rate. All surgeon inputs are queued and applied at the next
// tick, so the UI never blocks on the policy or the hardware.
//
// Threads. One thread ticks: the caller of tick() or, after start(), the session's own. It
// alone touches the control state, the backend and the record. The session's one mutex
// guards the snapshot and the queued inputs (keys, pedal and presence samples, pause and
// screen hold) and nothing else; it is never held while the policy runs or the hardware is
// called. Below, "any thread" means the call only takes that mutex.
#include <Eigen/Core>
#include <atomic>
#include <cmath>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tissueguard/core/meta_policy.h"
#include "tissueguard/core/policy.h"
#include "tissueguard/core/supervisor.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/loop/backend.h"
#include "tissueguard/loop/servo_settings.h"

namespace tissueguard::cloud {
struct PreprocessOptions;  // cloud/preprocess.h
}

namespace tissueguard::loop {

/// A consistent copy of everything the screen shows.
struct SessionSnapshot {
  long revision{0};
  double now_s{0};
  SupervisorState state{SupervisorState::kAutonomous};
  std::string state_reason;
  double state_since_s{0};
  int step{0};                    ///< servo steps taken in this episode
  double frame_age_s{0};          ///< age of the frame the last decision used [s]
  double decision_latency_ms{0};  ///< pre-processing + ensemble + decision [ms]
  std::vector<double> var_position_mm2, var_rotation_rad;      ///< current autonomous segment
  std::vector<double> slope_position_mm2, slope_rotation_rad;  ///< u(t), t >= 1 (index 0 = u(1))
  MetaPolicyConfig meta;
  double progress1{
      std::nan("")};  ///< the segment's first-step progress ratio [-]; NaN until judged
  std::vector<int> request_steps, handover_steps;
  Eigen::Matrix3Xf current_cloud_m, goal_cloud_m;  ///< base frame [m], pre-processed
  Eigen::Vector3d grasp_point_m{Eigen::Vector3d::Zero()};
  std::vector<Eigen::Vector3d> tool_tips_m;
  std::vector<std::string> events;  ///< newest last
  bool arm_moving{false};
  bool paused{false};
  bool screen_hold{false};  ///< the console holds autonomy (screen too small, question open)
  bool teleop_following{false};
  std::optional<bool> operator_present;  ///< head sensor; unknown until its first sample
  bool presence_required{false};         ///< servo.surgeon.presence_required
  bool simulated_backend{false};
  std::string teleop_source;  ///< keyboard | simulated surgeon | master console
  std::string backend, scenario, policy;
  std::string policy_identity;  ///< Policy::identity(): the ensemble's directory and CRC
  bool finished{false};
  std::optional<bool> success;
  double final_distance_mm{0};       ///< full-resolution Chamfer of the judged view [mm]
  double final_node_distance_mm{0};  ///< sim ground truth (surface nodes) [mm]; NaN elsewhere
  std::string record_path;
};

struct SessionOptions {
  std::string run_dir;      ///< where the episode record goes (created)
  std::string config_file;  ///< the configuration the settings came from, for the record
  std::string scenario_name;
  /// The record's content identities of config_file, scenario_name and the thresholds file
  /// ("crc32 xxxxxxxx"; run::open_session fills them).
  std::string config_crc32, scenario_crc32, thresholds_crc32;
  BackendOptions backend;
  bool keyboard_teleop{
      true};  ///< console: the surgeon jogs; headless: the simulated surgeon drives
};

/// What a foot pedal is for (config: servo.surgeon, ros.pedal_*_topic).
enum class PedalAction { kAcknowledge, kHandBack };

class Session {
 public:
  /// @throw HardwareError without an arm or camera, ModelError without a policy, CloudError
  /// on a goal view the pre-processing rejects, FormatError when the record cannot be opened.
  Session(ServoSettings settings, Backend backend, std::unique_ptr<Policy> policy,
          SessionOptions options);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  /// One loop iteration (sense, decide, act). Returns false once the episode is finished.
  /// The ticking thread only (never while start() runs); takes the mutex briefly.
  bool tick();
  /// Runs tick() on a thread of its own, paced at servo.rate_hz. Any thread, once.
  void start();
  /// Stops and joins that thread. Any thread but the session's own.
  void stop();

  /// A consistent copy of what the screen shows. Any thread (takes the mutex).
  SessionSnapshot snapshot() const;

  // Surgeon inputs: queued, applied at the next tick. Any thread (each takes the mutex).
  void acknowledge();
  void hand_back();
  void estop();
  void resume();
  void set_paused(bool paused);
  /// One foot-pedal sample (its state now). Only the configured deliberate gesture that
  /// starts after the question counts (PedalGesture): acknowledge while REQUESTED or HOLD,
  /// hand back while TELEOP. Queued, applied at the next tick with the session's clock;
  /// thread-safe.
  void pedal(PedalAction action, bool pressed);
  /// The console's operator-present signal (dVRK head sensor). With
  /// servo.surgeon.presence_required, an acknowledgement or a hand-back counts only while it
  /// is true; every change is recorded. Thread-safe.
  void set_operator_present(bool present);
  /// The console holds autonomy while its screen cannot show the state (too small, a
  /// question open); no autonomous step is taken until it releases. Thread-safe.
  void set_screen_hold(bool held);
  /// Ends an unfinished episode that the user interrupted: the arm is held (a recorded
  /// transition to HOLD with `reason`) and the record ends with a summary line that says
  /// `interrupted`. The ticking thread only (or any once stop() returned). No effect on a
  /// finished episode.
  void interrupt(const std::string& reason);
  /// Keyboard jog in TELEOP (the simulated backend): any thread (the jog's own mutex).
  void jog(const Eigen::Vector3d& dpos_m, const Eigen::Vector3d& drot_rad);
  /// Queued as the inputs above. Any thread.
  void delegate_to_simulated_surgeon();
  /// Injects a fault into the simulator (its probe). The ticking thread only: the world is
  /// not thread-safe. @throw HardwareError on a backend without a simulation probe.
  void inject_fault(const std::string& fault, double value);

  /// Writes the state as JSON (snapshot key of the console); returns the path. Any thread.
  std::string write_state_json(const std::string& path) const;
  /// This episode's summary as it stands (the record's last line, summary.json). The
  /// ticking thread only (or any once stop() returned).
  io::EpisodeSummary summary() const;

  // The ticking thread only (or any once stop() returned); no lock. Elsewhere read
  // snapshot().
  SupervisorState state() const;
  int step() const;
  bool finished() const;
  const std::string& record_path() const;
  double now_s() const;

  struct Impl;  // public so that the implementation's helpers can name it

 private:
  std::unique_ptr<Impl> impl_;
};

/// The simulated surgeon at the console, for the runs without a person (headless, soak,
/// eval): answers a request after a reaction time and, when asked to, hands the arm back
/// after driving it for a while. Call before_tick() before every Session::tick().
class SurgeonDriver {
 public:
  struct Options {
    bool answers{true};               ///< false: never answers (the arm stays held)
    double acknowledge_after_s{1.0};  ///< reaction time [s, session clock]
    bool hand_back{false};   ///< hand back after teleop_for_s of TELEOP (also when not answering)
    double teleop_for_s{0};  ///< [s]
  };
  explicit SurgeonDriver(Options o) : o_(o) {}
  void before_tick(Session& session);
  bool requested() const { return steps_at_first_request_ >= 0; }
  /// The step count when the first request was seen (-1: none).
  int steps_at_first_request() const { return steps_at_first_request_; }

 private:
  Options o_;
  double requested_at_{-1}, teleop_at_{-1};
  int steps_at_first_request_{-1};
};

/// The pre-processing of the servo loop, from its settings (goal capture uses the same).
cloud::PreprocessOptions preprocess_options(const CloudSettings& settings);

}  // namespace tissueguard::loop

#pragma once
// The scripted headless mode: the same session as the console, driven by a YAML script of
// surgeon actions and fault injections, checked against expectations. Script format:
// docs/headless.md, examples in docs/examples/.
#include <Eigen/Core>
#include <csignal>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/core/supervisor.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/run/protocol_step.h"

namespace tissueguard::run {

struct ScriptEvent {
  std::optional<int> at_step;               ///< when the servo step count reaches this
  std::optional<double> at_time_s;          ///< or when the session clock passes this [s]
  std::optional<SupervisorState> at_state;  ///< or once the supervisor has been in this state
  double after_s{0};                        ///< ... for this long [s]
  std::string
      action;  ///< acknowledge | hand_back | estop | resume | delegate | fault | pedal | presence
  std::string fault;   ///< fault name for action = fault
  double value{0};     ///< fault duration or size
  std::string pedal;   ///< action pedal: acknowledge | hand_back
  bool pressed{true};  ///< action pedal: the pedal's state from now on
  bool present{true};  ///< action presence: the operator-present signal
  bool done{false};
};

struct Expectations {
  std::optional<bool> request;             ///< an intervention request happens (or not)
  std::optional<int> request_by_step;      ///< ... no later than this step
  std::optional<std::string> final_state;  ///< AUTONOMOUS | REQUESTED | TELEOP | HOLD | DONE
  std::optional<bool> success;
  std::optional<std::string> hold_reason_contains;  ///< a HOLD happened with this in its reason
  std::optional<int> max_steps_after_request;       ///< autonomous steps after the first request
};

/// The setup state before autonomy (GoalCapture): the surgeon shapes the tissue, the
/// view is captured as the goal, the arm returns to its start, autonomy starts on it.
struct CaptureStep {
  double teleop_s{1.0};             ///< the surgeon drives this long before the capture [s]
  std::string return_mode{"move"};  ///< move: on move_cp; surgeon: the script waits for it; none
  std::string directory;            ///< where goal-NNN.pcd go (default OUT/goals; relative to OUT)
};

struct HeadlessScript {
  std::string file;
  std::string config;    ///< config file (default: the default config)
  std::string scenario;  ///< scenario file (overrides the config's)
  /// A thresholds file from `calibrate` (relative to the script): replaces the config's
  /// meta-policy as servo.meta_policy.thresholds_file does (the supervised phase's).
  std::string thresholds;
  std::string backend{"sim"};
  std::string replay;  ///< backend replay: the episode record to feed back
  std::string goal;  ///< backend dvrk: the goal cloud (PCD/PLY, base frame; relative to the script)
  std::vector<Eigen::Vector3d>
      grasps_m;  ///< backend dvrk: grasp point per autonomous arm [m, base frame]
  std::optional<CaptureStep> capture;  ///< capture the goal at the robot first
  /// A trial list of captured goals (files, or directories of goal-*.pcd, relative to the
  /// script): for each, the arm returns to the goal's start pose and an episode runs on it
  /// in OUT/<goal name>/; OUT/trials.json sums them up.
  std::vector<std::string> goals;
  long trial_seed{1};
  std::string surgeon{"simulated"};    ///< simulated | none | scripted
  double acknowledge_after_s{1.0};     ///< simulated surgeon: answers a request after this [s]
  bool hand_back_after_teleop{false};  ///< simulated surgeon: hands back after driving this long
  double teleop_for_s{0};              ///< ... [s]
  int max_ticks{2000};                 ///< safety bound on loop iterations
  /// Bound on the episode's length on the session clock (the simulator's in fast mode) [s].
  std::optional<double> max_time_s;
  std::optional<ProtocolStep> protocol;  ///< with goals: the protocol's phase (default one)
  std::string mode;                      ///< meta-policy mode override (empty: config)
  std::optional<double> position_threshold_mm2;
  std::optional<double> rotation_threshold_rad;
  std::optional<bool> completion_check;  ///< the completion check on / off (unset: config)
  std::optional<double> completion_threshold_mm2;
  std::optional<bool> progress_check;  ///< the progress check on / off (unset: config)
  std::optional<double> progress_min_ratio;
  std::string steps;  ///< the slope check's steps: first | every | none (empty: config)
  std::optional<bool> view_check;  ///< the view check on / off (unset: config)
  std::optional<double> view_min_ratio;
  std::vector<ScriptEvent> events;
  Expectations expect;
};

/// Strict loader (ConfigError with file:line:key).
HeadlessScript load_headless_script(const std::string& path);

/// Whether `out_dir` is a protocol run directory that this script (a trial list) continues:
/// its summary.json says `protocol` and it holds trials.jsonl. Any other non-empty directory
/// is an earlier run that must not be written into.
bool continues_protocol_run(const HeadlessScript& script, const std::string& out_dir);

struct HeadlessResult {
  bool expectations_met{true};
  std::vector<std::string> failures;  ///< each failed expectation, in words
  std::string summary_path;
  std::string record_path;
  io::EpisodeSummary summary;  ///< the episode's summary (a trial list: the last trial's)
  std::string captured_goal;   ///< the goal file written by the capture step, if any
  std::vector<std::string> trial_records;  ///< a trial list: each episode record it wrote
  int trials_skipped{0};  ///< a trial list: goals whose row this phase already had (resumed)
  int ticks{0};           ///< loop iterations of the (last) episode
  double wall_s{0};       ///< wall time of the (last) episode's loop [s]
  int interrupted_by{0};  ///< the signal (SIGINT, SIGTERM) that ended the run early, or 0
};

/// Runs the script, writing DIR/episode.jsonl, DIR/summary.json (and DIR/final.png when the
/// renderer is built). SIGINT and SIGTERM end it between ticks with the arm held and an
/// `interrupted` summary (HeadlessResult::interrupted_by). Throws ConfigError / ModelError /
/// HardwareError on bad input.
HeadlessResult run_headless(const HeadlessScript& script, const std::string& out_dir);
}  // namespace tissueguard::run
namespace tissueguard::config {
struct AppConfig;
}
namespace tissueguard::run {
/// The same with the configuration already loaded (the script's config and scenario keys
/// are then ignored; cfg.scenario is used). Installs no signal handler: a non-zero
/// `*interrupt` (the signal's number) ends the run as above.
HeadlessResult run_headless(const HeadlessScript& script, config::AppConfig cfg,
                            const std::string& out_dir,
                            const volatile std::sig_atomic_t* interrupt = nullptr);

}  // namespace tissueguard::run

#pragma once
// The trial row: one trial's outcome as eval's runs (suites, rescores, protocol runs) keep it
// in trials.jsonl, its one writer and its one reader. The reader is strict: a key the writer
// always writes is required, so a renamed or missing key names the file, the trial and the
// key.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace tissueguard::run {

/// One trial's outcome.
struct TrialResult {
  std::string group;
  /// ensemble (the detection study), mc_dropout (the comparison) or oracle (the bound).
  std::string kind{"ensemble"};
  bool calibration{false};  ///< belongs to the calibration set
  std::string scenario;
  long seed{0};
  /// kind mc_dropout: the dropout rate and the suite group whose worlds it ran on.
  std::optional<double> mc_rate;
  std::string mc_of_group;
  bool alone_success{false};                        ///< the policy alone succeeded
  double alone_distance_mm{0};                      ///< full resolution: what success is judged on
  std::optional<double> alone_distance_sampled_mm;  ///< the same views, sampled to P points
  std::optional<double> alone_node_distance_mm;     ///< sim ground truth (surface nodes)
  std::optional<double> camera_floor_mm;            ///< two captures of the goal state
  std::optional<double> camera_floor_sampled_mm;
  int alone_steps{0};
  bool alone_torn{false};  ///< the simulated tissue tore in the policy-alone run
  bool alone_converged{
      false};  ///< stopped on the stopping rule (|p-hat| small), not the step limit
  bool alone_step_limited{false};  ///< ran out of steps before the stopping rule
  std::optional<double> u1_position_mm2, u1_rotation_rad;  ///< u(1)
  /// u(t) of the alone run for t = 1, 2, ... (its one autonomous segment): what a
  /// meta-policy that checks later steps (servo.meta_policy.steps) decides on. Empty in
  /// runs from before it was recorded.
  std::vector<double> slopes_position_mm2, slopes_rotation_rad;
  std::optional<double> var0_position_mm2, var0_rotation_rad;  ///< raw Var at t = 0
  /// Var_p at the alone run's last decided step: the completion check's score [mm^2].
  std::optional<double> var_final_position_mm2;
  /// The alone run's first-step progress, (|p-hat(0)| - |p-hat(1)|) / tool move: the
  /// progress check's score (none when the run did not get to t = 1 or barely moved) [-].
  std::optional<double> progress1;
  /// The alone run's view check scores: the view-goal distance at t = 0 [mm] and the view's
  /// progress at t = 1 and t = 2 (the share of that distance removed over the share of
  /// |p-hat(0)| covered) [-]; none where not reached or not judgeable, and in runs from
  /// before they were recorded.
  std::optional<double> view_distance0_mm, view_progress1, view_progress2;
  /// |p-hat(0)| of the alone run [mm]: how far the ensemble predicts the goal at t = 0 (none
  /// in rows from before it was recorded).
  std::optional<double> p_hat0_mm;
  /// The alone run's first step at which its failure became irreversible on the ground truth
  /// (irreversible_step below); none when it never did or there is no ground truth.
  std::optional<int> irreversible_step;
  /// Whether the row carries irreversible_step (false: a row from before it was recorded).
  bool irreversible_recorded{true};
  bool system_success{false};  ///< with the meta-policy and the simulated surgeon
  bool requested{false};       ///< for the configured mode
  /// The step of the request: of a slope check (1, or a later checked step), or the stopping
  /// step (the completion check, the step limit).
  std::optional<int> requested_at_step;
  double system_distance_mm{0};
  /// The run with the meta-policy requesting (at t = 1, or at the stopping step for the
  /// completion check) and the simulated surgeon finishing (made when requested, or for
  /// every trial with `system_runs: all`: unrequested trials are handed over at t = 1).
  std::optional<bool> surgeon_success;
  /// The step that run was handed over at (runs from before it was recorded: 1).
  std::optional<int> surgeon_handover_step;
  std::optional<double> surgeon_distance_mm;
  std::optional<double> surgeon_distance_sampled_mm;
  std::optional<double> surgeon_node_distance_mm;
  /// The run handed over where the loop stopped on its rule (the completion check's hand-over;
  /// made when the check requests, or for every stopped trial with `system_runs: all`).
  std::optional<bool> stop_surgeon_success;
  std::optional<double> stop_surgeon_distance_mm;
  std::optional<double> stop_surgeon_node_distance_mm;
  std::string run_dir;
  /// kind repeat: which draw of the same world (1, 2, ...; the trial itself is draw 0).
  int noise_draw{0};
  /// A protocol trial on captured goals (headless `goals:` with `protocol:`): calibration (the
  /// policy alone) or supervised (the meta-policy live, the surgeon answering); empty for a
  /// simulated suite's trial. Its request is the live one (see confusion_for).
  std::string phase;
  std::string goal_file;  ///< the captured goal the trial ran on
  /// What decided alone_success: camera (the full-resolution measure on the robot's view),
  /// operator (the operator's verdict), none (no label run).
  std::string label;
  std::optional<bool> camera_success;    ///< protocol: the camera's verdict on the label run
  std::optional<bool> operator_success;  ///< protocol: the operator's, when asked
  /// Part of the detection study (calibration, Table I, AUROC): the ensemble's trials.
  bool detection_trial() const { return kind == "ensemble"; }
};

/// How badly the policy alone missed, judged on the simulator's ground truth (the surface
/// nodes), not on the camera. The cut points come from the floors (docs/evaluation.md): a
/// policy that drives the translation exactly and never rotates ends within 2.5 mm at the
/// 95th percentile, which the camera cannot tell from the goal; one whose every step errs by
/// 4 mm per axis ends within 4.8 mm. Beyond that the tissue is somewhere else.
enum class Severity {
  kUnknown,       ///< no ground truth (a robot trial)
  kClearSuccess,  ///< nodes within kClearSuccessNodeMm, stopped on the rule, no tear
  kNearMiss,      ///< nodes within kGrossFailureNodeMm, no tear (or the step limit within the clear
                  ///< cut)
  kGrossFailure,  ///< a tear, nodes beyond kGrossFailureNodeMm, or the step limit beyond the clear
                  ///< cut
};
inline constexpr double kClearSuccessNodeMm = 3.0;
inline constexpr double kGrossFailureNodeMm = 5.0;
Severity severity(const TrialResult& r);
const char* to_string(Severity s);  ///< clear_success | near_miss | gross_failure | unknown
/// The outcome judged on the nodes: a clear success (none without ground truth).
std::optional<bool> node_success(const TrialResult& r);

/// One step of the alone run's record on the ground truth: the commands sent so far and the
/// surface nodes' distance to the goal state then [mm].
struct NodeSample {
  int step{0};
  double node_distance_mm{0};
};
/// How far the nodes must move away from the goal, above the closest they came, before the
/// failure counts as irreversible [mm]. From the floors (docs/evaluation.md, "When a failure
/// became irreversible"): the oracle whose every step errs by 4 mm per axis, a loop that keeps
/// correcting, moves away from its closest by at most 5.1 mm, so 6 mm never fires on it.
inline constexpr double kIrreversibleRiseMm = 6.0;
/// The first step at which the alone run's failure became irreversible: the tear
/// (`torn_at_step`, the step it was first seen at), or the first sample beyond
/// kGrossFailureNodeMm and more than kIrreversibleRiseMm above the least node distance of the
/// samples before it, whichever comes first; none when neither happens. `samples` in step order.
std::optional<int> irreversible_step(const std::vector<NodeSample>& samples,
                                     std::optional<int> torn_at_step);

/// The row of `r` (trials.jsonl, and summary.json's episodes start from it).
nlohmann::json trial_to_json(const TrialResult& r);
/// The trial of a row; a missing key or one of another type is a FormatError naming `where`.
TrialResult trial_from_json(const nlohmann::json& j, const std::string& where);

/// Reads trials.jsonl from an eval run directory.
std::vector<TrialResult> read_trials(const std::string& run_dir);

/// The rows of the detection study's held-out trials (kind ensemble, not calibration).
std::vector<TrialResult> held_out_detection_trials(const std::vector<TrialResult>& rows);
/// Which world a row ran, for messages and for matching runs: "group seed N (kind[ draw D]
/// [ rate R])".
std::string world_name(const TrialResult& r);

}  // namespace tissueguard::run

#pragma once
// Evaluation suites: many simulated trials, each run with the policy alone (to know whether
// an intervention was needed) and, when the meta-policy requests, again with the simulated
// surgeon (the system outcome). Writes trials.jsonl, summary.json, Table I in markdown and
// the figures. See docs/evaluation.md.
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/core/calibration.h"
#include "tissueguard/core/meta_policy.h"

namespace tissueguard::run {

struct SuiteGroup {
  std::string name;      ///< e.g. "in-distribution", "chicken"
  std::string scenario;  ///< scenario file
  int trials{1};
  long first_seed{1};
  bool calibration{false};  ///< part of the calibration set
  /// ensemble: the shipped networks (the detection study); oracle: the exact motion to the
  /// goal waypoints with optional action noise (the world's upper bound, sim only).
  std::string policy{"ensemble"};
  double oracle_noise_translation_mm{0};  ///< oracle: per-axis action noise sigma [mm]
  double oracle_noise_rotation_deg{0};    ///< oracle: per-axis rotation noise sigma [deg]
  bool oracle_translation_only{false};    ///< oracle: never rotate
  /// The detector's noise floor: each trial also runs noise_draws - 1 more times alone, the
  /// same world under other camera-noise and sampling draws (sim.seed, policy.seed), as
  /// `repeat` rows outside the detection study (summary.json detector_noise).
  int noise_draws{1};
};

/// What a suite's held-out results are held to (the report shows them beside the paper's
/// goals); a negative value: no target.
struct SuiteTargets {
  double system_success{-1};  ///< measured system success, with the simulated surgeon [-]
  double autonomy{-1};        ///< TN / (TN + FP) [-]
  double auroc_u1{-1};        ///< AUROC of u(1), position [-]
  std::string alone_group;    ///< the group whose policy-alone success is held to alone_success
  double alone_success{-1};   ///< [-]
};

struct Suite {
  std::string file;
  std::string name;
  std::string config;  ///< config file (default config when empty)
  std::string thresholds;  ///< thresholds YAML written by calibrate (optional)
  std::vector<SuiteGroup> groups;
  /// requested: the surgeon run only for requested trials; all: for every trial, so that
  /// `rescore` can evaluate other thresholds exactly without simulating again.
  std::string system_runs{"requested"};
  std::vector<double> mc_dropout_rates;  ///< MC-dropout comparison on groups marked mc
  /// One model directory per rate, trained with that dropout rate (tissueguard train
  /// --dropout); empty: member 0 of the ensemble with dropout switched on at test time only.
  std::vector<std::string> mc_dropout_models;
  std::vector<std::string> mc_groups;
  int workers{0};  ///< parallel trials, 0 = all cores
  SuiteTargets targets;
};

Suite load_suite(const std::string& path);

/// One trial's outcome.
struct TrialResult {
  std::string group;
  /// ensemble (the detection study), mc_dropout (the comparison) or oracle (the bound).
  std::string kind{"ensemble"};
  bool calibration{false};         ///< belongs to the calibration set
  std::string scenario;
  long seed{0};
  /// kind mc_dropout: the dropout rate and the suite group whose worlds it ran on.
  std::optional<double> mc_rate;
  std::string mc_of_group;
  bool alone_success{false};       ///< the policy alone succeeded
  double alone_distance_mm{0};     ///< full resolution: what success is judged on
  std::optional<double> alone_distance_sampled_mm;  ///< the same views, sampled to P points
  std::optional<double> alone_node_distance_mm;     ///< sim ground truth (surface nodes)
  std::optional<double> camera_floor_mm;            ///< two captures of the goal state
  std::optional<double> camera_floor_sampled_mm;
  int alone_steps{0};
  bool alone_torn{false};          ///< the simulated tissue tore in the policy-alone run
  bool alone_converged{false};     ///< stopped on the stopping rule (|p-hat| small), not the step limit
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
  bool system_success{false};      ///< with the meta-policy and the simulated surgeon
  bool requested{false};           ///< for the configured mode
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

struct EvalOptions {
  std::string out_dir;
  int soak_episodes{0};
  std::function<void(int done, int total, const std::string& what)> progress;
};

/// What the outputs of a run say about where it came from.
struct RunInfo {
  std::string suite, suite_file, thresholds_file, rescored_from;
  MetaPolicyConfig meta;
  std::vector<std::string> groups;  ///< in suite order
  nlohmann::json mc_dropout_models = nlohmann::json::array();
  nlohmann::json group_info = nlohmann::json::object();  ///< group name -> policy, oracle noise
  nlohmann::json targets = nlohmann::json::object();  ///< the suite's targets (absent: left out)
  /// A protocol run on captured goals: backend, phases, label (null: a simulated suite).
  nlohmann::json protocol;
  double success_chamfer_mm{0};
};

/// Writes an eval run directory: trials.jsonl (the trial schema, one writer), summary.json,
/// table.md and the figures. The one writer for suites, rescores and protocol runs, so that
/// `calibrate --trials` and `eval --report` read all of them alike. Throws OutputError.
void write_run(const std::vector<TrialResult>& results, const RunInfo& info,
               const std::string& out_dir);

struct HeadlessResult;
/// The policy-alone fields of `r` (outcome, distances, Var(0), u(1), u(t), the checks'
/// scores) from an alone run's summary and record.
void fill_alone(TrialResult& r, const HeadlessResult& alone);
/// The surgeon-run fields of `r` from a run the meta-policy handed over.
void fill_surgeon(TrialResult& r, const HeadlessResult& system);

/// Runs the suite; returns the results (also written under out_dir).
std::vector<TrialResult> run_suite(const Suite& suite, const EvalOptions& options);

/// The step at which the meta-policy requests in trial `r` (the alone run's record), in the
/// loop's order: the first checked step t whose u(t) violates (t = 1 only unless
/// `meta.steps` checks later ones), 1 when the progress check fails, the stopping step when
/// the completion check fails (at a stop on the rule or at the step limit); nullopt: no
/// request.
std::optional<int> request_step(const TrialResult& r, const MetaPolicyConfig& meta);

/// The confusion counts with the metrics of compute_metrics and the 95 % Wilson intervals
/// of the three success rates (`<name>_ci95`: [lo, hi]); a ratio or interval with an empty
/// denominator is null. The one writer of this object (summary.json, `tissueguard metrics`).
nlohmann::json metrics_json(const Confusion& c);

/// When the failing trials of `results` (the policy alone failed) were handed to the surgeon:
/// `at_first_step` (the u(1) check), `at_later_step` (a later step's slope check, before the
/// stop), `at_stop` (where the loop stopped on its rule: the completion check),
/// `at_step_limit`, `missed`, with `failures` and `median_request_step` (null when none was
/// requested). How early matters as much as whether: a failure caught at
/// t = 1 spares the tissue the arm's remaining steps. The one writer of summary.json's
/// `failure_hand_overs`.
nlohmann::json failure_hand_overs_json(const std::vector<TrialResult>& results);

/// Detection by policy on the same worlds (the paper's ensemble against MC dropout): for the
/// suite's MC-dropout comparison groups, the AUROCs of auroc_json over the ensemble's trials
/// of those groups and over each rate's MC-dropout runs of them, each judged on its own
/// policy-alone outcome. An array of {policy, rate (null: the ensemble), trials, failures,
/// auroc}; empty without MC-dropout runs (or runs from before mc_rate was recorded). The one
/// writer of summary.json's `detection_by_policy`.
nlohmann::json detection_by_policy_json(const std::vector<TrialResult>& results);

/// The detector's own noise (suite groups with noise_draws > 1): for Var_p(0), Var_p(1),
/// u_p(1), Var_R(0), u_R(1) and the final distance, the spread within one world (pooled
/// standard deviation over its draws) against the difference between the worlds the policy
/// alone failed and those it finished (mean of the per-world means), and their ratio (the
/// signal-to-noise ratio); also how many worlds' draws disagree on the outcome. The one
/// writer of summary.json's `detector_noise` (null without repeats).
nlohmann::json detector_noise_json(const std::vector<TrialResult>& results);

/// The AUROCs of the detection scores over `results` (failure = the policy alone failed), each
/// with its DeLong interval: u(1) and raw Var(0) per component, Var_p at the stop, the first
/// step's progress, and trivial baselines (steps taken, raw Var_p(1), random). The one writer
/// of summary.json's `auroc`.
nlohmann::json auroc_json(const std::vector<TrialResult>& results);

/// Confusion counts of a result set for a mode and thresholds (score > threshold = request).
Confusion confusion_for(const std::vector<TrialResult>& results, const MetaPolicyConfig& meta);

/// Re-evaluates an eval run (made with `system_runs: all`) with other thresholds: requests,
/// system outcomes, Table I, metrics and figures, without simulating again. Writes out_dir
/// like run_suite does. Throws FormatError when a newly requested trial has no surgeon run.
std::vector<TrialResult> rescore_run(const std::string& run_dir, const std::string& thresholds_file,
                                     const std::string& out_dir);

/// Reads trials.jsonl from an eval run directory.
std::vector<TrialResult> read_trials(const std::string& run_dir);

}  // namespace tissueguard::run

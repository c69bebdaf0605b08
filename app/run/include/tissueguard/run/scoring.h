#pragma once
// Scoring an eval run's trials: where the meta-policy requests, the system outcome, the
// confusion counts and their metrics, the AUROCs, the hand-overs of the failures, detection
// by policy, the detector's noise floor and the per-group statistics. Pure functions of the
// trial rows (no simulation, no files): suites, rescores, protocol runs and `calibrate` score
// alike. See docs/evaluation.md.
#include <iterator>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/core/calibration.h"
#include "tissueguard/core/meta_policy.h"
#include "tissueguard/run/trial.h"

namespace tissueguard::run {

/// Whether the trial's request hands over where the loop stopped (the completion check, the
/// step limit, or a slope check at that same step) rather than at t = 1 or a later step.
bool handed_over_at_stop(const TrialResult& r);
/// The system outcome (system_success, system_distance_mm): the surgeon run's when
/// requested, the policy alone's otherwise.
void set_system_outcome(TrialResult& r);
/// Whether the trial has the surgeon run its request needs (none needed when unrequested).
bool has_surgeon_run(const TrialResult& r);

/// The step at which the meta-policy requests in trial `r` (the alone run's record), in the
/// loop's order: the first checked step t whose u(t) violates (t = 1 only unless
/// `meta.steps` checks later ones), 1 when the progress check fails, the stopping step when
/// the completion check fails (at a stop on the rule or at the step limit); nullopt: no
/// request.
std::optional<int> request_step(const TrialResult& r, const MetaPolicyConfig& meta);

/// Confusion counts of a result set for a mode and thresholds (score > threshold = request).
Confusion confusion_for(const std::vector<TrialResult>& results, const MetaPolicyConfig& meta);

/// A 95 % interval as [lo, hi], or null where it is undefined.
nlohmann::json interval_json(const Interval& i);

/// The detection score of each trial that has one, with its outcome (failed = the policy
/// alone failed): u(1) (`slope`) or raw Var(0), of the position or the rotation.
std::vector<ScoredTrial> scored_trials(const std::vector<TrialResult>& rs, bool position,
                                       bool slope);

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

/// Detection judged on the ground truth (simulated trials with surface nodes): for each
/// severity class (trial.h) the trials, the camera's verdict on them, and how many were handed
/// to the surgeon by step 1, by step 2 and at all; the system success judged on the nodes (a
/// hand-over counts the surgeon run's nodes) with its interval and the autonomy (TN / (TN +
/// FP) with the clear successes as the trials not needing the surgeon); and the
/// deadline curve, the node-judged system success when only hand-overs by step k count
/// (k = 1 .. the most steps a trial took; later ones leave the arm alone); and each class's
/// representative, the trial at its median node distance, with its alone run's final view
/// (`picture`, <run_dir>/alone/final.png). The rule's cut points are named. The one writer of
/// summary.json's `severity` (null without ground truth).
nlohmann::json severity_json(const std::vector<TrialResult>& results);

/// One of the early-detection study's goals (its issue, set before the study), on the nodes'
/// label.
struct DetectionGoal {
  const char* what;
  bool at_least;  ///< true: the measured rate must reach it; false: stay at or below it
  double goal;
};
/// The four goals, in the order of detection_goal_values.
inline constexpr DetectionGoal kDetectionGoals[] = {
    {"gross failures handed over by step 2", true, 0.80},
    {"clear successes handed over by step 2", false, 0.15},
    {"system success judged on the nodes", true, 0.95},
    {"autonomy, the clear successes left to the robot", true, 0.85},
};
inline constexpr std::size_t kDetectionGoalCount = std::size(kDetectionGoals);
/// Each goal's measured rate from severity_json's object (nullopt where its class has no
/// trials or `severity` is null).
std::vector<std::optional<double>> detection_goal_values(const nlohmann::json& severity);
/// Whether `value` is on the goal's side.
bool detection_goal_met(const DetectionGoal& g, double value);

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

/// Var_p(t) of the alone run for t = 0, 1, ...: Var_p(0) plus the u_p(t) summed up to t (the
/// record's own Var_p(t), to rounding); empty without Var_p(0). From u_p(1) alone in rows
/// from before u(t) was kept.
std::vector<double> position_variances(const TrialResult& r);
/// The least-squares slope of Var_p(t) over t = 0 .. k [mm^2/step] (k >= 1; k = 1 is u_p(1)):
/// a slope over k steps, less noisy than one step's difference. None when the run did not get
/// to t = k. An offline score, never in the loop.
std::optional<double> variance_ls_slope(const TrialResult& r, int k);
/// u_p(t) / Var_p(t - 1) [1/step], t >= 1: the slope relative to the spread it starts from.
/// None when not reached or Var_p(t - 1) is not positive. An offline score.
std::optional<double> normalised_slope(const TrialResult& r, int t);

/// The AUROCs of the detection scores over `results` (failure = the policy alone failed), each
/// with its DeLong interval: u(1) and raw Var(0) per component, Var_p at the stop, the first
/// step's progress, the view check's shortfall at t = 1 and 2, the offline slope estimators
/// (variance_ls_slope for k = 2, 3; normalised_slope for t = 1, 2), and trivial baselines
/// (steps taken, raw Var_p(1), the view distance at t = 0, random). The one writer of
/// summary.json's `auroc`.
nlohmann::json auroc_json(const std::vector<TrialResult>& results);

/// When the gross failures (severity, trial.h) of `results` became irreversible against when
/// the configured meta-policy requested: of those with an irreversible step, requested before
/// it, at it, after it, or not at all; the lead times (irreversible step - request step) of
/// those requested; the gross failures without one (stalls short of the goal, never torn) and
/// how many of them were requested; any trial of another class with an irreversible step
/// (the rule misfiring); and each gross failure's steps. Rows from before the step was
/// recorded are counted apart. The one writer of summary.json's `lead_time` (null without
/// ground truth).
nlohmann::json lead_time_json(const std::vector<TrialResult>& results);

/// The early scores side by side: each with the step it is known at, its AUROC with DeLong's
/// interval against the gross failures (severity, trials with ground truth) and against the
/// camera's failures, and for each label whether it beats the best trivial score known by
/// the same step (view distance at t = 0, random; steps taken is known only at the end): the
/// paired DeLong difference of the two AUROCs on the trials both score, with its interval;
/// it beats the baseline when that interval lies above zero. The one writer of summary.json's
/// `levers`.
nlohmann::json levers_json(const std::vector<TrialResult>& results);

/// Median, 95th percentile, min, max and count (`n`) of the finite values; `{n: 0}` alone
/// when there is none.
nlohmann::json spread_json(std::vector<double> v);

/// The policy alone in one group (`sel`, not empty): successes with their interval, torn and
/// stopped trials, the success on the node distance and on the old sampled measure, and the
/// final distances' spreads. The one writer of summary.json's alone_success_by_group rows.
nlohmann::json group_stats_json(const std::string& name, const std::vector<const TrialResult*>& sel,
                                double threshold_mm);

/// What the measure itself scores: two captures of the same goal state (camera noise), and
/// where the simulated surgeon ends (it drives the exact goal waypoints from t = 1). The one
/// writer of summary.json's `floor`.
nlohmann::json floor_json(const std::vector<TrialResult>& results);

}  // namespace tissueguard::run

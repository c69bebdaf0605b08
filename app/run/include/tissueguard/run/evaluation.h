#pragma once
// An eval run directory: trials.jsonl (the trial rows), summary.json, Table I in markdown and
// the figures, written by one writer for suites (suite.h), rescores and protocol runs; the
// policy-alone and surgeon fields of a trial from its headless runs; and the rescore of a run
// with other thresholds. The scores are scoring.h's. See docs/evaluation.md.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tissueguard/core/meta_policy.h"
#include "tissueguard/loop/servo_settings.h"
#include "tissueguard/run/scoring.h"
#include "tissueguard/run/trial.h"

namespace tissueguard::run {

/// What the outputs of a run say about where it came from.
struct RunInfo {
  std::string suite, suite_file, thresholds_file, rescored_from;
  MetaPolicyConfig meta;
  /// The loop's levers the trials ran with (loop_levers_json); null: not recorded (a run
  /// from before they were).
  nlohmann::json loop;
  /// A pooled rescore: each run's own held-out detection figures (pooled_samples_json), so the
  /// page shows how far two samples of one policy differ; null otherwise.
  nlohmann::json samples;
  std::vector<std::string> groups;  ///< in suite order
  nlohmann::json mc_dropout_models = nlohmann::json::array();
  nlohmann::json group_info = nlohmann::json::object();  ///< group name -> policy, oracle noise
  nlohmann::json targets = nlohmann::json::object();     ///< the suite's targets (absent: left out)
  /// A protocol run on captured goals: backend, phases, label (null: a simulated suite).
  nlohmann::json protocol;
  double success_chamfer_mm{0};
};

/// summary.json's `loop`: the settings a lever changes (the step limit, the gain, the input
/// draws, the steps per episode, the stopping rule).
nlohmann::json loop_levers_json(const loop::ServoSettings& servo);

/// summary.json's `samples`: for each named part of a pool (`run`, its rows `rows`), its
/// held-out detection trials and each of kDetectionGoals' measured values with the counts
/// behind the rates.
nlohmann::json pooled_samples_json(
    const std::vector<std::pair<std::string, std::vector<TrialResult>>>& parts);

/// Writes an eval run directory: trials.jsonl (the trial schema, one writer), summary.json,
/// table.md and the figures. The one writer for suites, rescores and protocol runs, so that
/// `calibrate --trials` and `eval --report` read all of them alike. Throws OutputError.
void write_run(const std::vector<TrialResult>& results, const RunInfo& info,
               const std::string& out_dir);

struct HeadlessResult;
/// The policy-alone fields of `r` (outcome, distances, Var(0), u(1), u(t), the checks'
/// scores) from an alone run's summary and record.
void fill_alone(TrialResult& r, const HeadlessResult& alone);
/// The fields of `r` read from the alone run's record (`record_path`, its episode.jsonl) beyond
/// its summary: u(t) of its first autonomous segment, |p-hat(0)|, and the irreversible step
/// from the step lines' node distances and the summary's tear (none without ground truth).
/// Throws FormatError for a line the record schema refuses.
void read_alone_record(const std::string& record_path, TrialResult& r);
/// The surgeon-run fields of `r` from a run the meta-policy handed over.
void fill_surgeon(TrialResult& r, const HeadlessResult& system);

/// The stop-surgeon fields of `r` from a run handed over where the loop stopped.
void fill_stop_surgeon(TrialResult& r, const HeadlessResult& at_stop);

/// Re-evaluates an eval run (made with `system_runs: all`) with other thresholds: requests,
/// system outcomes, Table I, metrics and figures, without simulating again. Writes out_dir
/// like run_suite does. `pooled`: more runs of other worlds scored with it as one (two
/// held-out samples of one policy); each must have run the same ensemble and loop settings
/// and judge success alike, and no world may be in two of them. Throws FormatError naming the
/// run and what differs, or when a newly requested trial has no surgeon run.
std::vector<TrialResult> rescore_run(const std::string& run_dir, const std::string& thresholds_file,
                                     const std::string& out_dir,
                                     const std::vector<std::string>& pooled = {});

}  // namespace tissueguard::run

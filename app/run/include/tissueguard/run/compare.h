#pragma once
// Two eval runs of the same worlds side by side (a lever against the shipped default, or a
// second sample of the same policy): the early-detection study's goals and the camera's
// rates of each, the difference with a paired bootstrap interval (the worlds resampled
// together, so what the two runs share cancels), and the early scores' AUROCs of each.
// Pure functions of the trial rows; `tissueguard eval --compare` writes them. See
// docs/evaluation.md.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tissueguard/run/trial.h"

namespace tissueguard::run {

struct CompareOptions {
  int resamples{2000};        ///< bootstrap resamples of the worlds [-]
  std::uint64_t seed{20221};  ///< the resampling's seed (the same rows give the same intervals)
};

/// The held-out detection trials of `a` and `b` (kind ensemble, not calibration) matched by
/// group and seed, compared: `goals` (each of kDetectionGoals with a, b, b - a and its paired
/// 95 % interval), `goals_met` ([a, b]), `camera` (the policy alone's success, the system's
/// and the autonomy on the camera's label, likewise), `early_scores` (levers_json's AUROCs of
/// each run against the gross failures and the camera's), `trials` and the resampling. Throws
/// FormatError naming the first world one run has and the other lacks, or when none is held
/// out. The one writer of the comparison's JSON.
nlohmann::json compare_runs(const std::vector<TrialResult>& a, const std::vector<TrialResult>& b,
                            const CompareOptions& options = {});

/// The comparison as a markdown page, run `a` named `name_a` and `b` `name_b`; the one reader
/// of compare_runs' JSON.
std::string comparison_markdown(const nlohmann::json& comparison, const std::string& name_a,
                                const std::string& name_b);

}  // namespace tissueguard::run

// tissueguard calibrate: thresholds for the meta-policy from recorded trials.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "command.h"
#include "tissueguard/core/calibration.h"
#include "tissueguard/core/meta_policy.h"
#include "tissueguard/io/output.h"
#include "tissueguard/run/scoring.h"

namespace tissueguard::cli {
namespace {

int run(Args& args) {
  const std::string trials_dir = args.require("trials");
  const std::string out = args.require("out");
  const std::string mode = args.get_or("mode", "position");
  auto p_fail = args.get_double_opt("p-fail-fp", {0.0, 1.0});
  auto budget = args.get_double_opt("budget", {0.0, 1.0});
  auto alpha = args.get_double_opt("alpha", {0.0, 1.0, true, true});
  const bool all = args.flag("all-trials");
  const bool completion = args.flag("completion");
  const bool progress = args.flag("progress");
  const bool view = args.flag("view");
  const std::string label = args.get_or("label", "camera");
  const std::string steps = args.get_or("steps", "first");
  const bool force = args.flag("force");
  args.finish();
  if (steps != "first" && steps != "every" && steps != "none")
    throw UsageError("--steps must be first, every or none");
  const bool slope_check = steps != "none";
  if (!slope_check && !view && !progress && !completion)
    throw UsageError("--steps none leaves no check to fit: add --view, --progress or --completion");
  if (label != "camera" && label != "nodes") throw UsageError("--label must be camera or nodes");
  const std::string trials_file = trials_dir + "/trials.jsonl",
                    summary_file = trials_dir + "/summary.json";
  io::check_output_file(out, "--out", {trials_file, summary_file}, force);
  if ((p_fail ? 1 : 0) + (budget ? 1 : 0) + (alpha ? 1 : 0) > 1)
    throw UsageError("give one of --p-fail-fp, --budget, --alpha");
  if (mode != "position" && mode != "rotation" && mode != "both" && mode != "either")
    throw UsageError("--mode must be position, rotation, both or either");
  const double p = p_fail.value_or(0.5);
  auto trials = run::read_trials(trials_dir);
  std::vector<run::TrialResult> used;
  for (const auto& t : trials)
    if ((all || t.calibration) && t.detection_trial()) used.push_back(t);
  if (used.empty())  // no calibration group marked: every trial of the detection study
    for (const auto& t : trials)
      if (t.detection_trial()) used.push_back(t);
  // Whether a trial needed the surgeon: the camera's verdict (what a robot has), or in
  // simulation the surface nodes' (anything but a clear success).
  auto needed = [&](const run::TrialResult& t) {
    if (label == "camera") return !t.alone_success;
    const auto ok = run::node_success(t);
    if (!ok)
      throw UsageError(trials_dir + ": trial " + t.group + " seed " + std::to_string(t.seed) +
                       " has no ground truth (--label nodes needs simulated trials)");
    return !*ok;
  };
  nlohmann::json report = {{"trials", used.size()}, {"source", trials_dir}, {"label", label}};
  // One fitting method for every score: nullopt when a conformal guarantee is impossible.
  auto fit = [&](const std::vector<ScoredTrial>& s, const char* what) -> std::optional<double> {
    if (alpha) {
      auto q = conformal_threshold(s, *alpha);
      if (!q)
        std::cerr << "calibrate: too few failure trials for a guarantee at alpha = " << *alpha
                  << " (" << what << "); every trial would have to be requested\n";
      return q;
    }
    if (budget) return calibrate_budget(s, *budget).threshold;
    return calibrate_cost(s, p).threshold;
  };
  double th[2] = {-0.310, -0.487};
  for (int c = 0; c < 2; ++c) {
    std::vector<ScoredTrial> s;
    for (const auto& t : used) {
      auto v = c == 0 ? t.u1_position_mm2 : t.u1_rotation_rad;
      if (v) s.push_back({*v, needed(t)});
    }
    if (s.empty())
      throw UsageError(trials_dir + ": no trial reached t = 1 (no slope to calibrate)");
    const char* comp = c == 0 ? "position" : "rotation";
    // Without the slope check its thresholds decide nothing: its ranking is still reported.
    if (!slope_check) {
      report[comp] = {{"threshold", nullptr}, {"auroc", roc_auc(s)}};
      continue;
    }
    const auto fitted = fit(s, comp);
    if (!fitted) return kExitFailed;
    th[c] = *fitted;
    const Confusion cf = confusion_at(s, th[c]);
    const Metrics m = compute_metrics(cf);
    report[comp] = {{"threshold", th[c]},
                    {"tp", cf.tp},
                    {"fp", cf.fp},
                    {"fn", cf.fn},
                    {"tn", cf.tn},
                    {"fpr", std::isfinite(m.fpr) ? nlohmann::json(m.fpr) : nlohmann::json(nullptr)},
                    {"fnr", std::isfinite(m.fnr) ? nlohmann::json(m.fnr) : nlohmann::json(nullptr)},
                    {"auroc", roc_auc(s)}};
  }
  MetaPolicyConfig meta;
  meta.mode = threshold_mode_from_string(mode);
  meta.position_threshold_mm2 = th[0];
  meta.rotation_threshold_rad = th[1];
  // The u(1) thresholds at every step: the later checks fitted below see what those leave,
  // which needs each trial's u(t) after t = 1.
  meta.steps = check_steps_from_string(steps);
  if (meta.steps == CheckSteps::kEvery)
    for (const auto& t : used)
      if (t.alone_steps > 1 && t.slopes_position_mm2.empty())
        throw UsageError(trials_dir + ": trial " + t.group + " seed " + std::to_string(t.seed) +
                         " has no u(t) after t = 1 (run the suite again with this version)");
  // A later check is fitted by the same method on the trials the earlier checks leave
  // (`score`: a trial's score where it reaches the check). The threshold and its report.
  auto fit_on_the_rest = [&](const char* what, const char* needs,
                             auto score) -> std::optional<std::pair<double, nlohmann::json>> {
    std::vector<ScoredTrial> s;
    for (const auto& t : used)
      if (!run::request_step(t, meta))
        if (const std::optional<double> v = score(t)) s.push_back({*v, needed(t)});
    if (s.empty())
      throw UsageError(trials_dir + ": no trial left to the " + what + " has " + needs +
                       " (run the suite again with this version)");
    const auto fitted = fit(s, what);
    if (!fitted) return std::nullopt;
    const Confusion cf = confusion_at(s, *fitted);
    return std::pair{*fitted, nlohmann::json{{"trials", s.size()},
                                             {"tp", cf.tp},
                                             {"fp", cf.fp},
                                             {"fn", cf.fn},
                                             {"tn", cf.tn},
                                             {"auroc", roc_auc(s)}}};
  };
  // The view check at t = 1, 2, on what the slope check leaves (the loop makes it next). Its
  // score is the shortfall -ratio at the first judged step that falls short the most: the
  // least of the two ratios it judges, so the least ratio is the threshold's negative.
  if (view) {
    const double min_distance = meta.view_min_distance_mm;
    const auto r =
        fit_on_the_rest("view check", "its view progress",
                        [min_distance](const run::TrialResult& t) -> std::optional<double> {
                          if (!t.view_distance0_mm || *t.view_distance0_mm < min_distance)
                            return std::nullopt;
                          std::optional<double> least;
                          for (const auto& v : {t.view_progress1, t.view_progress2})
                            if (v) least = least ? std::min(*least, *v) : *v;
                          if (!least) return std::nullopt;
                          return -*least;
                        });
    if (!r) return kExitFailed;
    meta.view_check = true;
    meta.view_min_ratio = -r->first;
    report["view"] = r->second;
    report["view"]["min_ratio"] = meta.view_min_ratio;
  }
  // The progress check at t = 1, on what the u(1) check leaves. Its score is the shortfall
  // -ratio (a request above the threshold), so the least ratio is the threshold's negative.
  if (progress) {
    const auto r = fit_on_the_rest("progress check", "its first-step progress",
                                   [](const run::TrialResult& t) -> std::optional<double> {
                                     if (!t.progress1) return std::nullopt;
                                     return -*t.progress1;
                                   });
    if (!r) return kExitFailed;
    meta.progress_check = true;
    meta.progress_min_ratio = -r->first;
    report["progress"] = r->second;
    report["progress"]["min_ratio"] = meta.progress_min_ratio;
  }
  // The completion check where the loop stopped on its rule (only those trials reach it),
  // on what the checks at t = 1 leave.
  double completion_th = meta.completion_threshold_mm2;
  if (completion) {
    const auto r = fit_on_the_rest("completion check", "Var_p at its stopping step",
                                   [](const run::TrialResult& t) -> std::optional<double> {
                                     if (!t.alone_converged) return std::nullopt;
                                     return t.var_final_position_mm2;
                                   });
    if (!r) return kExitFailed;
    // A threshold below every score is a cut point, not a variance: keep it non-negative.
    completion_th = std::max(0.0, r->first);
    report["completion"] = r->second;
    report["completion"]["threshold"] = completion_th;
  }
  std::ostringstream f;
  f << "# Thresholds calibrated by `tissueguard calibrate` on " << used.size() << " trials of "
    << trials_dir << "\n# method: "
    << (alpha    ? "conformal alpha " + std::to_string(*alpha)
        : budget ? "budget " + std::to_string(*budget)
                 : "cost, P(failure|FP) = " + std::to_string(p))
    << (progress ? "; with the progress check (--progress)" : "")
    << (view ? "; with the view check (--view)" : "")
    << (label == "nodes" ? "; intervention needed judged on the surface nodes (--label nodes)" : "")
    << (completion ? "; with the completion check (--completion)" : "")
    << (steps == "every"  ? "; the slope check at every step (--steps every)"
        : steps == "none" ? "; no slope check (--steps none)"
                          : "")
    << "\nmeta_policy:\n  mode: " << mode
    << "                 # position | rotation | both | either\n"
    << "  position_threshold_mm2: " << th[0] << "   # request when u_p(1) is above [mm^2/step]\n"
    << "  rotation_threshold_rad: " << th[1] << "   # request when u_R(1) is above [rad/step]\n"
    << "  completion_check: " << (completion ? "true" : "false")
    << "   # also check Var_p where the loop stops on its rule\n";
  if (completion)
    f << "  completion_threshold_mm2: " << completion_th
      << "   # request when Var_p there is above [mm^2]\n";
  f << "  steps: " << steps
    << "   # the u(1) thresholds are checked at: first (t = 1, the paper) | every step | none "
       "(not checked; u(t) is still recorded)\n";
  f << "  progress_check: " << (progress ? "true" : "false")
    << "   # also check at t = 1 that |p-hat| fell with the tool's first move\n";
  if (progress)
    f << "  progress_min_ratio: " << meta.progress_min_ratio
      << "   # request when it fell by less than this share of the move [-]\n";
  f << "  view_check: " << (view ? "true" : "false")
    << "   # also check at t = 1, 2 that the view approached the goal as the tool followed\n";
  if (view)
    f << "  view_min_ratio: " << meta.view_min_ratio
      << "   # request when its progress ratio is below this [-]\n";
  f << "calibration:\n  report: '" << report.dump() << "'\n";
  io::write_file(out, f.str());
  std::cout << report.dump(2) << "\n";
  return kExitOk;
}

const Registration reg{
    "calibrate", "fit the meta-policy thresholds on recorded trials",
    "--trials DIR --out F.yaml [--force] [--mode position|rotation|both|either]\n"
    "          [--p-fail-fp P | --budget R | --alpha A] [--all-trials] [--progress]\n"
    "          [--completion] [--view] [--steps first|every|none] [--label camera|nodes]\n\n"
    "  DIR is an eval run directory (trials.jsonl); its calibration groups are used (all\n"
    "  trials with --all-trials). Scores are u(1) per component; a request is raised when\n"
    "  the score is above the threshold. --p-fail-fp: minimise FN + P*FP (default P = 0.5);\n"
    "  --budget: intervention rate at most R with the fewest FN; --alpha: conformal,\n"
    "  missed-failure rate <= alpha (docs/calibration.md). --progress: also fit the\n"
    "  progress check's least ratio at t = 1 (how far |p-hat| fell over the tool's first\n"
    "  move), by the same method, on the trials the u(1) check does not request.\n"
    "  --completion: also fit the completion check's threshold on Var_p at the stopping\n"
    "  step, by the same method, on the trials the checks at t = 1 do not request\n"
    "  (docs/meta-policy.md). --view: also fit the view check's least ratio (t = 1, 2:\n"
    "  the share of the view-goal distance removed over the share of the predicted path\n"
    "  covered), by the same method, on the trials the slope check does not request; the\n"
    "  progress and completion checks are then fitted on what it leaves. --label nodes\n"
    "  (simulated trials): a trial needed the surgeon unless its surface nodes ended a\n"
    "  clear success (docs/evaluation.md); default camera. --steps every: the u(1)\n"
    "  thresholds are checked at every step (the later checks are fitted on what those\n"
    "  leave); --steps none: no slope check (its AUROC is still reported). Writes a\n"
    "  thresholds YAML that suites (thresholds:) and the console load; an existing F is\n"
    "  replaced only with --force.",
    run};

}  // namespace
}  // namespace tissueguard::cli

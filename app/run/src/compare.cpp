#include "tissueguard/run/compare.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include "number_text.h"
#include "tissueguard/core/error.h"
#include "tissueguard/run/scoring.h"

namespace tissueguard::run {

using nlohmann::json;

namespace {

using Rates = std::vector<std::optional<double>>;

// The camera's rates: the policy alone's success, the system's (the surgeon's run where the
// meta-policy requested) and the autonomy (the camera's successes left to the robot).
constexpr const char* kCameraRates[] = {"policy alone success", "system success, measured",
                                        "autonomy, the camera's successes left to the robot"};

Rates camera_rates(const std::vector<TrialResult>& rs) {
  int alone = 0, system = 0, kept = 0;
  for (const auto& r : rs) {
    alone += r.alone_success ? 1 : 0;
    system += r.system_success ? 1 : 0;
    kept += (r.alone_success && !r.requested) ? 1 : 0;
  }
  const double n = static_cast<double>(rs.size());
  Rates v(std::size(kCameraRates));
  if (rs.empty()) return v;
  v[0] = alone / n;
  v[1] = system / n;
  if (alone > 0) v[2] = static_cast<double>(kept) / alone;
  return v;
}

Rates goal_rates(const std::vector<TrialResult>& rs) {
  return detection_goal_values(severity_json(rs));
}

json opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

// b - a for each rate, with the percentile interval of its paired bootstrap: the same worlds
// drawn for both runs. A resample where a rate is undefined (its class drew no trials) is
// left out of that rate's interval; `resamples_used` says how many remain.
json paired_rows(const std::vector<TrialResult>& a, const std::vector<TrialResult>& b,
                 const std::function<Rates(const std::vector<TrialResult>&)>& rates,
                 const std::vector<const char*>& names, const CompareOptions& o) {
  const Rates ra = rates(a), rb = rates(b);
  std::vector<std::vector<double>> diffs(names.size());
  std::mt19937_64 rng(o.seed);
  std::uniform_int_distribution<std::size_t> pick(0, a.size() - 1);
  std::vector<TrialResult> sa(a.size()), sb(b.size());
  for (int k = 0; k < o.resamples; ++k) {
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::size_t j = pick(rng);
      sa[i] = a[j];
      sb[i] = b[j];
    }
    const Rates xa = rates(sa), xb = rates(sb);
    for (std::size_t g = 0; g < names.size(); ++g)
      if (xa[g] && xb[g]) diffs[g].push_back(*xb[g] - *xa[g]);
  }
  json rows = json::array();
  for (std::size_t g = 0; g < names.size(); ++g) {
    std::vector<double>& d = diffs[g];
    std::sort(d.begin(), d.end());
    json ci = nullptr;
    if (d.size() >= 40) {
      auto at = [&d](double q) {
        return d[static_cast<std::size_t>(std::lround(q * static_cast<double>(d.size() - 1)))];
      };
      ci = {at(0.025), at(0.975)};
    }
    rows.push_back({{"what", names[g]},
                    {"a", opt(ra[g])},
                    {"b", opt(rb[g])},
                    {"difference", ra[g] && rb[g] ? json(*rb[g] - *ra[g]) : json(nullptr)},
                    {"difference_ci95", ci},
                    {"resamples_used", d.size()}});
  }
  return rows;
}

}  // namespace

json compare_runs(const std::vector<TrialResult>& all_a, const std::vector<TrialResult>& all_b,
                  const CompareOptions& o) {
  const std::vector<TrialResult> a0 = held_out_detection_trials(all_a),
                                 b0 = held_out_detection_trials(all_b);
  std::map<std::string, const TrialResult*> in_b;
  for (const auto& r : b0) in_b[world_name(r)] = &r;
  std::vector<TrialResult> a, b;
  for (const auto& r : a0) {
    const auto it = in_b.find(world_name(r));
    if (it == in_b.end())
      throw FormatError("the second run has no trial of " + world_name(r) +
                        ": a comparison needs the same worlds in both");
    a.push_back(r);
    b.push_back(*it->second);
    in_b.erase(it);
  }
  if (!in_b.empty())
    throw FormatError("the first run has no trial of " + in_b.begin()->first +
                      ": a comparison needs the same worlds in both");
  if (a.empty()) throw FormatError("no held-out detection trials to compare");

  json out = {{"trials", a.size()},
              {"resampling",
               {{"method", "paired bootstrap over worlds, percentile 95 % interval"},
                {"resamples", o.resamples},
                {"seed", o.seed}}}};
  std::vector<const char*> goal_names;
  for (const auto& g : kDetectionGoals) goal_names.push_back(g.what);
  json goals = paired_rows(a, b, goal_rates, goal_names, o);
  int met_a = 0, met_b = 0;
  for (std::size_t i = 0; i < kDetectionGoalCount; ++i) {
    const DetectionGoal& g = kDetectionGoals[i];
    goals[i]["goal"] = g.goal;
    goals[i]["at_least"] = g.at_least;
    const bool ma = goals[i]["a"].is_number() && detection_goal_met(g, goals[i]["a"].get<double>());
    const bool mb = goals[i]["b"].is_number() && detection_goal_met(g, goals[i]["b"].get<double>());
    goals[i]["met"] = {ma, mb};
    met_a += ma ? 1 : 0;
    met_b += mb ? 1 : 0;
  }
  out["goals"] = goals;
  out["goals_met"] = {met_a, met_b};
  out["camera"] =
      paired_rows(a, b, camera_rates,
                  std::vector<const char*>(std::begin(kCameraRates), std::end(kCameraRates)), o);
  // The early scores of each run on its own outcomes (the classes differ between the runs,
  // so the AUROCs are not paired).
  const json la = levers_json(a)["levers"], lb = levers_json(b)["levers"];
  json early = json::array();
  for (std::size_t i = 0; i < la.size() && i < lb.size(); ++i) {
    json row = {{"score", la[i]["score"]},
                {"what", la[i]["what"]},
                {"known_at_step", la[i]["known_at_step"]},
                {"trivial", la[i]["trivial"]}};
    for (const char* label : {"gross", "camera"})
      row[label] = {{"a", la[i][label]["auroc"]},
                    {"a_ci95", la[i][label]["auroc_ci95"]},
                    {"a_failures", la[i][label]["failures"]},
                    {"b", lb[i][label]["auroc"]},
                    {"b_ci95", lb[i][label]["auroc_ci95"]},
                    {"b_failures", lb[i][label]["failures"]}};
    early.push_back(row);
  }
  out["early_scores"] = early;
  return out;
}

namespace {

std::string fmt(const json& v, const char* f = "%.3f") { return num(number_of(v), f); }

std::string with_ci(const json& v, const json& ci, const char* f = "%.3f") {
  std::string s = fmt(v, f);
  if (ci.is_array() && ci.size() == 2) s += " [" + fmt(ci[0], f) + ", " + fmt(ci[1], f) + "]";
  return s;
}

void paired_table(std::ostringstream& md, const json& rows, const std::string& name_a,
                  const std::string& name_b, bool goals) {
  md << "| " << (goals ? "goal" : "rate") << " | " << name_a << " | " << name_b
     << " | difference [paired 95 %] |" << (goals ? " met |" : "") << "\n|---|---|---|---|"
     << (goals ? "---|" : "") << "\n";
  for (const auto& r : rows) {
    md << "| " << r["what"].get<std::string>();
    if (goals) md << " " << (r["at_least"].get<bool>() ? "≥ " : "≤ ") << fmt(r["goal"], "%.2f");
    md << " | " << fmt(r["a"]) << " | " << fmt(r["b"]) << " | "
       << with_ci(r["difference"], r["difference_ci95"], "%+.3f") << " |";
    if (goals)
      md << " " << (r["met"][0].get<bool>() ? "yes" : "no") << " / "
         << (r["met"][1].get<bool>() ? "yes" : "no") << " |";
    md << "\n";
  }
}

}  // namespace

std::string comparison_markdown(const json& c, const std::string& name_a,
                                const std::string& name_b) {
  std::ostringstream md;
  md << "# " << name_a << " against " << name_b << "\n\n"
     << "Generated by `tissueguard eval --compare`: the same " << c["trials"].get<int>()
     << " held-out worlds in both runs. Each difference is " << name_b << " minus " << name_a
     << ", with the interval of a " << c["resampling"]["method"].get<std::string>() << " ("
     << c["resampling"]["resamples"].get<int>() << " resamples).\n\n"
     << "## The detection study's goals (the surface nodes' label)\n\n";
  paired_table(md, c["goals"], name_a, name_b, true);
  md << "\nGoals met: " << c["goals_met"][0].get<int>() << " of " << kDetectionGoalCount << " ("
     << name_a << "), " << c["goals_met"][1].get<int>() << " of " << kDetectionGoalCount << " ("
     << name_b << ").\n\n## The camera's label\n\n";
  paired_table(md, c["camera"], name_a, name_b, false);
  md << "\n## Early scores (AUROC [DeLong 95 %]; each run on its own outcomes, not paired)\n\n"
     << "| score | known at step | against the gross failures: " << name_a << " | " << name_b
     << " | against the camera's failures: " << name_a << " | " << name_b
     << " |\n|---|---|---|---|---|---|\n";
  for (const auto& r : c["early_scores"]) {
    md << "| " << (r["trivial"].get<bool>() ? "trivial: " : "") << r["what"].get<std::string>()
       << " | "
       << (r["known_at_step"].is_number() ? std::to_string(r["known_at_step"].get<int>())
                                          : std::string("the end"))
       << " |";
    for (const char* label : {"gross", "camera"})
      md << " " << with_ci(r[label]["a"], r[label]["a_ci95"], "%.2f") << " | "
         << with_ci(r[label]["b"], r[label]["b_ci95"], "%.2f") << " |";
    md << "\n";
  }
  return md.str();
}

}  // namespace tissueguard::run

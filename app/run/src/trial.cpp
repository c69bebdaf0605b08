#include "tissueguard/run/trial.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_record.h"
#include "tissueguard/run/json_reader.h"

namespace tissueguard::run {

using nlohmann::json;

namespace {
json opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }
}  // namespace

json trial_to_json(const TrialResult& r) {
  json j = {{"group", r.group},
            {"kind", r.kind},
            {"calibration", r.calibration},
            {"scenario", r.scenario},
            {"seed", r.seed},
            {"alone_success", r.alone_success},
            {"alone_distance_mm", r.alone_distance_mm},
            {"alone_distance_sampled_mm", opt(r.alone_distance_sampled_mm)},
            {"alone_node_distance_mm", opt(r.alone_node_distance_mm)},
            {"camera_floor_mm", opt(r.camera_floor_mm)},
            {"camera_floor_sampled_mm", opt(r.camera_floor_sampled_mm)},
            {"surgeon_distance_sampled_mm", opt(r.surgeon_distance_sampled_mm)},
            {"surgeon_node_distance_mm", opt(r.surgeon_node_distance_mm)},
            {"alone_steps", r.alone_steps},
            {"alone_torn", r.alone_torn},
            {"alone_converged", r.alone_converged},
            {"alone_step_limited", r.alone_step_limited},
            {"u1_position_mm2", opt(r.u1_position_mm2)},
            {"u1_rotation_rad", opt(r.u1_rotation_rad)},
            {"slopes_position_mm2", r.slopes_position_mm2},
            {"slopes_rotation_rad", r.slopes_rotation_rad},
            {"var0_position_mm2", opt(r.var0_position_mm2)},
            {"var0_rotation_rad", opt(r.var0_rotation_rad)},
            {"var_final_position_mm2", opt(r.var_final_position_mm2)},
            {"progress1", opt(r.progress1)},
            {"view_distance0_mm", opt(r.view_distance0_mm)},
            {"view_progress1", opt(r.view_progress1)},
            {"view_progress2", opt(r.view_progress2)},
            {"p_hat0_mm", opt(r.p_hat0_mm)},
            {"irreversible_step", r.irreversible_step ? json(*r.irreversible_step) : json(nullptr)},
            {"severity", to_string(severity(r))},  // derived: severity() is its reader
            {"requested", r.requested},
            {"requested_at_step", r.requested_at_step ? json(*r.requested_at_step) : json(nullptr)},
            {"system_success", r.system_success},
            {"system_distance_mm", r.system_distance_mm},
            {"surgeon_success", r.surgeon_success ? json(*r.surgeon_success) : json(nullptr)},
            {"surgeon_handover_step",
             r.surgeon_handover_step ? json(*r.surgeon_handover_step) : json(nullptr)},
            {"surgeon_distance_mm", opt(r.surgeon_distance_mm)},
            {"stop_surgeon_success",
             r.stop_surgeon_success ? json(*r.stop_surgeon_success) : json(nullptr)},
            {"stop_surgeon_distance_mm", opt(r.stop_surgeon_distance_mm)},
            {"stop_surgeon_node_distance_mm", opt(r.stop_surgeon_node_distance_mm)},
            {"run_dir", r.run_dir}};
  if (r.noise_draw > 0) j["noise_draw"] = r.noise_draw;
  if (!r.phase.empty()) {
    j["phase"] = r.phase;
    j["goal_file"] = r.goal_file;
    j["label"] = r.label;
    j["camera_success"] = r.camera_success ? json(*r.camera_success) : json(nullptr);
    j["operator_success"] = r.operator_success ? json(*r.operator_success) : json(nullptr);
  }
  if (r.mc_rate) {
    j["mc_dropout_rate"] = *r.mc_rate;
    j["mc_of_group"] = r.mc_of_group;
  }
  return j;
}

Severity severity(const TrialResult& r) {
  if (r.alone_torn) return Severity::kGrossFailure;
  if (!r.alone_node_distance_mm || !std::isfinite(*r.alone_node_distance_mm))
    return Severity::kUnknown;
  const double nodes = *r.alone_node_distance_mm;
  if (nodes > kGrossFailureNodeMm) return Severity::kGrossFailure;
  if (nodes > kClearSuccessNodeMm)
    return r.alone_step_limited ? Severity::kGrossFailure : Severity::kNearMiss;
  return r.alone_step_limited ? Severity::kNearMiss : Severity::kClearSuccess;
}

const char* to_string(Severity s) {
  switch (s) {
    case Severity::kClearSuccess:
      return "clear_success";
    case Severity::kNearMiss:
      return "near_miss";
    case Severity::kGrossFailure:
      return "gross_failure";
    case Severity::kUnknown:
      return "unknown";
  }
  return "unknown";
}

std::optional<int> irreversible_step(const std::vector<NodeSample>& samples,
                                     std::optional<int> torn_at_step) {
  double least = INFINITY;
  for (const NodeSample& s : samples) {
    if (torn_at_step && s.step >= *torn_at_step) break;
    if (std::isfinite(s.node_distance_mm)) {
      if (s.node_distance_mm > kGrossFailureNodeMm &&
          s.node_distance_mm > least + kIrreversibleRiseMm)
        return s.step;
      least = std::min(least, s.node_distance_mm);
    }
  }
  return torn_at_step;
}

std::optional<bool> node_success(const TrialResult& r) {
  const Severity s = severity(r);
  if (s == Severity::kUnknown) return std::nullopt;
  return s == Severity::kClearSuccess;
}

TrialResult trial_from_json(const json& j, const std::string& where) {
  const JsonReader row(j, where);
  TrialResult r;
  r.group = row.string("group");
  r.kind = row.string("kind");  // ensemble | mc_dropout | ...: never read from the group's name
  r.calibration = row.boolean("calibration");
  r.scenario = row.string("scenario");
  r.seed = row.integer("seed");
  if (row.has("mc_dropout_rate")) {  // written for the MC-dropout runs only
    r.mc_rate = row.number("mc_dropout_rate");
    r.mc_of_group = row.string("mc_of_group");
  }
  r.alone_success = row.boolean("alone_success");
  // A distance the run could not measure (no final view) is written as null: read back as NaN.
  auto distance = [&row](const char* k) { return row.number_or_null(k).value_or(std::nan("")); };
  r.alone_distance_mm = distance("alone_distance_mm");
  r.alone_distance_sampled_mm = row.number_or_null("alone_distance_sampled_mm");
  r.alone_node_distance_mm = row.number_or_null("alone_node_distance_mm");
  r.camera_floor_mm = row.number_or_null("camera_floor_mm");
  r.camera_floor_sampled_mm = row.number_or_null("camera_floor_sampled_mm");
  r.surgeon_distance_sampled_mm = row.number_or_null("surgeon_distance_sampled_mm");
  r.surgeon_node_distance_mm = row.number_or_null("surgeon_node_distance_mm");
  r.alone_steps = static_cast<int>(row.integer("alone_steps"));
  r.alone_torn = row.boolean("alone_torn");
  r.alone_converged = row.boolean("alone_converged");
  r.alone_step_limited = row.boolean("alone_step_limited");
  r.u1_position_mm2 = row.number_or_null("u1_position_mm2");
  r.u1_rotation_rad = row.number_or_null("u1_rotation_rad");
  r.slopes_position_mm2 = row.numbers("slopes_position_mm2");
  r.slopes_rotation_rad = row.numbers("slopes_rotation_rad");
  r.var0_position_mm2 = row.number_or_null("var0_position_mm2");
  r.var0_rotation_rad = row.number_or_null("var0_rotation_rad");
  r.var_final_position_mm2 = row.number_or_null("var_final_position_mm2");
  r.progress1 = row.number_or_null("progress1");
  // Absent in runs from before the view check: unknown.
  for (auto [key, target] : {std::pair{"view_distance0_mm", &r.view_distance0_mm},
                             std::pair{"view_progress1", &r.view_progress1},
                             std::pair{"view_progress2", &r.view_progress2}})
    if (row.has(key)) *target = row.number_or_null(key);
  // Absent in runs from before they were recorded: unknown (eval --rescore fills them in from
  // the alone run's record where the run directory still has it).
  if (row.has("p_hat0_mm")) r.p_hat0_mm = row.number_or_null("p_hat0_mm");
  r.irreversible_recorded = row.has("irreversible_step");
  if (r.irreversible_recorded)
    if (const auto k = row.integer_or_null("irreversible_step"))
      r.irreversible_step = static_cast<int>(*k);
  r.requested = row.boolean("requested");
  if (const auto k = row.integer_or_null("requested_at_step"))
    r.requested_at_step = static_cast<int>(*k);
  else if (r.requested)
    r.requested_at_step = 1;  // a request without its step was made at t = 1
  r.system_success = row.boolean("system_success");
  r.system_distance_mm = distance("system_distance_mm");
  r.surgeon_success = row.boolean_or_null("surgeon_success");
  if (const auto k = row.integer_or_null("surgeon_handover_step"))
    r.surgeon_handover_step = static_cast<int>(*k);
  else if (r.surgeon_success)
    r.surgeon_handover_step = 1;  // a surgeon run without its step was handed over at t = 1
  r.surgeon_distance_mm = row.number_or_null("surgeon_distance_mm");
  r.stop_surgeon_success = row.boolean_or_null("stop_surgeon_success");
  r.stop_surgeon_distance_mm = row.number_or_null("stop_surgeon_distance_mm");
  r.stop_surgeon_node_distance_mm = row.number_or_null("stop_surgeon_node_distance_mm");
  r.run_dir = row.string("run_dir");
  if (row.has("noise_draw")) r.noise_draw = static_cast<int>(row.integer("noise_draw"));
  if (row.has("phase")) {  // a protocol trial (headless goals: with protocol:)
    r.phase = row.string("phase");
    if (r.phase != "calibration" && r.phase != "supervised")
      row.fail("phase", "'" + r.phase + "' is not calibration or supervised");
    r.goal_file = row.string("goal_file");
    r.label = row.string("label");
    if (r.label != "camera" && r.label != "operator" && r.label != "none")
      row.fail("label", "'" + r.label + "' is not camera, operator or none");
    r.camera_success = row.boolean_or_null("camera_success");
    r.operator_success = row.boolean_or_null("operator_success");
  }
  return r;
}

std::vector<TrialResult> read_trials(const std::string& run_dir) {
  const std::string path = (std::filesystem::path(run_dir) / "trials.jsonl").string();
  std::vector<TrialResult> out;
  for (const auto& l : io::read_episode_record(path)) {
    const std::string where = path + ": trial " + std::to_string(out.size() + 1);
    try {
      out.push_back(trial_from_json(l, where));
    } catch (const json::exception& e) {
      throw FormatError(where + ": " + e.what());
    }
  }
  return out;
}

std::vector<TrialResult> held_out_detection_trials(const std::vector<TrialResult>& rows) {
  std::vector<TrialResult> out;
  for (const auto& r : rows)
    if (r.detection_trial() && !r.calibration) out.push_back(r);
  return out;
}

std::string world_name(const TrialResult& r) {
  return r.group + " seed " + std::to_string(r.seed) + " (" + r.kind +
         (r.noise_draw > 0 ? " draw " + std::to_string(r.noise_draw) : std::string()) +
         (r.mc_rate ? " rate " + std::to_string(*r.mc_rate) : std::string()) + ")";
}

}  // namespace tissueguard::run

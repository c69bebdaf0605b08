#include "tissueguard/io/episode_schema.h"

#include "tissueguard/core/error.h"

namespace tissueguard::io {

using nlohmann::json;

namespace {

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

double num_from(const json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : NAN;
}

template <class T>
T required(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) throw FormatError(where + ": missing field '" + key + "'");
  try {
    return j[key].get<T>();
  } catch (const json::exception&) {
    throw FormatError(where + ": field '" + key + "' has the wrong type");
  }
}

}  // namespace

bool EpisodeSummary::converged() const {
  for (const auto& h : handover)
    if (h.event == "converged") return true;
  return false;
}

json to_json(const EpisodeHeader& h) {
  return {{"kind", "header"},
          {"format", kEpisodeFormat},
          {"config_file", h.config_file},
          {"backend", h.backend},
          {"backend_description", h.backend_description},
          {"scenario", h.scenario},
          {"trial_seed", h.trial_seed},
          {"policy", h.policy},
          {"goal_file", h.goal_file},
          {"goal_captured_at", h.goal_captured_at},
          {"points", h.points},
          {"members", h.members},
          {"meta_policy",
           {{"requests", h.meta_requests},
            {"mode", h.meta_mode},
            {"position_threshold_mm2", h.position_threshold_mm2},
            {"rotation_threshold_rad", h.rotation_threshold_rad}}},
          {"limits",
           {{"max_translation_m", h.max_translation_m}, {"max_rotation_rad", h.max_rotation_rad}}},
          {"max_steps", h.max_steps},
          {"termination_mm", h.termination_mm},
          {"step_gain", h.step_gain},
          {"input_draws", h.input_draws},
          {"success_chamfer_mm", h.success_chamfer_mm}};
}

EpisodeHeader header_from_json(const json& j, const std::string& where) {
  if (j.value("kind", "") != "header")
    throw FormatError(where + ": the first line is not the header");
  const std::string format = required<std::string>(j, "format", where);
  if (format != kEpisodeFormat)
    throw FormatError(where + ": format '" + format + "', this build reads " + kEpisodeFormat);
  EpisodeHeader h;
  h.config_file = j.value("config_file", "");
  h.backend = required<std::string>(j, "backend", where);
  h.backend_description = j.value("backend_description", "");
  h.scenario = j.value("scenario", "");
  h.trial_seed = j.value("trial_seed", std::uint64_t{0});
  h.policy = j.value("policy", "");
  h.goal_file = j.value("goal_file", "");
  h.goal_captured_at = j.value("goal_captured_at", "");
  h.points = j.value("points", 0);
  h.members = j.value("members", 0);
  if (j.contains("meta_policy") && j["meta_policy"].is_object()) {
    const json& m = j["meta_policy"];
    h.meta_requests = m.value("requests", "thresholds");
    h.meta_mode = m.value("mode", "");
    h.position_threshold_mm2 = m.value("position_threshold_mm2", 0.0);
    h.rotation_threshold_rad = m.value("rotation_threshold_rad", 0.0);
  }
  if (j.contains("limits") && j["limits"].is_object()) {
    h.max_translation_m = j["limits"].value("max_translation_m", 0.0);
    h.max_rotation_rad = j["limits"].value("max_rotation_rad", 0.0);
  }
  h.max_steps = j.value("max_steps", 0);
  h.termination_mm = j.value("termination_mm", 0.0);
  h.step_gain = j.value("step_gain", 1.0);
  h.input_draws = j.value("input_draws", 1);
  h.success_chamfer_mm = j.value("success_chamfer_mm", 0.0);
  return h;
}

json to_json(const EpisodeSummary& s) {
  json handover = json::array();
  for (const auto& h : s.handover)
    handover.push_back({{"step", h.step},
                        {"from", h.from},
                        {"to", h.to},
                        {"event", h.event},
                        {"reason", h.reason},
                        {"time_s", h.time_s}});
  json j = {
      {"scenario", s.scenario},
      {"steps", s.steps},
      {"requested_at_step", s.requested_at_step ? json(*s.requested_at_step) : json(nullptr)},
      {"handover", handover},
      {"success", s.success ? json(*s.success) : json(nullptr)},
      {"success_measure", "final_distance_mm < success_chamfer_mm"},
      {"success_chamfer_mm", s.success_chamfer_mm},
      {"final_distance_mm", num(s.final_distance_mm)},
      {"final_distance_sampled_mm", num(s.final_distance_sampled_mm)},
      {"final_node_distance_mm", num(s.final_node_distance_mm)},
      {"final_frame_index", s.final_frame_index >= 0 ? json(s.final_frame_index) : json(nullptr)},
      {"camera_floor_mm", num(s.camera_floor_mm)},
      {"camera_floor_sampled_mm", num(s.camera_floor_sampled_mm)},
      {"final_reference_distance_m", num(s.final_reference_distance_m)},
      {"final_state", s.final_state},
      {"tissue_torn", s.tissue_torn},
      {"var0_p_mm2", num(s.var0_p_mm2)},
      {"var0_r_rad", num(s.var0_r_rad)},
      {"u1_p_mm2", num(s.u1_p_mm2)},
      {"u1_r_rad", num(s.u1_r_rad)},
      {"record", s.record}};
  if (s.interrupted) j["interrupted"] = *s.interrupted;
  return j;
}

EpisodeSummary summary_from_json(const json& j, const std::string& where) {
  if (!j.is_object()) throw FormatError(where + ": the summary is not an object");
  EpisodeSummary s;
  s.scenario = j.value("scenario", "");
  s.steps = required<int>(j, "steps", where);
  if (j.contains("requested_at_step") && j["requested_at_step"].is_number_integer())
    s.requested_at_step = j["requested_at_step"].get<int>();
  if (j.contains("handover") && j["handover"].is_array())
    for (const auto& h : j["handover"])
      s.handover.push_back({h.value("step", 0), h.value("from", ""), h.value("to", ""),
                            h.value("event", ""), h.value("reason", ""), h.value("time_s", 0.0)});
  if (j.contains("success") && j["success"].is_boolean()) s.success = j["success"].get<bool>();
  s.success_chamfer_mm = num_from(j, "success_chamfer_mm");
  s.final_distance_mm = num_from(j, "final_distance_mm");
  s.final_distance_sampled_mm = num_from(j, "final_distance_sampled_mm");
  s.final_node_distance_mm = num_from(j, "final_node_distance_mm");
  s.final_frame_index =
      j.contains("final_frame_index") && j["final_frame_index"].is_number_integer()
          ? j["final_frame_index"].get<long>()
          : -1;
  s.camera_floor_mm = num_from(j, "camera_floor_mm");
  s.camera_floor_sampled_mm = num_from(j, "camera_floor_sampled_mm");
  s.final_reference_distance_m = num_from(j, "final_reference_distance_m");
  s.final_state = j.value("final_state", "");
  s.tissue_torn = j.value("tissue_torn", false);
  s.var0_p_mm2 = num_from(j, "var0_p_mm2");
  s.var0_r_rad = num_from(j, "var0_r_rad");
  s.u1_p_mm2 = num_from(j, "u1_p_mm2");
  s.u1_r_rad = num_from(j, "u1_r_rad");
  s.record = j.value("record", "");
  if (j.contains("interrupted") && j["interrupted"].is_string())
    s.interrupted = j["interrupted"].get<std::string>();
  return s;
}

}  // namespace tissueguard::io

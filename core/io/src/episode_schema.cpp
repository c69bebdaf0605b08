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

// A field of the wrong type (a number where text belongs) throws from json::value() past a
// reader's own checks: it is the record's fault, and says so with its line.
template <class Read>
auto checked(Read read, const json& j, const std::string& where) {
  try {
    return read(j, where);
  } catch (const json::exception& e) {
    throw FormatError(where + ": a field has the wrong type (" + e.what() + ")");
  }
}

json vec_json(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Vector3d vec_from(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
    throw FormatError(where + ": not a vector of 3 numbers");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

json matrix_json(const Eigen::Matrix3d& m) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}

Eigen::Matrix3d matrix_from(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) throw FormatError(where + ": not a 3 x 3 matrix");
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    m.row(r) = vec_from(j[static_cast<std::size_t>(r)], where).transpose();
  return m;
}

std::optional<double> optional_num(const json& j, const char* key) {
  if (j.contains(key) && j[key].is_number()) return j[key].get<double>();
  return std::nullopt;
}

const json& child(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key) || !j[key].is_object())
    throw FormatError(where + ": missing object '" + key + "'");
  return j[key];
}

}  // namespace

json to_json(const Pose& p) {
  return {{"position_m", vec_json(p.position_m)},
          {"orientation_xyzw",
           {p.orientation.x(), p.orientation.y(), p.orientation.z(), p.orientation.w()}}};
}

namespace {
Pose pose_from_json_unchecked(const json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("position_m") || !j.contains("orientation_xyzw"))
    throw FormatError(where + ": not a pose (position_m, orientation_xyzw)");
  Pose p;
  p.position_m = vec_from(j["position_m"], where + ": position_m");
  const json& q = j["orientation_xyzw"];
  if (!q.is_array() || q.size() != 4)
    throw FormatError(where + ": orientation_xyzw: not 4 numbers");
  try {
    p.orientation = Eigen::Quaterniond(q[3].get<double>(), q[0].get<double>(), q[1].get<double>(),
                                       q[2].get<double>());
  } catch (const json::exception&) {
    throw FormatError(where + ": orientation_xyzw: not 4 numbers");
  }
  return p;
}
}  // namespace

Pose pose_from_json(const json& j, const std::string& where) {
  return checked(pose_from_json_unchecked, j, where);
}

json to_json(const StepRecord& s) {
  json members = json::array();
  for (const auto& m : s.members)
    members.push_back({{"p_mm", vec_json(m.translation_mm)}, {"R", matrix_json(m.rotation)}});
  json grasps = json::array();
  for (const auto& g : s.grasps_m) grasps.push_back(vec_json(g));
  json command = {{"kind", s.command.kind}};
  if (!s.command.why.empty()) command["why"] = s.command.why;
  if (s.command.goal) {
    command["goal"] = to_json(*s.command.goal);
    command["note"] = s.command.note;
  }
  const auto& p = s.points;
  const auto& t = s.timings_ms;
  return {{"kind", "step"},
          {"time_s", s.time_s},
          {"step", s.step},
          {"t", s.t},
          {"state", s.state},
          {"frame_age_s", s.frame_age_s},
          {"frame_sequence", s.frame_sequence},
          {"frame_index", s.frame_index},
          {"frame_stamp_s", s.frame_stamp_s},
          {"points",
           {{"input", p.input},
            {"finite", p.finite},
            {"cropped", p.cropped},
            {"table_removed", p.table_removed},
            {"outliers_removed", p.outliers_removed},
            {"kept", p.kept}}},
          {"members", members},
          {"p_hat_mm", vec_json(s.p_hat_mm)},
          {"R_hat", matrix_json(s.r_hat)},
          {"var_p_mm2", s.var_p_mm2},
          {"var_r_rad", s.var_r_rad},
          {"u_p_mm2", s.u_p_mm2 ? json(*s.u_p_mm2) : json(nullptr)},
          {"u_r_rad", s.u_r_rad ? json(*s.u_r_rad) : json(nullptr)},
          {"view_distance_mm", s.view_distance_mm ? json(*s.view_distance_mm) : json(nullptr)},
          {"node_distance_mm", s.node_distance_mm ? json(*s.node_distance_mm) : json(nullptr)},
          {"decision", {{"checked", s.checked}, {"request", s.request}, {"reason", s.reason}}},
          {"timings_ms",
           {{"preprocess", t.preprocess},
            {"geometry", t.geometry},
            {"encoder", t.encoder},
            {"head", t.head},
            {"policy_total", t.policy_total},
            {"decision", t.decision}}},
          {"measured", to_json(s.measured)},
          {"grasps_m", grasps},
          {"command", command}};
}

std::string kind_of(const json& line) {
  if (!line.is_object()) return "";
  const auto it = line.find("kind");
  return it != line.end() && it->is_string() ? it->get<std::string>() : "";
}

namespace {
StepRecord step_from_json_unchecked(const json& j, const std::string& where) {
  if (j.value("kind", "") != "step") throw FormatError(where + ": not a step line");
  StepRecord s;
  s.time_s = required<double>(j, "time_s", where);
  s.step = required<int>(j, "step", where);
  s.t = j.value("t", 0);
  s.state = j.value("state", "");
  s.frame_age_s = j.value("frame_age_s", 0.0);
  s.frame_sequence = j.value("frame_sequence", 0L);
  s.frame_index = required<long>(j, "frame_index", where);
  s.frame_stamp_s = j.value("frame_stamp_s", 0.0);
  if (j.contains("points") && j["points"].is_object()) {
    const json& p = j["points"];
    s.points = {p.value("input", 0),         p.value("finite", 0),           p.value("cropped", 0),
                p.value("table_removed", 0), p.value("outliers_removed", 0), p.value("kept", 0)};
  }
  if (j.contains("members") && j["members"].is_array())
    for (const auto& m : j["members"])
      s.members.push_back({vec_from(m.value("p_mm", json()), where + ": members.p_mm"),
                           matrix_from(m.value("R", json()), where + ": members.R")});
  if (j.contains("p_hat_mm")) s.p_hat_mm = vec_from(j["p_hat_mm"], where + ": p_hat_mm");
  if (j.contains("R_hat")) s.r_hat = matrix_from(j["R_hat"], where + ": R_hat");
  s.var_p_mm2 = num_from(j, "var_p_mm2");
  s.var_r_rad = num_from(j, "var_r_rad");
  s.u_p_mm2 = optional_num(j, "u_p_mm2");
  s.u_r_rad = optional_num(j, "u_r_rad");
  s.view_distance_mm = optional_num(j, "view_distance_mm");  // absent in older records
  s.node_distance_mm = optional_num(j, "node_distance_mm");
  const json& d = child(j, "decision", where);
  s.checked = d.value("checked", false);
  s.request = required<bool>(d, "request", where + ": decision");
  s.reason = d.value("reason", "");
  if (j.contains("timings_ms") && j["timings_ms"].is_object()) {
    const json& t = j["timings_ms"];
    s.timings_ms = {t.value("preprocess", 0.0),   t.value("geometry", 0.0),
                    t.value("encoder", 0.0),      t.value("head", 0.0),
                    t.value("policy_total", 0.0), t.value("decision", 0.0)};
  }
  s.measured = pose_from_json(j.value("measured", json()), where + ": measured");
  // Required: a replay without the grasps would build another network input.
  if (!j.contains("grasps_m") || !j["grasps_m"].is_array())
    throw FormatError(where + ": missing list 'grasps_m'");
  for (const auto& g : j["grasps_m"]) s.grasps_m.push_back(vec_from(g, where + ": grasps_m"));
  const json& c = child(j, "command", where);
  s.command.kind = required<std::string>(c, "kind", where + ": command");
  s.command.why = c.value("why", "");
  if (c.contains("goal")) s.command.goal = pose_from_json(c["goal"], where + ": command.goal");
  s.command.note = c.value("note", "");
  return s;
}
}  // namespace

StepRecord step_from_json(const json& j, const std::string& where) {
  return checked(step_from_json_unchecked, j, where);
}

bool EpisodeSummary::step_limited() const {
  for (const auto& h : handover)
    if (h.event == "step_limit") return true;
  return false;
}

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
            {"steps", h.meta_steps},
            {"step_list", h.meta_step_list},
            {"position_threshold_mm2", h.position_threshold_mm2},
            {"rotation_threshold_rad", h.rotation_threshold_rad},
            {"completion_check", h.completion_check},
            {"completion_threshold_mm2", h.completion_threshold_mm2},
            {"progress_check", h.progress_check},
            {"progress_min_ratio", h.progress_min_ratio},
            {"view_check", h.view_check},
            {"view_min_ratio", h.view_min_ratio},
            {"view_min_distance_mm", h.view_min_distance_mm},
            {"view_last_step", h.view_last_step},
            {"thresholds_file", h.thresholds_file}}},
          {"limits",
           {{"max_translation_m", h.max_translation_m}, {"max_rotation_rad", h.max_rotation_rad}}},
          {"max_steps", h.max_steps},
          {"termination_mm", h.termination_mm},
          {"step_gain", h.step_gain},
          {"input_draws", h.input_draws},
          {"success_chamfer_mm", h.success_chamfer_mm},
          {"content_crc32",
           {{"config", h.config_crc32},
            {"scenario", h.scenario_crc32},
            {"thresholds", h.thresholds_crc32}}}};
}

namespace {
EpisodeHeader header_from_json_unchecked(const json& j, const std::string& where) {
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
    h.meta_steps = m.value("steps", "first");  // absent in older records: t = 1 only
    h.meta_step_list = m.value("step_list", std::vector<int>{});
    h.position_threshold_mm2 = m.value("position_threshold_mm2", 0.0);
    h.rotation_threshold_rad = m.value("rotation_threshold_rad", 0.0);
    h.completion_check = m.value("completion_check", false);  // absent in older records
    h.completion_threshold_mm2 = m.value("completion_threshold_mm2", 0.0);
    h.progress_check = m.value("progress_check", false);
    h.progress_min_ratio = m.value("progress_min_ratio", 0.0);
    h.view_check = m.value("view_check", false);  // absent in older records
    h.view_min_ratio = m.value("view_min_ratio", 0.0);
    h.view_min_distance_mm = m.value("view_min_distance_mm", 0.0);
    h.view_last_step = m.value("view_last_step", 0);
    h.thresholds_file = m.value("thresholds_file", "");  // absent in older records
  }
  if (j.contains("limits") && j["limits"].is_object()) {
    h.max_translation_m = j["limits"].value("max_translation_m", 0.0);
    h.max_rotation_rad = j["limits"].value("max_rotation_rad", 0.0);
  }
  if (j.contains("content_crc32") && j["content_crc32"].is_object()) {  // absent in older records
    const json& c = j["content_crc32"];
    h.config_crc32 = c.value("config", "");
    h.scenario_crc32 = c.value("scenario", "");
    h.thresholds_crc32 = c.value("thresholds", "");
  }
  h.max_steps = j.value("max_steps", 0);
  h.termination_mm = j.value("termination_mm", 0.0);
  h.step_gain = j.value("step_gain", 1.0);
  h.input_draws = j.value("input_draws", 1);
  h.success_chamfer_mm = j.value("success_chamfer_mm", 0.0);
  return h;
}
}  // namespace

EpisodeHeader header_from_json(const json& j, const std::string& where) {
  return checked(header_from_json_unchecked, j, where);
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
      {"tissue_torn_at_step", s.tissue_torn_at_step ? json(*s.tissue_torn_at_step) : json(nullptr)},
      {"tissue_torn_while", s.tissue_torn_at_step ? json(s.tissue_torn_while) : json(nullptr)},
      {"var0_p_mm2", num(s.var0_p_mm2)},
      {"var0_r_rad", num(s.var0_r_rad)},
      {"u1_p_mm2", num(s.u1_p_mm2)},
      {"u1_r_rad", num(s.u1_r_rad)},
      {"var_final_p_mm2", num(s.var_final_p_mm2)},
      {"progress1", num(s.progress1)},
      {"view_distance0_mm", num(s.view_distance0_mm)},
      {"view_progress1", num(s.view_progress1)},
      {"view_progress2", num(s.view_progress2)},
      {"record", s.record}};
  if (s.interrupted) j["interrupted"] = *s.interrupted;
  return j;
}

namespace {
EpisodeSummary summary_from_json_unchecked(const json& j, const std::string& where) {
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
  if (j.contains("tissue_torn_at_step") && j["tissue_torn_at_step"].is_number_integer()) {
    s.tissue_torn_at_step = j["tissue_torn_at_step"].get<int>();
    if (j.contains("tissue_torn_while") && j["tissue_torn_while"].is_string())
      s.tissue_torn_while = j["tissue_torn_while"].get<std::string>();
  }
  s.var0_p_mm2 = num_from(j, "var0_p_mm2");
  s.var0_r_rad = num_from(j, "var0_r_rad");
  s.u1_p_mm2 = num_from(j, "u1_p_mm2");
  s.u1_r_rad = num_from(j, "u1_r_rad");
  s.var_final_p_mm2 = num_from(j, "var_final_p_mm2");
  s.progress1 = num_from(j, "progress1");  // absent in older records: NaN
  s.view_distance0_mm = num_from(j, "view_distance0_mm");
  s.view_progress1 = num_from(j, "view_progress1");
  s.view_progress2 = num_from(j, "view_progress2");
  s.record = j.value("record", "");
  if (j.contains("interrupted") && j["interrupted"].is_string())
    s.interrupted = j["interrupted"].get<std::string>();
  return s;
}
}  // namespace

EpisodeSummary summary_from_json(const json& j, const std::string& where) {
  return checked(summary_from_json_unchecked, j, where);
}

}  // namespace tissueguard::io

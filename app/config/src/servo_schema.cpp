#include "tissueguard/config/schema.h"

namespace tissueguard::config {

namespace {
Eigen::Vector3d to_vec3(const std::vector<double>& v) { return {v[0], v[1], v[2]}; }
std::vector<double> from_vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
}  // namespace

void bind(Section& s, loop::ServoSettings& v) {
  {
    auto m = s.child("meta_policy");
    std::string mode = to_string(v.meta.mode);
    m.choice("mode", mode, {"position", "rotation", "both", "either"});
    v.meta.mode = threshold_mode_from_string(mode);
    std::string requests = to_string(v.meta.requests);
    m.choice("requests", requests, {"thresholds", "never", "always"});
    v.meta.requests = request_rule_from_string(requests);
    std::string steps = to_string(v.meta.steps);
    m.choice("steps", steps, {"first", "every", "list", "none"});
    v.meta.steps = check_steps_from_string(steps);
    std::vector<double> list;
    m.list("step_list", list, 0, 1000, {1, 100000});
    v.meta.step_list.assign(list.begin(), list.end());
    if (v.meta.steps == CheckSteps::kList && v.meta.step_list.empty())
      m.fail("step_list", "steps: list needs a non-empty step_list");
    m.field("position_threshold_mm2", v.meta.position_threshold_mm2, {-1e6, 1e6});
    m.field("rotation_threshold_rad", v.meta.rotation_threshold_rad, {-10, 10});
    m.field("completion_check", v.meta.completion_check);
    m.field("completion_threshold_mm2", v.meta.completion_threshold_mm2, {0, 1e6});
    m.field("progress_check", v.meta.progress_check);
    m.field("progress_min_ratio", v.meta.progress_min_ratio, {-10, 10});
    m.field("view_check", v.meta.view_check);
    m.field("view_min_ratio", v.meta.view_min_ratio, {-10, 10});
    m.field("view_min_distance_mm", v.meta.view_min_distance_mm, {0, 1000});
    m.field("view_last_step", v.meta.view_last_step, {1, 100});
    m.field("thresholds_file", v.thresholds_file);
    m.finish();
  }
  {
    auto l = s.child("limits");
    l.field("max_translation_m", v.limits.max_translation_m, {1e-5, 0.05});
    l.field("max_rotation_rad", v.limits.max_rotation_rad, {0, 1.5708});
    auto lo = from_vec3(v.limits.workspace_min_m), hi = from_vec3(v.limits.workspace_max_m);
    l.vector("workspace_min_m", lo, 3, {-2, 2});
    l.vector("workspace_max_m", hi, 3, {-2, 2});
    for (int i = 0; i < 3; ++i)
      if (lo[i] >= hi[i]) l.fail("workspace_max_m", "must be above workspace_min_m on every axis");
    v.limits.workspace_min_m = to_vec3(lo);
    v.limits.workspace_max_m = to_vec3(hi);
    l.finish();
  }
  {
    auto c = s.child("cloud");
    c.vector("crop_min_m", v.cloud.crop_min_m, 3, {-5, 5});
    c.vector("crop_max_m", v.cloud.crop_max_m, 3, {-5, 5});
    for (int i = 0; i < 3; ++i)
      if (v.cloud.crop_min_m[i] >= v.cloud.crop_max_m[i])
        c.fail("crop_max_m", "must be above crop_min_m on every axis");
    c.field("remove_table_plane", v.cloud.remove_table_plane);
    c.field("table_distance_m", v.cloud.table_distance_m, {0, 0.05});
    c.field("remove_outliers", v.cloud.remove_outliers);
    c.field("outlier_neighbours", v.cloud.outlier_neighbours, {1, 200});
    c.field("outlier_stddev", v.cloud.outlier_stddev, {0.1, 100});
    c.field("min_valid_points", v.cloud.min_valid_points, {16, 1000000});
    c.field("manipulation_neighbours", v.cloud.manipulation_neighbours, {1, 1024});
    c.field("input_draws", v.cloud.input_draws, {1, 32});
    c.finish();
  }
  {
    auto u = s.child("surgeon");
    std::string gesture = to_string(v.surgeon.pedal.kind);
    u.choice("pedal_gesture", gesture, {"tap", "hold"});
    v.surgeon.pedal.kind = parse_pedal_gesture(gesture);
    u.field("pedal_tap_max_s", v.surgeon.pedal.tap_max_s, {0.05, 10.0});
    u.field("pedal_hold_s", v.surgeon.pedal.hold_s, {0.05, 10.0});
    u.field("presence_required", v.surgeon.presence_required);
    u.finish();
  }
  {
    auto c = s.child("capture");
    c.field("directory", v.capture.directory);
    if (v.capture.directory.empty()) c.fail("directory", "must name a directory");
    c.field("max_return_m", v.capture.max_return_m, {0, 0.2});
    c.field("return_tolerance_m", v.capture.return_tolerance_m, {0.0001, 0.02});
    c.field("return_timeout_s", v.capture.return_timeout_s, {0.1, 600});
    c.finish();
  }
  s.field("termination_mm", v.termination_mm, {0, 100});
  s.field("step_gain", v.step_gain, {0.01, 1.0});
  s.field("max_steps", v.max_steps, {1, 10000});
  s.field("success_chamfer_mm", v.success_chamfer_mm, {0, 1000});
  s.field("max_frame_age_s", v.max_frame_age_s, {0.001, 60});
  s.field("max_decision_age_s", v.max_decision_age_s, {0.001, 60});
  s.field("arm_heartbeat_s", v.arm_heartbeat_s, {0.001, 60});
  s.field("settle_s", v.settle_s, {0, 30});
  s.field("rest_timeout_s", v.rest_timeout_s, {0.1, 600});
  s.field("rate_hz", v.rate_hz, {0.01, 100});
  s.field("real_time", v.real_time);
  s.field("handover_timeout_s", v.handover_timeout_s, {0.01, 600});
  s.field("record_dir", v.record_dir);
  s.finish();
}

}  // namespace tissueguard::config

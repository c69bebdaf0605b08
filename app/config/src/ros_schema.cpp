#include <cmath>

#include "tissueguard/config/schema.h"

namespace tissueguard::config {

namespace {

// ROS graph resource names: letters, digits, '_' and '/' (leading '/' allowed). An empty
// name is allowed only where the field is optional.
void check_name(Section& s, const std::string& key, const std::string& value, bool optional) {
  if (value.empty()) {
    if (!optional) s.fail(key, "must not be empty");
    return;
  }
  for (char c : value) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '/';
    if (!ok) s.fail(key, "'" + value + "' is not a valid ROS name (letters, digits, _ and /)");
  }
}

// A node's caller id, or a prefix of one ending in '*' (anonymous nodes); empty: any.
void check_publisher(Section& s, const std::string& key, const std::string& value) {
  const bool wildcard = !value.empty() && value.back() == '*';
  const std::string name = wildcard ? value.substr(0, value.size() - 1) : value;
  if (wildcard && (name.empty() || name == "/")) {
    s.fail(key, "'" + value + "' matches every node: leave it empty to pin the first one seen");
  }
  check_name(s, key, name, true);
}

}  // namespace

void bind(Section& s, hw::RosSettings& v) {
  s.field("master_uri", v.master_uri);
  if (!v.master_uri.empty() && v.master_uri.rfind("http://", 0) != 0) {
    s.fail("master_uri", "must start with http:// (e.g. http://127.0.0.1:11311)");
  }
  s.field("node_name", v.node_name);
  check_name(s, "node_name", v.node_name, false);
  s.field("ros_namespace", v.ros_namespace);
  check_name(s, "ros_namespace", v.ros_namespace, true);
  s.field("arm", v.arm);
  check_name(s, "arm", v.arm, false);
  s.field("second_arm", v.second_arm);
  check_name(s, "second_arm", v.second_arm, true);
  if (!v.second_arm.empty() && v.second_arm == v.arm) {
    s.fail("second_arm", "must differ from arm '" + v.arm + "'");
  }
  s.field("teleop_pair", v.teleop_pair);
  check_name(s, "teleop_pair", v.teleop_pair, false);
  s.field("second_teleop_pair", v.second_teleop_pair);
  check_name(s, "second_teleop_pair", v.second_teleop_pair, true);
  s.field("console_namespace", v.console_namespace);
  check_name(s, "console_namespace", v.console_namespace, false);
  s.choice("command_topic", v.command_topic, {"servo_cp", "move_cp"});
  s.choice("dvrk_version", v.dvrk_version, {"2.0", "2.1", "2.2", "2.3", "2.4"});
  s.choice("teleop_select", v.teleop_select, {"auto", "select", "select_teleop_psm"});
  s.field("base_frame", v.base_frame);
  check_name(s, "base_frame", v.base_frame, true);
  s.field("camera_topic", v.camera_topic);
  check_name(s, "camera_topic", v.camera_topic, false);
  s.vector("base_from_camera", v.base_from_camera, 7, {-10, 10});
  {
    const double n = std::sqrt(v.base_from_camera[3] * v.base_from_camera[3] +
                               v.base_from_camera[4] * v.base_from_camera[4] +
                               v.base_from_camera[5] * v.base_from_camera[5] +
                               v.base_from_camera[6] * v.base_from_camera[6]);
    if (std::abs(n - 1.0) > 1e-3) {
      s.fail("base_from_camera",
             "quaternion (qx qy qz qw) must have unit norm, has " + std::to_string(n));
    }
  }
  s.vector("workspace_min_m", v.workspace_min_m, 3, {-2, 2});
  s.vector("workspace_max_m", v.workspace_max_m, 3, {-2, 2});
  for (int i = 0; i < 3; ++i) {
    if (v.workspace_min_m[i] >= v.workspace_max_m[i]) {
      s.fail("workspace_max_m", "each component must exceed workspace_min_m's");
    }
  }
  s.field("max_step_m", v.max_step_m, {0.0001, 0.05});
  s.field("max_step_rad", v.max_step_rad, {0.001, 1.6});
  s.field("max_frame_age_s", v.max_frame_age_s, {0.01, 60});
  s.field("arm_timeout_s", v.arm_timeout_s, {0.01, 60});
  s.field("rest_band_m", v.rest_band_m, {1e-6, 0.005});
  s.field("rest_band_rad", v.rest_band_rad, {1e-5, 0.1});
  s.field("connect_timeout_s", v.connect_timeout_s, {0.1, 600});
  s.field("handover_timeout_s", v.handover_timeout_s, {0.1, 600});
  s.field("pedal_acknowledge_topic", v.pedal_acknowledge_topic);
  check_name(s, "pedal_acknowledge_topic", v.pedal_acknowledge_topic, true);
  s.field("pedal_hand_back_topic", v.pedal_hand_back_topic);
  check_name(s, "pedal_hand_back_topic", v.pedal_hand_back_topic, true);
  s.field("operator_present_topic", v.operator_present_topic);
  check_name(s, "operator_present_topic", v.operator_present_topic, true);
  s.field("supervision_namespace", v.supervision_namespace);
  check_name(s, "supervision_namespace", v.supervision_namespace, true);
  {
    Section a = s.child("acting_topics");
    a.field("acknowledge", v.acknowledge_topic);
    a.field("hand_back", v.hand_back_topic);
    a.field("protocol", v.protocol_topics);
    a.finish();
  }
  if ((v.acknowledge_topic || v.hand_back_topic || v.protocol_topics) &&
      v.supervision_namespace.empty()) {
    s.fail("acting_topics", "needs ros.supervision_namespace (the acting topics live there)");
  }
  s.field("arm_publisher", v.arm_publisher);
  check_publisher(s, "arm_publisher", v.arm_publisher);
  s.field("console_publisher", v.console_publisher);
  check_publisher(s, "console_publisher", v.console_publisher);
  s.field("camera_publisher", v.camera_publisher);
  check_publisher(s, "camera_publisher", v.camera_publisher);
  s.field("record_bag", v.record_bag);
  s.field("bag_path", v.bag_path);
  if (v.record_bag && v.bag_path.empty()) s.fail("bag_path", "must be set when record_bag is on");
  s.finish();
}

}  // namespace tissueguard::config

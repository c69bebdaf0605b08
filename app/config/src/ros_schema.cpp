#include "tissueguard/config/schema.h"

namespace tissueguard::config {

void bind(Section& s, RosSettings& v) {
  s.field("master_uri", v.master_uri);
  s.field("arm", v.arm);
  s.field("second_arm", v.second_arm);
  s.field("teleop_pair", v.teleop_pair);
  s.choice("command_topic", v.command_topic, {"servo_cp", "move_cp"});
  s.choice("dvrk_version", v.dvrk_version, {"2.0", "2.1", "2.2", "2.3", "2.4"});
  s.field("camera_topic", v.camera_topic);
  s.vector("base_from_camera", v.base_from_camera, 7, {-10, 10});
  s.field("connect_timeout_s", v.connect_timeout_s, {0.1, 600});
  s.field("record_bag", v.record_bag);
  s.finish();
}

}  // namespace tissueguard::config

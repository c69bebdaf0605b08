#pragma once
// Helpers shared by the ROS1 backend tests: settings for the fake dVRK, a loop that drives
// the backend like the servo loop does, and in-process taps on topics.
#include <ros/ros.h>
#include <std_msgs/Bool.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ros_graph.h"
#include "tissueguard/hw/ros1/ros1_backend.h"

namespace tg_test {

inline tissueguard::hw::RosSettings fake_settings() {
  tissueguard::hw::RosSettings s;
  s.master_uri = graph().uri();
  s.node_name = "tissueguard_test";
  s.connect_timeout_s = 10.0;
  s.handover_timeout_s = 1.0;
  s.max_frame_age_s = 0.5;
  s.arm_timeout_s = 0.3;
  s.max_step_m = 0.004;  // config/dvrk.yaml's: 80 % of the PSM's 5 mm tracking limit
  return s;
}

/// Activates the backend's camera (the arm's motion interlock needs its frames) and arm, as
/// the session does, and returns the arm.
inline tissueguard::hw::ros1::DvrkArm& activate(tissueguard::hw::ros1::Ros1Backend& backend) {
  backend.camera().activate();
  backend.arm().activate();
  backend.arm().read();
  return backend.arm();
}

/// Calls read(), then `body`, then write() at ~100 Hz for `seconds`.
template <class Body>
void drive(tissueguard::hw::Arm& arm, double seconds, Body body) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    arm.read();
    body();
    arm.write();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

/// A latched Bool publisher for the fake's test hooks (/fake_dvrk/<name>).
class Hook {
 public:
  explicit Hook(const std::string& name) {
    ros::NodeHandle nh;
    pub_ = nh.advertise<std_msgs::Bool>("/fake_dvrk/" + name, 1);
  }
  void set(bool v) {
    if (!wait_until([this] { return pub_.getNumSubscribers() > 0; }, 5.0)) {
      throw std::runtime_error("fake_dvrk hook " + pub_.getTopic() + " has no subscriber");
    }
    std_msgs::Bool m;
    m.data = v;
    pub_.publish(m);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // let the fake act on it
  }

 private:
  ros::Publisher pub_;
};

}  // namespace tg_test

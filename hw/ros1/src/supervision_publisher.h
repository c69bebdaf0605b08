#pragma once
// The supervision topics under ros.supervision_namespace (docs/dvrk.md, "Supervision on
// ROS"): state (diagnostic_msgs/DiagnosticArray, latched, on change), uncertainty
// (std_msgs/Float64MultiArray per step, layout in its dim label) and events
// (diagnostic_msgs/DiagnosticArray). Publishing never blocks the tick.
#include <ros/ros.h>

#include <memory>
#include <string>

#include "ros_node.h"
#include "tissueguard/core/supervision_sink.h"

namespace tissueguard::hw::ros1 {

/// The order of the uncertainty array (also written into layout.dim[0].label).
inline constexpr const char* kUncertaintyLayout =
    "ros_time_s,time_s,step,t,var_p_mm2,var_r_rad,u_p_mm2,u_r_rad,threshold_p_mm2,threshold_r_rad,"
    "checked,request";

class SupervisionPublisher final : public SupervisionSink {
 public:
  SupervisionPublisher(std::shared_ptr<RosNode> node, const std::string& ns);
  void state(const std::string& state, const std::string& reason, int step, double time_s) override;
  void step(const SupervisionStep& s) override;
  void event(const std::string& kind, const std::string& text, int step, double time_s) override;
  void trial_reset(const std::string& goal_file, int trial, int trials) override;

 private:
  std::shared_ptr<RosNode> node_;
  ros::Publisher state_, uncertainty_, events_, reset_;
};

}  // namespace tissueguard::hw::ros1

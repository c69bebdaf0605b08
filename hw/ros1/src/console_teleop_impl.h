#pragma once
// ConsoleTeleop over the console's topics: /<pair>/following and /<console>/teleop/enabled.
#include <ros/ros.h>
#include <std_msgs/Bool.h>

#include <memory>
#include <mutex>
#include <string>

#include "publisher_pin.h"
#include "ros_node.h"
#include "tissueguard/hw/ros1/console_teleop.h"

namespace tissueguard::hw::ros1 {

class ConsoleTeleopImpl final : public ConsoleTeleop {
 public:
  ConsoleTeleopImpl(std::shared_ptr<RosNode> node, const std::string& prefix,
                    std::string console_namespace, std::string teleop_pair,
                    std::shared_ptr<PublisherPin> pin);
  ~ConsoleTeleopImpl() override;
  std::optional<Pose> next_goal(const Pose& measured, double now_s) override;
  bool finished() const override { return false; }  // the surgeon hands back at the console
  std::string describe() const override;
  bool following() const override;
  bool enabled() const override;

 private:
  std::shared_ptr<RosNode> node_;
  std::string console_namespace_;
  std::string pair_;
  std::shared_ptr<PublisherPin> pin_;  ///< the dVRK's node (the arm's pin); nullptr: any
  ros::Subscriber sub_following_, sub_enabled_;
  mutable std::mutex mutex_;
  bool following_{false};
  bool enabled_{false};
};

}  // namespace tissueguard::hw::ros1

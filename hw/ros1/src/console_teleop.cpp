#include "console_teleop_impl.h"

namespace tissueguard::hw::ros1 {

ConsoleTeleopImpl::ConsoleTeleopImpl(std::shared_ptr<RosNode> node, const std::string& prefix,
                                     std::string console_namespace, std::string teleop_pair)
    : node_(std::move(node)), console_namespace_(std::move(console_namespace)),
      pair_(std::move(teleop_pair)) {
  ros::NodeHandle& nh = node_->handle();
  sub_following_ = nh.subscribe<std_msgs::Bool>(
      prefix + "/" + pair_ + "/following", 10, [this](const std_msgs::Bool::ConstPtr& m) {
        std::lock_guard<std::mutex> lock(mutex_);
        following_ = m->data;
      });
  sub_enabled_ = nh.subscribe<std_msgs::Bool>(
      prefix + "/" + console_namespace_ + "/teleop/enabled", 10, [this](const std_msgs::Bool::ConstPtr& m) {
        std::lock_guard<std::mutex> lock(mutex_);
        enabled_ = m->data;
      });
}

ConsoleTeleopImpl::~ConsoleTeleopImpl() {
  sub_following_.shutdown();
  sub_enabled_.shutdown();
}

std::optional<Pose> ConsoleTeleopImpl::next_goal(const Pose&, double) {
  return std::nullopt;  // the MTM streams servo_cp to the PSM itself
}

std::string ConsoleTeleopImpl::describe() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return "dVRK console " + pair_ + (enabled_ ? " enabled" : " disabled") +
         (following_ ? ", following" : ", not following");
}

bool ConsoleTeleopImpl::following() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return following_;
}

bool ConsoleTeleopImpl::enabled() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return enabled_;
}

}  // namespace tissueguard::hw::ros1

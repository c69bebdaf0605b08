#include "console_teleop_impl.h"

namespace tissueguard::hw::ros1 {

ConsoleTeleopImpl::ConsoleTeleopImpl(std::shared_ptr<RosNode> node, const std::string& prefix,
                                     std::string console_namespace, std::string teleop_pair,
                                     std::shared_ptr<PublisherPin> pin)
    : node_(std::move(node)),
      console_namespace_(std::move(console_namespace)),
      pair_(std::move(teleop_pair)),
      pin_(std::move(pin)) {
  ros::NodeHandle& nh = node_->handle();
  auto sub = [&](const std::string& topic, bool ConsoleTeleopImpl::*field) {
    return subscribe_event<std_msgs::Bool>(
        nh, topic, 10, [this, topic, field](const ros::MessageEvent<std_msgs::Bool const>& e) {
          if (pin_ && !pin_->admit(e.getPublisherName(), topic)) return;
          std::lock_guard<std::mutex> lock(mutex_);
          this->*field = e.getMessage()->data;
        });
  };
  sub_following_ = sub(prefix + "/" + pair_ + "/following", &ConsoleTeleopImpl::following_);
  sub_enabled_ =
      sub(prefix + "/" + console_namespace_ + "/teleop/enabled", &ConsoleTeleopImpl::enabled_);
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

#pragma once
// Which node a subscriber believes. ROS1 has no authentication: any node on the master may
// publish on any topic, and a subscriber connects to every publisher the master lists. A
// PublisherPin believes one publisher (its caller id): the configured one (an exact node
// name, or a prefix ending in '*' for anonymous nodes such as the dVRK console's), or, when
// none is configured, the first one seen. Messages from any other node are refused and
// counted, with one warning per refused node on stderr. Thread-safe (callbacks run on the
// node's spinner threads).
#include <ros/ros.h>

#include <cstdio>
#include <mutex>
#include <set>
#include <string>
#include <utility>

namespace tissueguard::hw::ros1 {

class PublisherPin {
 public:
  /// `what`: what is believed, for the warning ("the arm's state"); `pattern`: the node
  /// allowed (empty: any, the first seen is pinned); `key`: its config key, for the warning.
  PublisherPin(std::string what, std::string pattern, std::string key)
      : what_(std::move(what)), pattern_(std::move(pattern)), key_(std::move(key)) {
    // Caller ids are global names: "/dvrk_*" and "dvrk_*" mean the same node.
    if (!pattern_.empty() && pattern_.front() != '/') pattern_.insert(pattern_.begin(), '/');
  }

  /// True when a message on `topic` from `publisher` is believed.
  bool admit(const std::string& publisher, const std::string& topic) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pinned_.empty() && matches(publisher)) pinned_ = publisher;
    if (publisher == pinned_) return true;
    ++refused_;
    if (warned_.insert(publisher).second) {
      const std::string believed = pinned_.empty() ? "a node matching '" + pattern_ + "'" : pinned_;
      std::fprintf(stderr, "tissueguard: refused %s from %s: %s is believed only from %s (%s)\n",
                   topic.c_str(), publisher.c_str(), what_.c_str(), believed.c_str(), key_.c_str());
    }
    return false;
  }

  /// The node believed (empty until the first matching message).
  std::string pinned() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return pinned_;
  }
  /// Messages refused so far.
  long refused() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return refused_;
  }

 private:
  bool matches(const std::string& publisher) const {
    if (pattern_.empty()) return true;
    if (pattern_.back() == '*')
      return publisher.compare(0, pattern_.size() - 1, pattern_, 0, pattern_.size() - 1) == 0;
    return publisher == pattern_;
  }

  const std::string what_;
  std::string pattern_;
  const std::string key_;
  mutable std::mutex mutex_;
  std::string pinned_;
  long refused_{0};
  std::set<std::string> warned_;
};

/// Subscribes `f(const ros::MessageEvent<M const>&)`: the event carries the publisher's
/// caller id, which a plain message callback does not see.
template <class M, class F>
ros::Subscriber subscribe_event(ros::NodeHandle& nh, const std::string& topic, uint32_t queue, F f,
                                const ros::TransportHints& hints = ros::TransportHints()) {
  using Event = const ros::MessageEvent<M const>&;
  return nh.subscribe<M, Event>(topic, queue, boost::function<void(Event)>(std::move(f)),
                                ros::VoidConstPtr(), hints);
}

}  // namespace tissueguard::hw::ros1

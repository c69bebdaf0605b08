#pragma once
// The process's one roscpp node. roscpp can be initialised only once per process, so every
// backend object shares this node, its NodeHandle and its AsyncSpinner thread (callbacks run
// there, never on the control thread). The node lives until the process exits.
#include <ros/ros.h>

#include <memory>
#include <mutex>
#include <string>

namespace tissueguard::hw::ros1 {

class RosNode {
 public:
  /// The node, initialised on first use against `master_uri` (empty: $ROS_MASTER_URI).
  /// Waits at most `connect_timeout_s` for the master; throws HardwareError when the master
  /// cannot be reached or when a later call names another master.
  static std::shared_ptr<RosNode> acquire(const std::string& master_uri,
                                          const std::string& node_name,
                                          double connect_timeout_s);

  ros::NodeHandle& handle() { return *nh_; }

  /// Session clock [s]: ROS time (wall time on the dVRK, no /use_sim_time) minus the ROS
  /// time at which this node started. Every stamp the backend hands out is on this clock.
  double now_s() const { return to_session(ros::Time::now()); }
  /// A header stamp on the session clock; a zero stamp (invalid data on the dVRK) is 0.
  double to_session(const ros::Time& t) const {
    return t.isZero() ? 0.0 : (t - epoch_).toSec();
  }
  const ros::Time& epoch() const { return epoch_; }
  const std::string& master_uri() const { return master_uri_; }

  ~RosNode();

 private:
  RosNode() = default;
  std::unique_ptr<ros::NodeHandle> nh_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  ros::Time epoch_;
  std::string master_uri_;
};

}  // namespace tissueguard::hw::ros1

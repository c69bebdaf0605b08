#pragma once
// Optional rosbag of what the backend commanded and measured, written beside the JSONL
// episode record. Thread-safe: subscriber callbacks and the control thread both write.
#include <crtk_msgs/OperatingState.h>
#include <crtk_msgs/StringStamped.h>
#include <diagnostic_msgs/KeyValue.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/time.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Empty.h>
#include <std_msgs/String.h>

#include <memory>
#include <mutex>
#include <string>

namespace tissueguard::hw::ros1 {

class BagRecorder {
 public:
  /// Opens `path` for writing (truncates). Throws HardwareError when it cannot, or when the
  /// build has no rosbag support.
  explicit BagRecorder(const std::string& path);
  ~BagRecorder();
  BagRecorder(const BagRecorder&) = delete;
  BagRecorder& operator=(const BagRecorder&) = delete;

  void write(const std::string& topic, const ros::Time& t, const geometry_msgs::PoseStamped& m);
  void write(const std::string& topic, const ros::Time& t,
             const geometry_msgs::TransformStamped& m);
  void write(const std::string& topic, const ros::Time& t, const crtk_msgs::OperatingState& m);
  void write(const std::string& topic, const ros::Time& t, const crtk_msgs::StringStamped& m);
  void write(const std::string& topic, const ros::Time& t, const std_msgs::Bool& m);
  void write(const std::string& topic, const ros::Time& t, const std_msgs::Empty& m);
  void write(const std::string& topic, const ros::Time& t, const std_msgs::String& m);
  void write(const std::string& topic, const ros::Time& t, const diagnostic_msgs::KeyValue& m);
  void write(const std::string& topic, const ros::Time& t, const sensor_msgs::JointState& m);
  void close();
  const std::string& path() const { return path_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  std::mutex mutex_;
};

}  // namespace tissueguard::hw::ros1

#pragma once
// DvrkCamera on a sensor_msgs/PointCloud2 topic.
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>

#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "publisher_pin.h"
#include "ros_node.h"
#include "tissueguard/hw/ros1/dvrk_camera.h"

namespace tissueguard::hw::ros1 {

/// xyz of a PointCloud2 as 3 x N floats [m]; NaN where the sensor had no depth. Throws
/// CloudError when x, y or z is missing or not FLOAT32/FLOAT64, or the sizes disagree.
Eigen::Matrix3Xf xyz_from_cloud(const sensor_msgs::PointCloud2& msg);

class PointCloud2Camera final : public DvrkCamera {
 public:
  /// `publisher`: the node whose clouds are believed (ros.camera_publisher; empty: the
  /// first node seen); clouds from any other node are refused and counted.
  PointCloud2Camera(std::shared_ptr<RosNode> node, std::string topic,
                    Eigen::Isometry3d base_from_camera, double max_frame_age_s,
                    double connect_timeout_s, std::string publisher = "");
  ~PointCloud2Camera() override;

  void configure() override;
  void activate() override;
  void read() override {}
  void deactivate() override;

  std::optional<CameraFrame> latest() const override;
  double frame_age_s(double now_s) const override;
  bool stale(double now_s) const override;
  long zero_stamps_ignored() const override;
  long frames_received() const override;
  /// The last cloud that could not be used (empty when none).
  std::string last_error() const;
  /// Clouds refused because another node than the believed one published them.
  long foreign_clouds_refused() const { return pin_.refused(); }

 private:
  void on_cloud(const sensor_msgs::PointCloud2::ConstPtr& msg);

  std::shared_ptr<RosNode> node_;
  std::string topic_;
  Eigen::Isometry3d base_from_camera_;
  double max_frame_age_s_;
  double connect_timeout_s_;
  ros::Subscriber sub_;
  PublisherPin pin_;
  mutable std::mutex mutex_;
  std::optional<CameraFrame> latest_;
  long zero_stamps_{0};
  long frames_{0};
  double received_s_{0.0};  ///< session time the newest frame arrived [s]
  std::string last_error_;
};

}  // namespace tissueguard::hw::ros1

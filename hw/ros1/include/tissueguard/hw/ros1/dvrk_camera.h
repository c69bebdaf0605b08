#pragma once
// A depth camera on a sensor_msgs/PointCloud2 topic (realsense-ros: /camera/depth/color/points
// on ROS1 launches, /camera/camera/depth/color/points on ROS2-era ones). Frames carry the
// camera->base extrinsics from the configuration; a zero header stamp means invalid data and
// the frame is dropped.
#include "tissueguard/core/depth_camera.h"

namespace tissueguard::hw::ros1 {

class DvrkCamera : public DepthCamera {
 public:
  /// Age of the newest frame at `now_s` [s]: the larger of its stamp's age and the time
  /// since it arrived (infinity before the first frame).
  virtual double frame_age_s(double now_s) const = 0;
  /// True when no frame is younger than ros.max_frame_age_s.
  virtual bool stale(double now_s) const = 0;
  virtual long zero_stamps_ignored() const = 0;
  virtual long frames_received() const = 0;
};

}  // namespace tissueguard::hw::ros1

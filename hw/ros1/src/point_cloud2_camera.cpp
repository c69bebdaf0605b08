#include "point_cloud2_camera.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <limits>
#include <thread>

#include "tissueguard/core/error.h"

namespace tissueguard::hw::ros1 {

namespace {

struct FieldView {
  std::uint32_t offset{0};
  std::uint8_t datatype{0};
  bool found{false};
};

FieldView find_field(const sensor_msgs::PointCloud2& msg, const char* name) {
  FieldView v;
  for (const auto& f : msg.fields) {
    if (f.name == name) {
      v.offset = f.offset;
      v.datatype = f.datatype;
      v.found = true;
    }
  }
  return v;
}

float read_value(const std::uint8_t* p, std::uint8_t datatype) {
  if (datatype == sensor_msgs::PointField::FLOAT32) {
    float f;
    std::memcpy(&f, p, sizeof f);
    return f;
  }
  double d;
  std::memcpy(&d, p, sizeof d);
  return static_cast<float>(d);
}

}  // namespace

Eigen::Matrix3Xf xyz_from_cloud(const sensor_msgs::PointCloud2& msg) {
  const FieldView fx = find_field(msg, "x"), fy = find_field(msg, "y"), fz = find_field(msg, "z");
  for (const FieldView* f : {&fx, &fy, &fz}) {
    if (!f->found) throw CloudError("PointCloud2: no x, y or z field");
    if (f->datatype != sensor_msgs::PointField::FLOAT32 &&
        f->datatype != sensor_msgs::PointField::FLOAT64) {
      throw CloudError("PointCloud2: xyz fields must be FLOAT32 or FLOAT64");
    }
    const std::uint32_t size = f->datatype == sensor_msgs::PointField::FLOAT32 ? 4 : 8;
    if (f->offset + size > msg.point_step) {
      throw CloudError("PointCloud2: field offset beyond point_step");
    }
  }
  if (msg.is_bigendian) throw CloudError("PointCloud2: big-endian clouds are not supported");
  const std::size_t n = static_cast<std::size_t>(msg.width) * msg.height;
  if (msg.height > 0 && (static_cast<std::size_t>(msg.row_step) * (msg.height - 1) +
                             static_cast<std::size_t>(msg.point_step) * msg.width >
                         msg.data.size())) {
    throw CloudError("PointCloud2: data holds " + std::to_string(msg.data.size()) +
                     " bytes, less than width x height x point_step");
  }
  Eigen::Matrix3Xf out(3, static_cast<Eigen::Index>(n));
  Eigen::Index k = 0;
  for (std::uint32_t r = 0; r < msg.height; ++r) {
    const std::uint8_t* row = msg.data.data() + static_cast<std::size_t>(r) * msg.row_step;
    for (std::uint32_t c = 0; c < msg.width; ++c, ++k) {
      const std::uint8_t* p = row + static_cast<std::size_t>(c) * msg.point_step;
      out(0, k) = read_value(p + fx.offset, fx.datatype);
      out(1, k) = read_value(p + fy.offset, fy.datatype);
      out(2, k) = read_value(p + fz.offset, fz.datatype);
    }
  }
  return out;
}

PointCloud2Camera::PointCloud2Camera(std::shared_ptr<RosNode> node, std::string topic,
                                     Eigen::Isometry3d base_from_camera, double max_frame_age_s,
                                     double connect_timeout_s, std::string publisher)
    : node_(std::move(node)),
      topic_(std::move(topic)),
      base_from_camera_(base_from_camera),
      max_frame_age_s_(max_frame_age_s),
      connect_timeout_s_(connect_timeout_s),
      pin_("the camera's view", std::move(publisher), "ros.camera_publisher") {}

PointCloud2Camera::~PointCloud2Camera() { sub_.shutdown(); }

void PointCloud2Camera::configure() {
  if (sub_) return;
  // Queue of 1: only the newest frame matters, older ones would only add latency.
  // The publisher's caller id comes with the event: a cloud from another node is refused.
  sub_ = subscribe_event<sensor_msgs::PointCloud2>(
      node_->handle(), topic_, 1,
      [this](const ros::MessageEvent<sensor_msgs::PointCloud2 const>& e) {
        if (pin_.admit(e.getPublisherName(), topic_)) on_cloud(e.getConstMessage());
      },
      ros::TransportHints().tcpNoDelay());
}

void PointCloud2Camera::activate() {
  configure();
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(connect_timeout_s_);
  while (frames_received() == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      throw HardwareError("camera: no valid sensor_msgs/PointCloud2 on " + topic_ + " within " +
                          std::to_string(connect_timeout_s_) +
                          " s (ros.camera_topic; is the RealSense launched with the point "
                          "cloud filter on?)");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

void PointCloud2Camera::deactivate() {}

void PointCloud2Camera::on_cloud(const sensor_msgs::PointCloud2::ConstPtr& msg) {
  if (msg->header.stamp.isZero()) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++zero_stamps_;  // invalid data by the dVRK's convention: never becomes a frame
    return;
  }
  CameraFrame frame;
  try {
    frame.points_m = xyz_from_cloud(*msg);
  } catch (const CloudError& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    last_error_ = topic_ + ": " + e.what();
    return;
  }
  frame.stamp_s = node_->to_session(msg->header.stamp);
  frame.frame_id = msg->header.frame_id;
  frame.base_from_camera = base_from_camera_;
  if (msg->height > 1) {
    frame.width = static_cast<int>(msg->width);
    frame.height = static_cast<int>(msg->height);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  frame.sequence = ++frames_;
  received_s_ = node_->now_s();
  latest_ = std::move(frame);
}

std::optional<CameraFrame> PointCloud2Camera::latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_;
}

double PointCloud2Camera::frame_age_s(double now_s) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!latest_) return std::numeric_limits<double>::infinity();
  // The older of stamp age and arrival age: a camera PC whose clock runs ahead would
  // otherwise make a frozen stream look fresh.
  return std::max(now_s - latest_->stamp_s, now_s - received_s_);
}

bool PointCloud2Camera::stale(double now_s) const { return !(frame_age_s(now_s) <= max_frame_age_s_); }

long PointCloud2Camera::zero_stamps_ignored() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return zero_stamps_;
}

long PointCloud2Camera::frames_received() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return frames_;
}

std::string PointCloud2Camera::last_error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_error_;
}

}  // namespace tissueguard::hw::ros1

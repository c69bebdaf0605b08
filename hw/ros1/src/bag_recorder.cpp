#include "bag_recorder.h"

#include "tissueguard/core/error.h"

#ifdef TG_HAVE_ROSBAG
#include <rosbag/bag.h>
#endif

namespace tissueguard::hw::ros1 {

#ifdef TG_HAVE_ROSBAG
struct BagRecorder::Impl {
  rosbag::Bag bag;
  bool open{false};
};

BagRecorder::BagRecorder(const std::string& path) : impl_(std::make_unique<Impl>()), path_(path) {
  try {
    impl_->bag.open(path, rosbag::bagmode::Write);
    impl_->open = true;
  } catch (const rosbag::BagException& e) {
    throw HardwareError("ros.bag_path: cannot write rosbag '" + path + "': " + e.what());
  }
}

BagRecorder::~BagRecorder() { close(); }

void BagRecorder::close() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (impl_ && impl_->open) {
    impl_->bag.close();
    impl_->open = false;
  }
}

#define TG_BAG_WRITE(Type)                                                               \
  void BagRecorder::write(const std::string& topic, const ros::Time& t, const Type& m) { \
    std::lock_guard<std::mutex> lock(mutex_);                                            \
    if (impl_->open) impl_->bag.write(topic, t.isZero() ? ros::Time::now() : t, m);      \
  }
#else
struct BagRecorder::Impl {};

BagRecorder::BagRecorder(const std::string& path) : path_(path) {
  throw HardwareError("ros.record_bag: this build has no rosbag support (librosbag-dev and "
                      "its pluginlib headers were not found at configure time)");
}
BagRecorder::~BagRecorder() = default;
void BagRecorder::close() {}
#define TG_BAG_WRITE(Type) \
  void BagRecorder::write(const std::string&, const ros::Time&, const Type&) {}
#endif

TG_BAG_WRITE(geometry_msgs::PoseStamped)
TG_BAG_WRITE(geometry_msgs::TransformStamped)
TG_BAG_WRITE(crtk_msgs::OperatingState)
TG_BAG_WRITE(crtk_msgs::StringStamped)
TG_BAG_WRITE(std_msgs::Bool)
TG_BAG_WRITE(std_msgs::Empty)
TG_BAG_WRITE(std_msgs::String)
TG_BAG_WRITE(diagnostic_msgs::KeyValue)
TG_BAG_WRITE(sensor_msgs::JointState)
#undef TG_BAG_WRITE

}  // namespace tissueguard::hw::ros1

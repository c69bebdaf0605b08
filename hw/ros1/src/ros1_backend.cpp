#include "tissueguard/hw/ros1/ros1_backend.h"

#include <sensor_msgs/Joy.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Empty.h>

#include <mutex>
#include <sstream>
#include <vector>

#include "bag_recorder.h"
#include "console_teleop_impl.h"
#include "crtk_arm.h"
#include "point_cloud2_camera.h"
#include "publisher_pin.h"
#include "ros_node.h"
#include "supervision_publisher.h"
#include "tissueguard/core/error.h"

namespace tissueguard::hw::ros1 {

namespace {

// "" -> "", "dvrk" or "/dvrk/" -> "/dvrk": prepended to absolute topic names.
std::string prefix(std::string ns) {
  while (!ns.empty() && ns.back() == '/') ns.pop_back();
  if (!ns.empty() && ns.front() != '/') ns.insert(ns.begin(), '/');
  return ns;
}

// sensor_msgs/Joy topics of the dVRK console: buttons[0] is the pedal (1 pressed) or the
// head sensor (1 present). Each pedal and presence topic believes one node (ros.
// console_publisher, else the first seen). The acting topics under supervision_namespace
// are read only when ros.acting_topics turns them on: any node could publish them.
class JoyInputs final : public ConsoleInputs {
 public:
  JoyInputs(std::shared_ptr<RosNode> node, const hw::RosSettings& s) : node_(std::move(node)) {
    using K = ConsoleInput::Kind;
    auto joy = [&](const std::string& topic, K kind, bool pinned) {
      if (topic.empty()) return;
      std::shared_ptr<PublisherPin> pin;
      if (pinned)
        pin = std::make_shared<PublisherPin>("the console's " + topic, s.console_publisher,
                                             "ros.console_publisher");
      subs_.push_back(subscribe_event<sensor_msgs::Joy>(
          node_->handle(), topic, 20,
          [this, kind, topic, pin](const ros::MessageEvent<sensor_msgs::Joy const>& e) {
            if (pin && !pin->admit(e.getPublisherName(), topic)) return;
            const auto& m = e.getMessage();
            if (m->buttons.empty()) return;  // not a pedal sample
            add(kind, m->buttons[0] != 0, pin ? "pedal" : "topic", topic, e.getPublisherName());
          }));
    };
    joy(s.pedal_acknowledge_topic, K::kAcknowledgePedal, true);
    joy(s.pedal_hand_back_topic, K::kHandBackPedal, true);
    joy(s.operator_present_topic, K::kOperatorPresent, true);
    if (s.supervision_namespace.empty()) return;
    std::string ns = s.supervision_namespace;
    while (!ns.empty() && ns.back() == '/') ns.pop_back();
    if (ns.empty() || ns.front() != '/') ns.insert(ns.begin(), '/');
    // Scripts answer like a pedal, through the same gesture and presence gates.
    if (s.acknowledge_topic) joy(ns + "/acknowledge", K::kAcknowledgePedal, false);
    if (s.hand_back_topic) joy(ns + "/hand_back", K::kHandBackPedal, false);
    if (!s.protocol_topics) return;
    // The lab's "tissue reset, ready" between a protocol's trials.
    const std::string ready = ns + "/protocol/ready";
    subs_.push_back(subscribe_event<std_msgs::Empty>(
        node_->handle(), ready, 10,
        [this, ready](const ros::MessageEvent<std_msgs::Empty const>& e) {
          add(K::kTissueReady, true, "topic", ready, e.getPublisherName());
        }));
    // The operator's verdict on a trial ("the shape is right": true).
    const std::string verdict = ns + "/protocol/verdict";
    subs_.push_back(subscribe_event<std_msgs::Bool>(
        node_->handle(), verdict, 10,
        [this, verdict](const ros::MessageEvent<std_msgs::Bool const>& e) {
          add(K::kVerdict, e.getMessage()->data != 0, "topic", verdict, e.getPublisherName());
        }));
  }
  std::vector<ConsoleInput> drain() override {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<ConsoleInput> out;
    out.swap(queue_);
    return out;
  }

 private:
  void add(ConsoleInput::Kind kind, bool value, const char* source, const std::string& topic,
           const std::string& publisher) {
    ConsoleInput c{kind, value, node_->now_s()};
    c.source = source;
    c.topic = topic;
    c.publisher = publisher;
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back(std::move(c));
  }

  std::shared_ptr<RosNode> node_;
  std::vector<ros::Subscriber> subs_;
  std::mutex mutex_;
  std::vector<ConsoleInput> queue_;
};

class Backend final : public Ros1Backend {
 public:
  explicit Backend(const hw::RosSettings& s) {
    if (auto why = step_settings_problem(s)) throw ConfigError(*why);
    if (s.base_from_camera.size() != 7) {
      throw ConfigError("ros.base_from_camera: needs 7 numbers (x y z [m], qx qy qz qw)");
    }
    node_ = RosNode::acquire(s.master_uri, s.node_name, s.connect_timeout_s);
    if (s.record_bag) bag_ = std::make_shared<BagRecorder>(s.bag_path);

    Eigen::Isometry3d base_from_camera = Eigen::Isometry3d::Identity();
    base_from_camera.translation() =
        Eigen::Vector3d(s.base_from_camera[0], s.base_from_camera[1], s.base_from_camera[2]);
    base_from_camera.linear() = Eigen::Quaterniond(s.base_from_camera[6], s.base_from_camera[3],
                                                   s.base_from_camera[4], s.base_from_camera[5])
                                    .normalized()
                                    .toRotationMatrix();
    camera_ = std::make_unique<PointCloud2Camera>(node_, s.camera_topic, base_from_camera,
                                                  s.max_frame_age_s, s.connect_timeout_s,
                                                  s.camera_publisher);

    CrtkArmOptions o;
    o.prefix = prefix(s.ros_namespace);
    o.arm = s.arm;
    o.console_namespace = s.console_namespace;
    o.teleop_pair = s.teleop_pair;
    // auto: both selection topics, since a console reads only the one of its release
    // (2.4: select by name; 2.0-2.3: select_teleop_psm) and a wrong guess never selects.
    o.select_by_name = s.teleop_select != "select_teleop_psm";
    o.select_key_value = s.teleop_select != "select";
    o.legacy_transform = s.dvrk_version == "2.0" || s.dvrk_version == "2.1";
    o.use_move_cp = s.command_topic == "move_cp";
    o.base_frame = s.base_frame;
    o.arm_timeout_s = s.arm_timeout_s;
    o.rest_band_m = s.rest_band_m;
    o.rest_band_rad = s.rest_band_rad;
    o.connect_timeout_s = s.connect_timeout_s;
    o.handover_timeout_s = s.handover_timeout_s;
    if (s.workspace_min_m.size() != 3 || s.workspace_max_m.size() != 3) {
      throw ConfigError("ros.workspace_min_m / workspace_max_m: need 3 numbers [m]");
    }
    o.limits.workspace_min_m =
        Eigen::Vector3d(s.workspace_min_m[0], s.workspace_min_m[1], s.workspace_min_m[2]);
    o.limits.workspace_max_m =
        Eigen::Vector3d(s.workspace_max_m[0], s.workspace_max_m[1], s.workspace_max_m[2]);
    o.limits.max_step_translation_m = s.max_step_m;
    o.limits.max_step_rotation_rad = s.max_step_rad;
    // No autonomous motion without a fresh frame (DESIGN: supervision and hand-over).
    PointCloud2Camera* cam = camera_.get();
    const double max_age = s.max_frame_age_s;
    MotionInterlock interlock = [cam, max_age](double now_s) -> std::optional<std::string> {
      if (!cam->stale(now_s)) return std::nullopt;
      const double age = cam->frame_age_s(now_s);
      std::ostringstream o2;
      o2.setf(std::ios::fixed);
      o2.precision(2);
      if (age == std::numeric_limits<double>::infinity()) {
        o2 << "no camera frame yet";
      } else {
        o2 << "camera frame " << age << " s old > " << max_age << " s (ros.max_frame_age_s)";
      }
      return o2.str();
    };
    o.release_by_unselect = !s.second_arm.empty();
    // One node publishes the dVRK's arms and console: believed for all of them.
    o.pin = std::make_shared<PublisherPin>("the dVRK's arm and console state", s.arm_publisher,
                                           "ros.arm_publisher");
    arm_ = std::make_unique<CrtkArm>(node_, o, interlock, bag_);

    if (!s.second_arm.empty()) {
      CrtkArmOptions o2 = o;
      o2.arm = s.second_arm;
      o2.teleop_pair = s.second_teleop_pair;
      o2.observe_only = true;
      o2.release_by_unselect = false;
      second_ = std::make_unique<CrtkArm>(node_, o2, MotionInterlock{}, bag_);
    }
    teleop_ = std::make_unique<ConsoleTeleopImpl>(node_, o.prefix, s.console_namespace,
                                                  s.teleop_pair, o.pin);
    inputs_ = std::make_unique<JoyInputs>(node_, s);
    if (!s.supervision_namespace.empty())
      supervision_ = std::make_unique<SupervisionPublisher>(node_, s.supervision_namespace);
  }

  ~Backend() override {
    inputs_.reset();
    arm_.reset();
    second_.reset();
    if (bag_) bag_->close();
  }

  DvrkArm& arm() override { return *arm_; }
  DvrkArm* second_arm() override { return second_.get(); }
  DvrkCamera& camera() override { return *camera_; }
  ConsoleTeleop& teleop() override { return *teleop_; }
  ConsoleInputs& console_inputs() override { return *inputs_; }
  SupervisionSink* supervision() override { return supervision_.get(); }
  double now_s() const override { return node_->now_s(); }

 private:
  std::shared_ptr<RosNode> node_;
  std::shared_ptr<BagRecorder> bag_;
  std::unique_ptr<PointCloud2Camera> camera_;
  std::unique_ptr<CrtkArm> arm_;
  std::unique_ptr<CrtkArm> second_;
  std::unique_ptr<ConsoleTeleopImpl> teleop_;
  std::unique_ptr<JoyInputs> inputs_;
  std::unique_ptr<SupervisionPublisher> supervision_;
};

}  // namespace

std::optional<std::string> step_settings_problem(const hw::RosSettings& s) {
  std::ostringstream m;
  m.setf(std::ios::fixed);
  m.precision(1);
  const double most = kServoShareOfTrackingLimit * kPsmTrackingLimitM;
  if (s.max_step_m > most + 1e-12) {
    m << "ros.max_step_m " << s.max_step_m * 1000.0 << " mm is above "
      << static_cast<int>(kServoShareOfTrackingLimit * 100.0 + 0.5) << " % of the PSM's "
      << kPsmTrackingLimitM * 1000.0 << " mm tracking limit: a servo_cp step that large faults "
      << "a real PSM (set ros.max_step_m to at most " << most * 1000.0
      << " mm, as config/dvrk.yaml does; larger steps go on move_cp)";
    return m.str();
  }
  return std::nullopt;
}

std::unique_ptr<Ros1Backend> make_ros1_backend(const hw::RosSettings& settings) {
  return std::make_unique<Backend>(settings);
}

}  // namespace tissueguard::hw::ros1

#pragma once
// DvrkArm over CRTK topics; see tissueguard/hw/ros1/dvrk_arm.h for the topics and rules.
#include <crtk_msgs/OperatingState.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>

#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "bag_recorder.h"
#include "publisher_pin.h"
#include "ros_node.h"
#include "tissueguard/hw/ros1/dvrk_arm.h"

namespace tissueguard::hw::ros1 {

struct CrtkArmOptions {
  std::string prefix;                    ///< namespace in front of every topic ("" or "/dvrk")
  std::string arm{"PSM1"};               ///< arm namespace
  std::string console_namespace{"console"};
  std::string teleop_pair{"MTMR_PSM1"};  ///< empty: no teleop hand-over (observe-only arms)
  /// How the pair is selected: by name on teleop/select (String, dVRK 2.4+) and/or by
  /// MTM -> PSM on teleop/select_teleop_psm (KeyValue, dVRK 2.0-2.3). Both on: each console
  /// reads the topic it has.
  bool select_by_name{true};
  bool select_key_value{true};
  bool legacy_transform{false};          ///< TransformStamped _cp topics (dVRK 2.0/2.1)
  /// Every autonomous goal on move_cp. Off: goals within limits.max_step_translation_m and
  /// max_step_rotation_rad of measured_cp go on servo_cp, larger ones on move_cp.
  bool use_move_cp{false};
  bool observe_only{false};              ///< the surgeon's arm: never commanded
  /// Bimanual: take the arm back by unselecting its pair only, so that the console keeps
  /// teleoperating the other arm (teleop/enable false would stop both).
  bool release_by_unselect{false};
  std::string base_frame;                ///< frame_id of commands
  double arm_timeout_s{0.5};             ///< measured_cp older than this: disconnected [s]
  double rest_band_m{1e-4};              ///< measured_cp within this since it stopped: at rest [m]
  double rest_band_rad{1e-3};            ///< ... and within this rotation [rad]
  double connect_timeout_s{5.0};         ///< activate(): first messages [s]
  double handover_timeout_s{3.0};        ///< each hand-over wait [s]
  ArmLimits limits;
  /// The node whose messages on the arm's topics are believed (shared by every arm and the
  /// console teleop: the dVRK publishes them all from one node); nullptr: any node.
  std::shared_ptr<PublisherPin> pin;
};

/// Returns the reason autonomous motion must not be sent now (e.g. a stale camera), or
/// nothing when it may.
using MotionInterlock = std::function<std::optional<std::string>(double now_s)>;

class CrtkArm final : public DvrkArm {
 public:
  CrtkArm(std::shared_ptr<RosNode> node, CrtkArmOptions options, MotionInterlock interlock,
          std::shared_ptr<BagRecorder> bag);
  ~CrtkArm() override;

  // Lifecycle
  void configure() override;
  void activate() override;
  void read() override;
  void deactivate() override;

  // Arm
  std::string name() const override { return options_.arm; }
  ArmState state() const override;
  ArmLimits limits() const override { return options_.limits; }
  void command(const ArmCommand& cmd) override;
  CommandResult write_command() override;
  bool set_teleop(bool enabled) override;

  // DvrkArm
  Handover handover() const override;
  std::string hold_reason() const override;
  void clear_hold() override;
  long zero_stamps_ignored() const override;
  long foreign_messages_refused() const override;
  long commands_sent() const override;
  long moves_sent() const override;
  Pose setpoint() const override;
  std::optional<double> jaw_rad() const override;
  void command_jaw(double angle_rad) override;
  void request_state(const std::string& crtk_command) override;

 private:
  struct Shared;  // what the callbacks write, under mutex_
  std::string topic(const std::string& leaf) const;
  /// True when a message on `topic_name` from `publisher` is believed (options_.pin).
  bool believed(const std::string& publisher, const std::string& topic_name) const;
  /// Subscribes `on(message)` for messages the pin believes.
  template <class M, class F>
  ros::Subscriber subscribe_pinned(const std::string& topic_name, F on,
                                   const ros::TransportHints& hints = ros::TransportHints());
  void on_measured(const ros::Time& stamp, const Pose& pose);
  void on_setpoint(const ros::Time& stamp, const Pose& pose);
  void on_operating_state(const crtk_msgs::OperatingState::ConstPtr& m);
  void on_error(const std_msgs::String::ConstPtr& m);
  void on_jaw(const sensor_msgs::JointState::ConstPtr& m);
  void on_following(const std_msgs::Bool::ConstPtr& m);
  void on_teleop_enabled(const std_msgs::Bool::ConstPtr& m);
  void publish_pose(const ros::Publisher& pub, const std::string& topic_name, const Pose& goal);
  void publish_hold();
  void publish_teleop_enable(bool enable);
  void publish_select();
  void publish_unselect();
  /// Why an autonomous command must not be sent now, or nothing.
  /// `as_move` says on which topic an accepted goal goes.
  std::optional<std::string> refusal(const ArmCommand& cmd, double now_s,
                                     bool* as_move = nullptr) const;
  bool poll_handover(bool to_teleop, double now_s);
  ArmState snapshot(double now_s) const;  ///< under mutex_
  HandoverSignals signals() const;        ///< under mutex_

  std::shared_ptr<RosNode> node_;
  CrtkArmOptions options_;
  MotionInterlock interlock_;
  std::shared_ptr<BagRecorder> bag_;
  bool configured_{false};
  bool active_{false};

  ros::Subscriber sub_measured_, sub_setpoint_, sub_state_, sub_error_, sub_jaw_;
  ros::Subscriber sub_following_, sub_enabled_;
  ros::Publisher pub_servo_, pub_move_, pub_hold_, pub_state_command_, pub_jaw_;
  ros::Publisher pub_teleop_enable_, pub_teleop_select_, pub_teleop_select_kv_,
      pub_teleop_unselect_;

  mutable std::mutex mutex_;
  std::unique_ptr<Shared> shared_;

  // control-thread state
  ArmState state_;
  ArmCommand pending_;
  std::optional<double> pending_jaw_rad_;
  HandoverMachine handover_;
  std::string refusal_;       ///< the last refusal, for state().error (display only)
  bool refusal_held_{false};  ///< hold already sent for the current run of refusals
  long commands_sent_{0};
  long moves_sent_{0};
};

}  // namespace tissueguard::hw::ros1

#include "crtk_arm.h"

#include <crtk_msgs/StringStamped.h>
#include <diagnostic_msgs/KeyValue.h>
#include <std_msgs/Empty.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <sstream>
#include <thread>

#include "tissueguard/core/command_gate.h"
#include "tissueguard/core/error.h"
#include "tissueguard/core/rest_tracker.h"

namespace tissueguard::hw::ros1 {

namespace {

Pose pose_from(const geometry_msgs::Pose& p) {
  Pose out;
  out.position_m = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  out.orientation =
      Eigen::Quaterniond(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
  return out;
}

Pose pose_from(const geometry_msgs::Transform& t) {
  Pose out;
  out.position_m = Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z);
  out.orientation = Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
  return out;
}

// CRTK states are upper case (DISABLED, ENABLED, PAUSED, FAULT); early 2.x releases and
// other CRTK devices have been seen to send them in other cases, so compare case-blind.
OperatingState parse_state(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  if (s == "ENABLED") return OperatingState::kEnabled;
  if (s == "PAUSED") return OperatingState::kPaused;
  if (s == "FAULT") return OperatingState::kFault;
  return OperatingState::kDisabled;
}

std::string fmt(double v, int precision = 3) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(precision);
  o << v;
  return o.str();
}

}  // namespace

struct CrtkArm::Shared {
  Pose measured;
  double measured_stamp_s{0.0};
  double measured_received_s{-1.0};  ///< session time the last valid measured_cp arrived
  RestTracker rest;  ///< when measured_cp came to rest (a running move_cp is motion)
  Pose setpoint;
  bool have_state{false};
  OperatingState operating{OperatingState::kDisabled};
  bool homed{false};
  bool busy{false};
  std::string device_error;
  std::optional<double> jaw_rad;
  std::optional<bool> following;  ///< nothing: the pair never published (it is not streaming)
  std::optional<bool> teleop_enabled;
  long zero_stamps{0};
};

CrtkArm::CrtkArm(std::shared_ptr<RosNode> node, CrtkArmOptions options, MotionInterlock interlock,
                 std::shared_ptr<BagRecorder> bag)
    : node_(std::move(node)),
      options_(std::move(options)),
      interlock_(std::move(interlock)),
      bag_(std::move(bag)),
      shared_(std::make_unique<Shared>()) {
  shared_->rest = RestTracker(options_.rest_band_m, options_.rest_band_rad);
  HandoverSettings h;
  h.release_by_unselect = options_.release_by_unselect;
  h.timeout_s = options_.handover_timeout_s;
  h.pair = options_.teleop_pair;
  h.enabled_topic = "/" + options_.console_namespace + "/teleop/enabled";
  h.enable_topic = options_.prefix + "/" + options_.console_namespace + "/teleop/enable";
  handover_ = HandoverMachine(h);
}

HandoverSignals CrtkArm::signals() const { return {shared_->teleop_enabled, shared_->following}; }

CrtkArm::~CrtkArm() {
  sub_measured_.shutdown();
  sub_setpoint_.shutdown();
  sub_state_.shutdown();
  sub_error_.shutdown();
  sub_jaw_.shutdown();
  sub_following_.shutdown();
  sub_enabled_.shutdown();
}

std::string CrtkArm::topic(const std::string& leaf) const {
  return options_.prefix + "/" + options_.arm + "/" + leaf;
}

bool CrtkArm::believed(const std::string& publisher, const std::string& topic_name) const {
  return !options_.pin || options_.pin->admit(publisher, topic_name);
}

// A state change is believed only from the arm's own node: any node on the master could
// publish operating_state ENABLED and so clear a real fault.
template <class M, class F>
ros::Subscriber CrtkArm::subscribe_pinned(const std::string& topic_name, F on,
                                          const ros::TransportHints& hints) {
  return subscribe_event<M>(
      node_->handle(), topic_name, 10,
      [this, topic_name, on](const ros::MessageEvent<M const>& e) {
        if (believed(e.getPublisherName(), topic_name)) on(e.getMessage());
      },
      hints);
}

void CrtkArm::configure() {
  if (configured_) return;
  ros::NodeHandle& nh = node_->handle();
  // TCP_NODELAY: servo-rate pose streams must not wait for Nagle.
  const auto hints = ros::TransportHints().tcpNoDelay();
  if (options_.legacy_transform) {
    sub_measured_ = subscribe_pinned<geometry_msgs::TransformStamped>(
        topic("measured_cp"),
        [this](const geometry_msgs::TransformStamped::ConstPtr& m) {
          on_measured(m->header.stamp, pose_from(m->transform));
        },
        hints);
    sub_setpoint_ = subscribe_pinned<geometry_msgs::TransformStamped>(
        topic("setpoint_cp"),
        [this](const geometry_msgs::TransformStamped::ConstPtr& m) {
          on_setpoint(m->header.stamp, pose_from(m->transform));
        },
        hints);
  } else {
    sub_measured_ = subscribe_pinned<geometry_msgs::PoseStamped>(
        topic("measured_cp"),
        [this](const geometry_msgs::PoseStamped::ConstPtr& m) {
          on_measured(m->header.stamp, pose_from(m->pose));
        },
        hints);
    sub_setpoint_ = subscribe_pinned<geometry_msgs::PoseStamped>(
        topic("setpoint_cp"),
        [this](const geometry_msgs::PoseStamped::ConstPtr& m) {
          on_setpoint(m->header.stamp, pose_from(m->pose));
        },
        hints);
  }
  sub_state_ = subscribe_pinned<crtk_msgs::OperatingState>(
      topic("operating_state"),
      [this](const crtk_msgs::OperatingState::ConstPtr& m) { on_operating_state(m); });
  sub_error_ = subscribe_pinned<std_msgs::String>(
      topic("error"), [this](const std_msgs::String::ConstPtr& m) { on_error(m); });
  sub_jaw_ = subscribe_pinned<sensor_msgs::JointState>(
      topic("jaw/measured_js"), [this](const sensor_msgs::JointState::ConstPtr& m) { on_jaw(m); });
  if (!options_.teleop_pair.empty()) {
    sub_following_ = subscribe_pinned<std_msgs::Bool>(
        options_.prefix + "/" + options_.teleop_pair + "/following",
        [this](const std_msgs::Bool::ConstPtr& m) { on_following(m); });
  }
  if (!options_.observe_only) {
    // move_cp always (large steps and command_topic move_cp); servo_cp unless every goal
    // goes on move_cp.
    if (options_.legacy_transform) {
      pub_move_ = nh.advertise<geometry_msgs::TransformStamped>(topic("move_cp"), 10);
      if (!options_.use_move_cp) {
        pub_servo_ = nh.advertise<geometry_msgs::TransformStamped>(topic("servo_cp"), 10);
      }
    } else {
      pub_move_ = nh.advertise<geometry_msgs::PoseStamped>(topic("move_cp"), 10);
      if (!options_.use_move_cp) {
        pub_servo_ = nh.advertise<geometry_msgs::PoseStamped>(topic("servo_cp"), 10);
      }
    }
    pub_hold_ = nh.advertise<std_msgs::Empty>(topic("hold"), 10);
    pub_state_command_ = nh.advertise<crtk_msgs::StringStamped>(topic("state_command"), 10);
    pub_jaw_ = nh.advertise<sensor_msgs::JointState>(
        topic(options_.use_move_cp ? "jaw/move_jp" : "jaw/servo_jp"), 10);
    if (!options_.teleop_pair.empty()) {
      const std::string ns = options_.prefix + "/" + options_.console_namespace + "/teleop/";
      sub_enabled_ = subscribe_pinned<std_msgs::Bool>(
          ns + "enabled", [this](const std_msgs::Bool::ConstPtr& m) { on_teleop_enabled(m); });
      // Latched: a console that connects late still gets the last enable/select.
      pub_teleop_enable_ = nh.advertise<std_msgs::Bool>(ns + "enable", 10, true);
      if (options_.select_key_value) {
        pub_teleop_select_kv_ =
            nh.advertise<diagnostic_msgs::KeyValue>(ns + "select_teleop_psm", 10, true);
      }
      if (options_.select_by_name) {
        pub_teleop_select_ = nh.advertise<std_msgs::String>(ns + "select", 10, true);
        pub_teleop_unselect_ = nh.advertise<std_msgs::String>(ns + "unselect", 10, true);
      }
    }
  }
  configured_ = true;
}

void CrtkArm::on_measured(const ros::Time& stamp, const Pose& pose) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stamp.isZero() || !pose.finite()) {
    ++shared_->zero_stamps;  // the dVRK marks invalid data with a zero stamp
    return;
  }
  shared_->measured = pose;
  shared_->measured_stamp_s = node_->to_session(stamp);
  shared_->measured_received_s = node_->now_s();
  if (shared_->busy)
    shared_->rest.moving();
  else
    shared_->rest.update(pose, shared_->measured_stamp_s);
  if (bag_) {
    geometry_msgs::PoseStamped m;
    m.header.stamp = stamp;
    m.pose.position.x = pose.position_m.x();
    m.pose.position.y = pose.position_m.y();
    m.pose.position.z = pose.position_m.z();
    m.pose.orientation.x = pose.orientation.x();
    m.pose.orientation.y = pose.orientation.y();
    m.pose.orientation.z = pose.orientation.z();
    m.pose.orientation.w = pose.orientation.w();
    bag_->write(topic("measured_cp"), stamp, m);
  }
}

void CrtkArm::on_setpoint(const ros::Time& stamp, const Pose& pose) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stamp.isZero() || !pose.finite()) {
    ++shared_->zero_stamps;
    return;
  }
  shared_->setpoint = pose;
}

void CrtkArm::on_operating_state(const crtk_msgs::OperatingState::ConstPtr& m) {
  std::lock_guard<std::mutex> lock(mutex_);
  shared_->have_state = true;
  shared_->operating = parse_state(m->state);
  shared_->homed = m->is_homed;
  shared_->busy = m->is_busy;
  if (m->is_busy) shared_->rest.moving();
  if (shared_->operating == OperatingState::kEnabled) shared_->device_error.clear();
  if (bag_) bag_->write(topic("operating_state"), m->header.stamp, *m);
}

void CrtkArm::on_error(const std_msgs::String::ConstPtr& m) {
  std::lock_guard<std::mutex> lock(mutex_);
  shared_->device_error = m->data;
  if (bag_) bag_->write(topic("error"), ros::Time::now(), *m);
}

void CrtkArm::on_jaw(const sensor_msgs::JointState::ConstPtr& m) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (m->header.stamp.isZero() || m->position.empty()) return;
  shared_->jaw_rad = m->position.front();
}

void CrtkArm::on_following(const std_msgs::Bool::ConstPtr& m) {
  std::lock_guard<std::mutex> lock(mutex_);
  shared_->following = m->data;
  if (bag_)
    bag_->write(options_.prefix + "/" + options_.teleop_pair + "/following", ros::Time::now(), *m);
}

void CrtkArm::on_teleop_enabled(const std_msgs::Bool::ConstPtr& m) {
  std::lock_guard<std::mutex> lock(mutex_);
  shared_->teleop_enabled = m->data;
}

void CrtkArm::activate() {
  if (!configured_) configure();
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(options_.connect_timeout_s);
  auto wait_for = [&](const std::function<bool()>& ready, const std::string& what) {
    while (!ready()) {
      if (std::chrono::steady_clock::now() > deadline) {
        throw HardwareError(options_.arm + ": no " + what + " within " +
                            fmt(options_.connect_timeout_s, 1) +
                            " s (ros.connect_timeout_s); is the dVRK system running with "
                            "this arm name and dvrk_version?");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  };
  wait_for(
      [&] {
        std::lock_guard<std::mutex> lock(mutex_);
        return shared_->measured_received_s >= 0.0;
      },
      "valid " + topic("measured_cp"));
  wait_for(
      [&] {
        std::lock_guard<std::mutex> lock(mutex_);
        return shared_->have_state;
      },
      topic("operating_state"));
  if (!options_.observe_only) {
    // Every one-off command must reach the controller: wait until it has subscribed.
    wait_for(
        [&] {
          return pub_move_.getNumSubscribers() > 0 && pub_hold_.getNumSubscribers() > 0 &&
                 (options_.use_move_cp || pub_servo_.getNumSubscribers() > 0);
        },
        "subscriber on " + topic(options_.use_move_cp ? "move_cp" : "servo_cp, move_cp") +
            ", hold");
    if (!options_.teleop_pair.empty()) {
      wait_for([&] { return pub_teleop_enable_.getNumSubscribers() > 0; },
               "console subscribed to /" + options_.console_namespace + "/teleop/enable");
    }
  }
  read();
  active_ = true;
  if (options_.observe_only || options_.teleop_pair.empty()) return;
  // Autonomy starts with the console's teleop off and the pair not following.
  {
    std::lock_guard<std::mutex> lock(mutex_);
    handover_.assume_teleop();  // unknown: treat as the surgeon's until released
  }
  while (!set_teleop(false)) {
    if (handover() == Handover::kHold) {
      throw HardwareError(options_.arm + ": " + hold_reason());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    read();
  }
}

void CrtkArm::deactivate() {
  if (!active_) return;
  active_ = false;
  std::lock_guard<std::mutex> lock(mutex_);
  pending_ = ArmCommand{};
  pending_jaw_rad_.reset();
  if (!options_.observe_only && handover_.phase() == Handover::kAutonomous &&
      !shared_->following.value_or(false)) {
    publish_hold();
  }
}

ArmState CrtkArm::snapshot(double now) const {
  ArmState st;
  st.measured = shared_->measured;
  st.stamp_s = shared_->measured_stamp_s;
  st.operating = shared_->operating;
  st.homed = shared_->homed;
  st.busy = shared_->busy;
  st.at_rest_since_s = shared_->busy ? 0.0 : shared_->rest.since_s();
  st.connected = shared_->measured_received_s >= 0.0 &&
                 now - shared_->measured_received_s <= options_.arm_timeout_s;
  st.teleop_following = shared_->following.value_or(false);
  if (handover_.phase() == Handover::kHold) {
    st.error = "HOLD: " + handover_.hold_reason();
  } else if (!shared_->device_error.empty() && shared_->operating == OperatingState::kFault) {
    st.error = shared_->device_error;
  } else {
    st.error = refusal_;
  }
  return st;
}

void CrtkArm::read() {
  std::lock_guard<std::mutex> lock(mutex_);
  state_ = snapshot(node_->now_s());
}

ArmState CrtkArm::state() const {
  std::lock_guard<std::mutex> lock(mutex_);
  // The surgeon's arm is only looked at, never part of a control tick: always current.
  if (options_.observe_only) return snapshot(node_->now_s());
  return state_;
}

void CrtkArm::command(const ArmCommand& cmd) {
  if (options_.observe_only) {
    throw HardwareError(options_.arm + " is the surgeon's arm (ros.second_arm): observed only");
  }
  if ((cmd.kind == CommandKind::kServo || cmd.kind == CommandKind::kMove) && !cmd.goal.finite()) {
    throw HardwareError(options_.arm + ": non-finite goal pose refused");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  pending_ = cmd;
}

void CrtkArm::command_jaw(double angle_rad) {
  if (options_.observe_only) {
    throw HardwareError(options_.arm + " is the surgeon's arm (ros.second_arm): observed only");
  }
  if (!std::isfinite(angle_rad)) throw HardwareError(options_.arm + ": non-finite jaw angle");
  std::lock_guard<std::mutex> lock(mutex_);
  pending_jaw_rad_ = angle_rad;
}

std::optional<std::string> CrtkArm::refusal(const ArmCommand& cmd, double now_s,
                                            bool* as_move) const {
  GateInputs in;
  if (handover_.phase() != Handover::kAutonomous) {
    in.not_ours = std::string("hand-over phase is ") + to_string(handover_.phase());
  } else if (shared_->following.value_or(false)) {
    in.not_ours = "teleop " + options_.teleop_pair + " is following";
  }
  in.have_state = shared_->have_state;
  in.operating = shared_->operating;
  in.homed = shared_->homed;
  in.measured_age_s =
      shared_->measured_received_s < 0.0 ? -1.0 : now_s - shared_->measured_received_s;
  in.measured = shared_->measured;
  GateSettings gs;
  gs.limits = options_.limits;
  gs.max_measured_age_s = options_.arm_timeout_s;
  // servo_cp must be tracked within one servo period: a jump near the arm's tracking limit
  // faults it, so anything beyond max_step_m is left to the dVRK's planner (move_cp).
  gs.always_move = options_.use_move_cp;
  const GateVerdict v = gate_command(cmd, in, gs);
  if (v.refusal) return v.refusal;
  if (as_move) *as_move = v.as_move;
  if (interlock_) {
    if (auto why = interlock_(now_s)) return why;
  }
  return std::nullopt;
}

void CrtkArm::publish_pose(const ros::Publisher& pub, const std::string& topic_name,
                           const Pose& goal) {
  const Eigen::Quaterniond q = goal.orientation.normalized();
  const ros::Time now = ros::Time::now();
  if (options_.legacy_transform) {
    geometry_msgs::TransformStamped m;
    m.header.stamp = now;
    m.header.frame_id = options_.base_frame;
    m.transform.translation.x = goal.position_m.x();
    m.transform.translation.y = goal.position_m.y();
    m.transform.translation.z = goal.position_m.z();
    m.transform.rotation.x = q.x();
    m.transform.rotation.y = q.y();
    m.transform.rotation.z = q.z();
    m.transform.rotation.w = q.w();
    pub.publish(m);
    if (bag_) bag_->write(topic_name, now, m);
  } else {
    geometry_msgs::PoseStamped m;
    m.header.stamp = now;
    m.header.frame_id = options_.base_frame;
    m.pose.position.x = goal.position_m.x();
    m.pose.position.y = goal.position_m.y();
    m.pose.position.z = goal.position_m.z();
    m.pose.orientation.x = q.x();
    m.pose.orientation.y = q.y();
    m.pose.orientation.z = q.z();
    m.pose.orientation.w = q.w();
    pub.publish(m);
    if (bag_) bag_->write(topic_name, now, m);
  }
}

void CrtkArm::publish_hold() {
  std_msgs::Empty m;
  pub_hold_.publish(m);
  if (bag_) bag_->write(topic("hold"), ros::Time::now(), m);
}

void CrtkArm::publish_teleop_enable(bool enable) {
  std_msgs::Bool m;
  m.data = enable;
  pub_teleop_enable_.publish(m);
  if (bag_)
    bag_->write(options_.prefix + "/" + options_.console_namespace + "/teleop/enable",
                ros::Time::now(), m);
}

void CrtkArm::publish_select() {
  const std::string ns = options_.prefix + "/" + options_.console_namespace + "/teleop/";
  if (options_.select_key_value) {
    // dVRK 2.0-2.3: key = MTM, value = PSM (the pair name is MTM_PSM).
    const auto cut = options_.teleop_pair.find('_');
    diagnostic_msgs::KeyValue m;
    m.key = options_.teleop_pair.substr(0, cut);
    m.value = cut == std::string::npos ? options_.arm : options_.teleop_pair.substr(cut + 1);
    pub_teleop_select_kv_.publish(m);
    if (bag_) bag_->write(ns + "select_teleop_psm", ros::Time::now(), m);
  }
  if (options_.select_by_name) {
    std_msgs::String m;
    m.data = options_.teleop_pair;
    pub_teleop_select_.publish(m);
    if (bag_) bag_->write(ns + "select", ros::Time::now(), m);
  }
}

void CrtkArm::publish_unselect() {
  const std::string ns = options_.prefix + "/" + options_.console_namespace + "/teleop/";
  if (options_.select_key_value) {
    // dVRK 2.0-2.3: an empty PSM frees the MTM.
    diagnostic_msgs::KeyValue m;
    m.key = options_.teleop_pair.substr(0, options_.teleop_pair.find('_'));
    pub_teleop_select_kv_.publish(m);
    if (bag_) bag_->write(ns + "select_teleop_psm", ros::Time::now(), m);
  }
  if (options_.select_by_name) {
    std_msgs::String m;
    m.data = options_.teleop_pair;
    pub_teleop_unselect_.publish(m);
    if (bag_) bag_->write(ns + "unselect", ros::Time::now(), m);
  }
}

CommandResult CrtkArm::write_command() {
  if (options_.observe_only) return CommandResult::sent();  // never commanded: nothing queued
  std::lock_guard<std::mutex> lock(mutex_);
  if (!active_) {
    const bool motion = pending_.kind == CommandKind::kServo || pending_.kind == CommandKind::kMove;
    return motion ? CommandResult::refused("the arm is not active") : CommandResult::sent();
  }
  CommandResult result;
  const ArmCommand cmd = pending_;
  pending_ = ArmCommand{};
  const std::optional<double> jaw = pending_jaw_rad_;
  pending_jaw_rad_.reset();
  const double now = node_->now_s();
  const bool ours =
      handover_.phase() == Handover::kAutonomous && !shared_->following.value_or(false);

  if (cmd.kind == CommandKind::kHold) {
    // Never send hold into the surgeon's teleoperation: it would fight the MTM.
    if (ours) publish_hold();
    // A refused motion is settled once the loop holds: the next refusal reports afresh.
    refusal_.clear();
    refusal_held_ = false;
  } else if (cmd.kind == CommandKind::kServo || cmd.kind == CommandKind::kMove) {
    bool as_move = false;
    if (auto why = refusal(cmd, now, &as_move)) {
      result = CommandResult::refused(*why);
      // Shown with the arm's state until the next hold or sent goal; never parsed.
      refusal_ = std::string(to_string(cmd.kind)) + " not sent: " + *why;
      // The arm stops where it is rather than coasting; once per refused stretch, since
      // every hold resets the setpoint to the measured pose.
      if (ours && !refusal_held_) {
        publish_hold();
        refusal_held_ = true;
      }
    } else {
      refusal_held_ = false;
      if (as_move) {
        publish_pose(pub_move_, topic("move_cp"), cmd.goal);
        ++moves_sent_;
      } else {
        publish_pose(pub_servo_, topic("servo_cp"), cmd.goal);
      }
      ++commands_sent_;
      refusal_.clear();
    }
  }
  if (jaw) {
    ArmCommand probe;
    probe.kind = CommandKind::kHold;  // only the state checks apply to the jaw
    if (auto why = refusal(probe, now)) {
      refusal_ = "jaw not sent: " + *why;
      if (result.was_sent()) result = CommandResult::refused("jaw: " + *why);
    } else {
      sensor_msgs::JointState m;
      m.header.stamp = ros::Time::now();
      m.position.push_back(*jaw);
      pub_jaw_.publish(m);
      if (bag_)
        bag_->write(topic(options_.use_move_cp ? "jaw/move_jp" : "jaw/servo_jp"), m.header.stamp,
                    m);
    }
  }
  return result;
}

void CrtkArm::request_state(const std::string& crtk_command) {
  static const char* const allowed[] = {"enable", "disable", "home", "unhome", "pause", "resume"};
  if (std::find(std::begin(allowed), std::end(allowed), crtk_command) == std::end(allowed)) {
    throw HardwareError(options_.arm + ": unknown CRTK state command '" + crtk_command +
                        "' (enable, disable, home, unhome, pause, resume)");
  }
  if (options_.observe_only) {
    throw HardwareError(options_.arm + " is the surgeon's arm (ros.second_arm): observed only");
  }
  crtk_msgs::StringStamped m;
  m.header.stamp = ros::Time::now();
  m.string = crtk_command;
  pub_state_command_.publish(m);
  if (bag_) bag_->write(topic("state_command"), m.header.stamp, m);
}

bool CrtkArm::set_teleop(bool enabled) {
  if (options_.observe_only) {
    if (!enabled) {
      throw HardwareError(options_.arm +
                          " is the surgeon's arm (ros.second_arm): it cannot be taken back");
    }
    return true;  // always the surgeon's
  }
  if (options_.teleop_pair.empty()) {
    throw HardwareError(options_.arm + ": ros.teleop_pair is empty: no console hand-over");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  return poll_handover(enabled, node_->now_s());
}

bool CrtkArm::poll_handover(bool to_teleop, double now_s) {
  HandoverActions act;
  const bool done = handover_.poll(to_teleop, signals(), now_s, act);
  if (act.hold || act.select || act.enable_teleop || act.disable_teleop || act.unselect) {
    // A new hand-over: nothing queued before it may go out after it.
    pending_ = ArmCommand{};
    pending_jaw_rad_.reset();
  }
  if (act.hold) publish_hold();
  if (act.select) publish_select();
  if (act.enable_teleop) publish_teleop_enable(true);
  if (act.unselect) publish_unselect();
  if (act.disable_teleop) publish_teleop_enable(false);
  return done;
}

Handover CrtkArm::handover() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return handover_.phase();
}

std::string CrtkArm::hold_reason() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return handover_.hold_reason();
}

void CrtkArm::clear_hold() {
  std::lock_guard<std::mutex> lock(mutex_);
  handover_.clear_hold(signals());
}

long CrtkArm::zero_stamps_ignored() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return shared_->zero_stamps;
}

long CrtkArm::foreign_messages_refused() const {
  return options_.pin ? options_.pin->refused() : 0;
}

long CrtkArm::commands_sent() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return commands_sent_;
}

long CrtkArm::moves_sent() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return moves_sent_;
}

Pose CrtkArm::setpoint() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return shared_->setpoint;
}

std::optional<double> CrtkArm::jaw_rad() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return shared_->jaw_rad;
}

}  // namespace tissueguard::hw::ros1

// A fake dVRK for the ROS1 backend's tests: one process that behaves on the ROS graph like
// the dVRK system (arms + console) and a RealSense camera, with the same topic names and
// types. Arms integrate servo_cp / move_cp into setpoint_cp and measured_cp, publish a
// latched crtk_msgs/OperatingState, follow state_command, and go to FAULT on an impossible
// command. The console implements teleop/enable, select, select_teleop_psm, unselect and,
// per teleop pair, a latched `following` flag; while a pair follows, the console streams
// its own servo_cp to the PSM, like the MTM does.
//
// Test hooks (std_msgs/Bool on /fake_dvrk/...): camera_pause, camera_zero_stamp,
// arm_zero_stamp (measured_cp with zero stamps and a bogus pose), stuck_following (the
// console ignores teleop/enable false), teleop_ack (false: never publish teleop/enabled).
//
// Like a real PSM, an arm starts DISABLED and not homed (--start-enabled: ENABLED and
// homed), ignores motion until it is both, and faults on a servo_cp goal farther than the
// tracking limit from its measured pose (--tracking-limit M, default 5 mm). The console
// reads both selection topics, or only the one of a release: --teleop-select select (2.4:
// std_msgs/String on teleop/select, unselect) or select_teleop_psm (2.0-2.3: KeyValue).
//
// usage: fake_dvrk [--arms PSM1,PSM2] [--pairs MTMR_PSM1,MTML_PSM2] [--console console]
//                  [--legacy] [--start-enabled] [--rate HZ] [--follow-delay S]
//                  [--tracking-limit M] [--teleop-select both|select|select_teleop_psm]
//                  [--camera-topic T] [--camera-rate HZ] [--camera-size WxH] [--preselect PAIR]
//                  [--ns /dvrk]
#include <crtk_msgs/OperatingState.h>
#include <crtk_msgs/StringStamped.h>
#include <diagnostic_msgs/KeyValue.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Empty.h>
#include <std_msgs/String.h>

#include <Eigen/Geometry>
#include <cctype>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

struct Options {
  std::string ns;  ///< prefix of the dVRK's topics, e.g. "/dvrk" (empty: none)
  std::vector<std::string> arms{"PSM1"};
  std::vector<std::string> pairs{"MTMR_PSM1"};
  std::string console{"console"};
  bool legacy{false};
  bool start_enabled{false};
  double rate_hz{200.0};
  double follow_delay_s{0.2};
  double tracking_limit_m{0.005};     ///< servo_cp jump from measured_cp that faults the arm [m]
  std::string teleop_select{"both"};  ///< both | select | select_teleop_psm
  std::string camera_topic{"/camera/depth/color/points"};
  double camera_rate_hz{15.0};
  std::uint32_t camera_width{64};
  std::uint32_t camera_height{48};
  std::vector<std::string> preselect;
};

std::mutex g_mutex;  // one lock for the whole fake: callbacks and the tick share state

class FakeArm {
 public:
  FakeArm(ros::NodeHandle& nh, const std::string& name, const Options& o) : name_(name), o_(o) {
    const std::string ns = o.ns + "/" + name + "/";
    // Start at a pose typical for a PSM in its base frame: 12 cm down the -z axis.
    measured_.translation() = Eigen::Vector3d(0.0, 0.0, -0.12);
    setpoint_ = goal_ = measured_;
    if (o.start_enabled) {
      state_ = "ENABLED";
      homed_ = true;
    }
    if (o.legacy) {
      pub_measured_ = nh.advertise<geometry_msgs::TransformStamped>(ns + "measured_cp", 10);
      pub_setpoint_ = nh.advertise<geometry_msgs::TransformStamped>(ns + "setpoint_cp", 10);
      sub_servo_ = nh.subscribe<geometry_msgs::TransformStamped>(
          ns + "servo_cp", 10, [this](const geometry_msgs::TransformStamped::ConstPtr& m) {
            Eigen::Isometry3d g = Eigen::Isometry3d::Identity();
            g.translation() = Eigen::Vector3d(m->transform.translation.x,
                                              m->transform.translation.y,
                                              m->transform.translation.z);
            const auto& r = m->transform.rotation;
            on_goal(g, Eigen::Quaterniond(r.w, r.x, r.y, r.z), false);
          });
      sub_move_ = nh.subscribe<geometry_msgs::TransformStamped>(
          ns + "move_cp", 10, [this](const geometry_msgs::TransformStamped::ConstPtr& m) {
            Eigen::Isometry3d g = Eigen::Isometry3d::Identity();
            g.translation() = Eigen::Vector3d(m->transform.translation.x,
                                              m->transform.translation.y,
                                              m->transform.translation.z);
            const auto& r = m->transform.rotation;
            on_goal(g, Eigen::Quaterniond(r.w, r.x, r.y, r.z), true);
          });
    } else {
      pub_measured_ = nh.advertise<geometry_msgs::PoseStamped>(ns + "measured_cp", 10);
      pub_setpoint_ = nh.advertise<geometry_msgs::PoseStamped>(ns + "setpoint_cp", 10);
      sub_servo_ = nh.subscribe<geometry_msgs::PoseStamped>(
          ns + "servo_cp", 10, [this](const geometry_msgs::PoseStamped::ConstPtr& m) {
            Eigen::Isometry3d g = Eigen::Isometry3d::Identity();
            g.translation() =
                Eigen::Vector3d(m->pose.position.x, m->pose.position.y, m->pose.position.z);
            const auto& r = m->pose.orientation;
            on_goal(g, Eigen::Quaterniond(r.w, r.x, r.y, r.z), false);
          });
      sub_move_ = nh.subscribe<geometry_msgs::PoseStamped>(
          ns + "move_cp", 10, [this](const geometry_msgs::PoseStamped::ConstPtr& m) {
            Eigen::Isometry3d g = Eigen::Isometry3d::Identity();
            g.translation() =
                Eigen::Vector3d(m->pose.position.x, m->pose.position.y, m->pose.position.z);
            const auto& r = m->pose.orientation;
            on_goal(g, Eigen::Quaterniond(r.w, r.x, r.y, r.z), true);
          });
    }
    // Latched, as the dVRK's event publishers are: late subscribers get the current state.
    pub_state_ = nh.advertise<crtk_msgs::OperatingState>(ns + "operating_state", 10, true);
    pub_error_ = nh.advertise<std_msgs::String>(ns + "error", 10);
    pub_jaw_ = nh.advertise<sensor_msgs::JointState>(ns + "jaw/measured_js", 10);
    sub_state_command_ = nh.subscribe<crtk_msgs::StringStamped>(
        ns + "state_command", 10,
        [this](const crtk_msgs::StringStamped::ConstPtr& m) { on_state_command(m->string); });
    sub_hold_ = nh.subscribe<std_msgs::Empty>(ns + "hold", 10, [this](const std_msgs::Empty::ConstPtr&) {
      std::lock_guard<std::mutex> lock(g_mutex);
      setpoint_ = goal_ = measured_;
      // A hold ends a move_cp trajectory, and with it is_busy (as the dVRK's arm does).
      if (moving_) {
        moving_ = false;
        busy_ = false;
        publish_state();
      }
      ++holds_;
    });
    sub_jaw_ = nh.subscribe<sensor_msgs::JointState>(
        ns + "jaw/servo_jp", 10, [this](const sensor_msgs::JointState::ConstPtr& m) {
          std::lock_guard<std::mutex> lock(g_mutex);
          if (!m->position.empty() && ready()) jaw_goal_ = m->position.front();
        });
    publish_state();
  }

  const std::string& name() const { return name_; }
  Eigen::Isometry3d measured() const { return measured_; }
  bool zero_stamp{false};

  void tick(double dt, const ros::Time& now) {
    if (moving_) {
      // move_cp: straight line at 5 cm/s, orientation slerped along.
      const Eigen::Vector3d d = move_goal_.translation() - setpoint_.translation();
      const double step = 0.05 * dt;
      if (d.norm() <= step) {
        setpoint_ = goal_ = move_goal_;
        moving_ = false;
        busy_ = false;
        publish_state();
      } else {
        const double f = step / d.norm();
        const Eigen::Quaterniond q0(setpoint_.rotation()), q1(move_goal_.rotation());
        setpoint_.translation() += d * f;
        setpoint_.linear() = q0.slerp(f, q1).toRotationMatrix();
      }
    } else if (ready()) {
      setpoint_ = goal_;
    }
    if (homing_left_s_ > 0.0) {
      homing_left_s_ -= dt;
      if (homing_left_s_ <= 0.0) {
        homed_ = true;
        busy_ = false;
        publish_state();
      }
    }
    // First-order lag of the joint controllers, time constant 20 ms.
    const double a = std::min(1.0, dt / 0.02);
    const Eigen::Quaterniond qm(measured_.rotation()), qs(setpoint_.rotation());
    measured_.translation() += a * (setpoint_.translation() - measured_.translation());
    measured_.linear() = qm.slerp(a, qs).normalized().toRotationMatrix();
    jaw_ += a * (jaw_goal_ - jaw_);

    const ros::Time stamp = zero_stamp ? ros::Time(0) : now;
    // With zero stamps the pose is garbage on purpose: a client that uses it is wrong.
    const Eigen::Isometry3d shown_measured =
        zero_stamp ? Eigen::Isometry3d(Eigen::Translation3d(9.0, 9.0, 9.0)) : measured_;
    publish_pose(pub_measured_, shown_measured, stamp);
    publish_pose(pub_setpoint_, zero_stamp ? shown_measured : setpoint_, stamp);
    sensor_msgs::JointState js;
    js.header.stamp = now;
    js.name.push_back("jaw");
    js.position.push_back(jaw_);
    pub_jaw_.publish(js);
  }

 private:
  bool ready() const { return state_ == "ENABLED" && homed_; }

  void publish_pose(ros::Publisher& pub, const Eigen::Isometry3d& t, const ros::Time& stamp) {
    const Eigen::Quaterniond q(t.rotation());
    if (o_.legacy) {
      geometry_msgs::TransformStamped m;
      m.header.stamp = stamp;
      m.header.frame_id = name_ + "_base";
      m.child_frame_id = name_;
      m.transform.translation.x = t.translation().x();
      m.transform.translation.y = t.translation().y();
      m.transform.translation.z = t.translation().z();
      m.transform.rotation.x = q.x();
      m.transform.rotation.y = q.y();
      m.transform.rotation.z = q.z();
      m.transform.rotation.w = q.w();
      pub.publish(m);
    } else {
      geometry_msgs::PoseStamped m;
      m.header.stamp = stamp;
      m.header.frame_id = name_ + "_base";
      m.pose.position.x = t.translation().x();
      m.pose.position.y = t.translation().y();
      m.pose.position.z = t.translation().z();
      m.pose.orientation.x = q.x();
      m.pose.orientation.y = q.y();
      m.pose.orientation.z = q.z();
      m.pose.orientation.w = q.w();
      pub.publish(m);
    }
  }

  void publish_state() {
    crtk_msgs::OperatingState m;
    m.header.stamp = ros::Time::now();
    m.state = state_;
    if (o_.legacy) {
      // Early 2.x consoles were seen sending the CRTK states in lower case.
      for (auto& ch : m.state) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    }
    m.is_homed = homed_;
    m.is_busy = busy_;
    pub_state_.publish(m);
  }

  void fault(const std::string& why) {
    state_ = "FAULT";
    moving_ = false;
    busy_ = false;
    setpoint_ = goal_ = measured_;
    std_msgs::String e;
    e.data = name_ + ": " + why;
    pub_error_.publish(e);
    publish_state();
    std::cerr << "fake_dvrk: " << e.data << "\n";
  }

  void on_goal(const Eigen::Isometry3d& g, const Eigen::Quaterniond& q, bool move) {
    std::lock_guard<std::mutex> lock(g_mutex);
    if (!ready()) return;  // the dVRK ignores motion commands until enabled and homed
    const double qn = q.norm();
    if (!g.translation().allFinite() || !std::isfinite(qn) || std::abs(qn - 1.0) > 0.01) {
      fault("invalid goal (non-finite or non-unit quaternion)");
      return;
    }
    if (g.translation().norm() > 0.30) {
      fault("goal outside the reachable workspace (> 0.30 m from the RCM)");
      return;
    }
    Eigen::Isometry3d goal = g;
    goal.linear() = q.normalized().toRotationMatrix();
    if (move) {
      move_goal_ = goal;
      moving_ = true;
      busy_ = true;
      publish_state();
      return;
    }
    const double jump = (goal.translation() - setpoint_.translation()).norm();
    if (jump > 0.05) {
      fault("servo_cp goal " + std::to_string(jump * 1000.0) +
            " mm from the setpoint: not reachable in one servo period");
      return;
    }
    // The PSM's tracking check: a servo goal too far from where the arm is faults it.
    const double track = (goal.translation() - measured_.translation()).norm();
    if (track > o_.tracking_limit_m) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "tracking error (servo_cp jump %.2f mm > %.1f mm)",
                    track * 1000.0, o_.tracking_limit_m * 1000.0);
      fault(buf);
      return;
    }
    moving_ = false;
    goal_ = goal;
  }

  void on_state_command(const std::string& cmd) {
    std::lock_guard<std::mutex> lock(g_mutex);
    if (cmd == "enable") {
      state_ = "ENABLED";
    } else if (cmd == "disable") {
      state_ = "DISABLED";
    } else if (cmd == "home") {
      if (state_ == "ENABLED") {
        busy_ = true;
        homing_left_s_ = 0.3;
      }
    } else if (cmd == "unhome") {
      homed_ = false;
    } else if (cmd == "pause") {
      state_ = "PAUSED";
    } else if (cmd == "resume") {
      if (state_ == "PAUSED") state_ = "ENABLED";
    } else {
      std_msgs::String e;
      e.data = name_ + ": unknown state_command '" + cmd + "'";
      pub_error_.publish(e);
      return;
    }
    publish_state();
  }

  std::string name_;
  const Options& o_;
  ros::Publisher pub_measured_, pub_setpoint_, pub_state_, pub_error_, pub_jaw_;
  ros::Subscriber sub_servo_, sub_move_, sub_state_command_, sub_hold_, sub_jaw_;
  Eigen::Isometry3d measured_{Eigen::Isometry3d::Identity()};
  Eigen::Isometry3d setpoint_{Eigen::Isometry3d::Identity()};
  Eigen::Isometry3d goal_{Eigen::Isometry3d::Identity()};
  Eigen::Isometry3d move_goal_{Eigen::Isometry3d::Identity()};
  bool moving_{false};
  std::string state_{"DISABLED"};
  bool homed_{false};
  bool busy_{false};
  double homing_left_s_{0.0};
  double jaw_{0.0};
  double jaw_goal_{0.0};
  long holds_{0};
};

/// The console's teleop: per pair, `following` and, while following, the MTM's servo_cp.
class FakeConsole {
 public:
  FakeConsole(ros::NodeHandle& nh, const Options& o) : o_(o) {
    const std::string ns = o.ns + "/" + o.console + "/teleop/";
    pub_enabled_ = nh.advertise<std_msgs::Bool>(ns + "enabled", 10, true);
    pub_selected_ = nh.advertise<std_msgs::String>(ns + "selected", 10, true);
    for (const auto& p : o.pairs) {
      Pair pair;
      pair.name = p;
      pair.psm = p.substr(p.find('_') + 1);
      pair.mtm = p.substr(0, p.find('_'));
      pair.pub_following = nh.advertise<std_msgs::Bool>(o.ns + "/" + p + "/following", 10, true);
      pair.pub_servo = o.legacy
                           ? nh.advertise<geometry_msgs::TransformStamped>(o.ns + "/" + pair.psm + "/servo_cp", 10)
                           : nh.advertise<geometry_msgs::PoseStamped>(o.ns + "/" + pair.psm + "/servo_cp", 10);
      pairs_.push_back(std::move(pair));
    }
    for (const auto& p : o.preselect) selected_.insert(p);
    sub_enable_ = nh.subscribe<std_msgs::Bool>(ns + "enable", 10, [this](const std_msgs::Bool::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(g_mutex);
      enabled_ = m->data;
      enabled_at_ = ros::Time::now();
      if (teleop_ack) publish_enabled();
    });
    if (o.teleop_select != "select_teleop_psm") {
      sub_select_ = nh.subscribe<std_msgs::String>(ns + "select", 10,
                                                   [this](const std_msgs::String::ConstPtr& m) {
                                                     std::lock_guard<std::mutex> lock(g_mutex);
                                                     select(m->data);
                                                   });
      sub_unselect_ = nh.subscribe<std_msgs::String>(ns + "unselect", 10,
                                                     [this](const std_msgs::String::ConstPtr& m) {
                                                       std::lock_guard<std::mutex> lock(g_mutex);
                                                       selected_.erase(m->data);
                                                     });
    }
    if (o.teleop_select != "select") {
      sub_select_kv_ = nh.subscribe<diagnostic_msgs::KeyValue>(
          ns + "select_teleop_psm", 10, [this](const diagnostic_msgs::KeyValue::ConstPtr& m) {
            std::lock_guard<std::mutex> lock(g_mutex);
            // An MTM drives one PSM at a time: drop its other pairs first.
            for (auto it = selected_.begin(); it != selected_.end();) {
              if (it->rfind(m->key + "_", 0) == 0) {
                it = selected_.erase(it);
              } else {
                ++it;
              }
            }
            if (!m->value.empty()) select(m->key + "_" + m->value);
          });
    }
    publish_enabled();
    for (auto& p : pairs_) publish_following(p);
  }

  bool stuck_following{false};
  bool teleop_ack{true};

  void tick(const ros::Time& now, const std::map<std::string, FakeArm*>& arms) {
    for (auto& p : pairs_) {
      const bool want = (enabled_ || (stuck_following && p.following)) &&
                        selected_.count(p.name) > 0 && (now - enabled_at_).toSec() >= o_.follow_delay_s;
      const bool keep = stuck_following && p.following;
      const bool follow = want || keep;
      if (follow != p.following) {
        p.following = follow;
        if (follow) {
          auto it = arms.find(p.psm);
          if (it != arms.end()) p.origin = it->second->measured();
          p.started = now;
        }
        publish_following(p);
      }
      if (p.following) {
        // The surgeon's hand: a 2 mm circle around where following started, 0.5 Hz.
        const double t = (now - p.started).toSec();
        Eigen::Isometry3d g = p.origin;
        g.translation() += Eigen::Vector3d(0.002 * std::sin(M_PI * t), 0.002 * (1 - std::cos(M_PI * t)), 0.0);
        publish_servo(p, g, now);
      }
    }
  }

 private:
  struct Pair {
    std::string name, psm, mtm;
    bool following{false};
    Eigen::Isometry3d origin{Eigen::Isometry3d::Identity()};
    ros::Time started;
    ros::Publisher pub_following, pub_servo;
  };

  void select(const std::string& name) {
    for (const auto& p : pairs_) {
      if (p.name == name) {
        selected_.insert(name);
        std_msgs::String m;
        m.data = name;
        pub_selected_.publish(m);
        return;
      }
    }
    std::cerr << "fake_dvrk: unknown teleop pair '" << name << "'\n";
  }

  void publish_enabled() {
    std_msgs::Bool m;
    m.data = enabled_;
    pub_enabled_.publish(m);
  }

  void publish_following(Pair& p) {
    std_msgs::Bool m;
    m.data = p.following;
    p.pub_following.publish(m);
  }

  void publish_servo(Pair& p, const Eigen::Isometry3d& g, const ros::Time& now) {
    const Eigen::Quaterniond q(g.rotation());
    if (o_.legacy) {
      geometry_msgs::TransformStamped m;
      m.header.stamp = now;
      m.transform.translation.x = g.translation().x();
      m.transform.translation.y = g.translation().y();
      m.transform.translation.z = g.translation().z();
      m.transform.rotation.x = q.x();
      m.transform.rotation.y = q.y();
      m.transform.rotation.z = q.z();
      m.transform.rotation.w = q.w();
      p.pub_servo.publish(m);
    } else {
      geometry_msgs::PoseStamped m;
      m.header.stamp = now;
      m.pose.position.x = g.translation().x();
      m.pose.position.y = g.translation().y();
      m.pose.position.z = g.translation().z();
      m.pose.orientation.x = q.x();
      m.pose.orientation.y = q.y();
      m.pose.orientation.z = q.z();
      m.pose.orientation.w = q.w();
      p.pub_servo.publish(m);
    }
  }

  const Options& o_;
  ros::Publisher pub_enabled_, pub_selected_;
  ros::Subscriber sub_enable_, sub_select_, sub_unselect_, sub_select_kv_;
  std::vector<Pair> pairs_;
  std::set<std::string> selected_;
  bool enabled_{false};
  ros::Time enabled_at_;
};

/// A RealSense-like organised cloud: a 64 x 48 view of a table with a slab on it.
sensor_msgs::PointCloud2 make_cloud(const ros::Time& stamp, std::uint32_t width,
                                    std::uint32_t height) {
  sensor_msgs::PointCloud2 c;
  c.header.stamp = stamp;
  c.header.frame_id = "camera_depth_optical_frame";
  c.width = width;
  c.height = height;
  c.is_bigendian = false;
  c.is_dense = false;
  const char* names[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    sensor_msgs::PointField f;
    f.name = names[i];
    f.offset = static_cast<std::uint32_t>(4 * i);
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    c.fields.push_back(f);
  }
  sensor_msgs::PointField rgb;  // realsense-ros adds rgb after xyz
  rgb.name = "rgb";
  rgb.offset = 16;
  rgb.datatype = sensor_msgs::PointField::FLOAT32;
  rgb.count = 1;
  c.fields.push_back(rgb);
  c.point_step = 20;
  c.row_step = c.point_step * c.width;
  c.data.assign(static_cast<std::size_t>(c.row_step) * c.height, 0);
  for (std::uint32_t r = 0; r < c.height; ++r) {
    for (std::uint32_t col = 0; col < c.width; ++col) {
      float xyz[3];
      // 3 mm pitch at 64 x 48; finer for larger clouds so the view stays the same.
      const float pitch = 0.003f * 64.0f / static_cast<float>(width);
      xyz[0] = (static_cast<float>(col) - static_cast<float>(width / 2)) * pitch;
      xyz[1] = (static_cast<float>(r) - static_cast<float>(height / 2)) * pitch;
      const bool slab = std::abs(xyz[0]) < 0.04f && std::abs(xyz[1]) < 0.03f;
      xyz[2] = slab ? 0.38f : 0.40f;  // 2 cm slab on a table 40 cm away
      if (r == 0 && col == 0) xyz[2] = std::nanf("");  // a hole, as real sensors have
      std::memcpy(&c.data[r * c.row_step + col * c.point_step], xyz, sizeof xyz);
    }
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "fake_dvrk", ros::init_options::NoRosout);
  // SIGTERM (how tests stop it) unregisters from the master like ctrl-c does.
  std::signal(SIGTERM, [](int) { ros::requestShutdown(); });
  Options o;
  std::string ready_file;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "fake_dvrk: " << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--arms") o.arms = split(next());
    else if (a == "--pairs") o.pairs = split(next());
    else if (a == "--console") o.console = next();
    else if (a == "--ns") o.ns = next();
    else if (a == "--legacy") o.legacy = true;
    else if (a == "--start-enabled") o.start_enabled = true;
    else if (a == "--rate") o.rate_hz = std::stod(next());
    else if (a == "--follow-delay") o.follow_delay_s = std::stod(next());
    else if (a == "--tracking-limit")
      o.tracking_limit_m = std::stod(next());
    else if (a == "--teleop-select") {
      o.teleop_select = next();
      if (o.teleop_select != "both" && o.teleop_select != "select" &&
          o.teleop_select != "select_teleop_psm") {
        std::cerr << "fake_dvrk: --teleop-select: both, select or select_teleop_psm\n";
        return 2;
      }
    } else if (a == "--camera-topic")
      o.camera_topic = next();
    else if (a == "--camera-rate") o.camera_rate_hz = std::stod(next());
    else if (a == "--camera-size") {
      const std::string v = next();
      o.camera_width = static_cast<std::uint32_t>(std::stoul(v.substr(0, v.find('x'))));
      o.camera_height = static_cast<std::uint32_t>(std::stoul(v.substr(v.find('x') + 1)));
    }
    else if (a == "--preselect") o.preselect = split(next());
    else if (a == "--ready-file") ready_file = next();
    else {
      std::cerr << "fake_dvrk: unknown argument " << a << "\n";
      return 2;
    }
  }
  ros::NodeHandle nh;
  std::vector<std::unique_ptr<FakeArm>> arms;
  std::map<std::string, FakeArm*> by_name;
  for (const auto& a : o.arms) {
    arms.push_back(std::make_unique<FakeArm>(nh, a, o));
    by_name[a] = arms.back().get();
  }
  FakeConsole console(nh, o);
  ros::Publisher pub_cloud = nh.advertise<sensor_msgs::PointCloud2>(o.camera_topic, 2);
  bool camera_pause = false, camera_zero = false;
  auto hook = [&nh](const std::string& name, std::function<void(bool)> f) {
    return nh.subscribe<std_msgs::Bool>("/fake_dvrk/" + name, 10,
                                        [f](const std_msgs::Bool::ConstPtr& m) {
                                          std::lock_guard<std::mutex> lock(g_mutex);
                                          f(m->data);
                                        });
  };
  std::vector<ros::Subscriber> hooks;
  hooks.push_back(hook("camera_pause", [&](bool v) { camera_pause = v; }));
  hooks.push_back(hook("camera_zero_stamp", [&](bool v) { camera_zero = v; }));
  hooks.push_back(hook("arm_zero_stamp", [&](bool v) {
    for (auto& a : arms) a->zero_stamp = v;
  }));
  hooks.push_back(hook("stuck_following", [&](bool v) { console.stuck_following = v; }));
  hooks.push_back(hook("teleop_ack", [&](bool v) { console.teleop_ack = v; }));

  ros::AsyncSpinner spinner(2);
  spinner.start();
  ros::WallRate rate(o.rate_hz);
  ros::Time last = ros::Time::now();
  ros::Time last_cloud = last;
  std::cerr << "fake_dvrk: ready (" << o.arms.size() << " arms)\n";
  if (!ready_file.empty()) std::ofstream(ready_file) << "ready\n";
  while (ros::ok()) {
    const ros::Time now = ros::Time::now();
    {
      std::lock_guard<std::mutex> lock(g_mutex);
      const double dt = std::min(0.05, (now - last).toSec());
      for (auto& a : arms) a->tick(dt, now);
      console.tick(now, by_name);
      if (!camera_pause && (now - last_cloud).toSec() >= 1.0 / o.camera_rate_hz) {
        pub_cloud.publish(make_cloud(camera_zero ? ros::Time(0) : now, o.camera_width,
                                     o.camera_height));
        last_cloud = now;
      }
    }
    last = now;
    rate.sleep();
  }
  return 0;
}

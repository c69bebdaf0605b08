#include "tissueguard/hw/sim_dvrk/sim_dvrk_node.h"

#include <crtk_msgs/OperatingState.h>
#include <crtk_msgs/StringStamped.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <diagnostic_msgs/KeyValue.h>
#include <geometry_msgs/PoseStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/Joy.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Empty.h>
#include <std_msgs/Int64.h>
#include <std_msgs/String.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <future>
#include <iostream>
#include <optional>
#include <regex>
#include <set>
#include <sstream>

#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/sim_backend.h"

namespace tissueguard::hw::sim_dvrk {

namespace {

constexpr const char* kTag = "tissueguard-sim-dvrk: ";

// "" -> "", "dvrk" or "/dvrk/" -> "/dvrk": prepended to the dVRK's topic names.
std::string prefix(std::string ns) {
  while (!ns.empty() && ns.back() == '/') ns.pop_back();
  if (!ns.empty() && ns.front() != '/') ns.insert(ns.begin(), '/');
  return ns;
}

double wall_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

geometry_msgs::PoseStamped pose_msg(const Eigen::Isometry3d& t, const ros::Time& stamp,
                                    const std::string& frame) {
  const Eigen::Quaterniond q(t.rotation());
  geometry_msgs::PoseStamped m;
  m.header.stamp = stamp;
  m.header.frame_id = frame;
  m.pose.position.x = t.translation().x();
  m.pose.position.y = t.translation().y();
  m.pose.position.z = t.translation().z();
  m.pose.orientation.x = q.x();
  m.pose.orientation.y = q.y();
  m.pose.orientation.z = q.z();
  m.pose.orientation.w = q.w();
  return m;
}

/// A RealSense-like cloud: float32 x y z, organised when the frame is, NaN holes kept.
sensor_msgs::PointCloud2 cloud_msg(const CameraFrame& f, const ros::Time& stamp,
                                   const std::string& frame_id) {
  sensor_msgs::PointCloud2 c;
  c.header.stamp = stamp;
  c.header.frame_id = frame_id;
  const auto n = static_cast<std::uint32_t>(f.points_m.cols());
  const bool organised =
      f.width > 0 && f.height > 0 && static_cast<std::uint32_t>(f.width * f.height) == n;
  c.width = organised ? static_cast<std::uint32_t>(f.width) : n;
  c.height = organised ? static_cast<std::uint32_t>(f.height) : 1;
  const char* names[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    sensor_msgs::PointField pf;
    pf.name = names[i];
    pf.offset = static_cast<std::uint32_t>(4 * i);
    pf.datatype = sensor_msgs::PointField::FLOAT32;
    pf.count = 1;
    c.fields.push_back(pf);
  }
  c.is_bigendian = false;
  c.point_step = 12;
  c.row_step = c.point_step * c.width;
  // A column-major 3 x N float matrix is exactly x y z per point, point after point.
  c.data.resize(static_cast<std::size_t>(n) * c.point_step);
  if (n > 0) std::memcpy(c.data.data(), f.points_m.data(), c.data.size());
  c.is_dense = f.points_m.allFinite();
  return c;
}

std::string fmt(double v, int precision) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(precision);
  o << v;
  return o.str();
}

}  // namespace

std::uint64_t seed_for_goal_file(const std::string& goal_path,
                                 const std::vector<std::uint64_t>& seeds) {
  if (seeds.empty()) throw ConfigError("sim_dvrk: no trial seeds");
  const std::string name = goal_path.substr(goal_path.find_last_of('/') + 1);
  static const std::regex number("goal-0*([0-9]+)");
  std::smatch m;
  if (!std::regex_search(name, m, number)) return seeds.front();
  const std::string digits = m[1].str();
  if (digits.size() > 9) return seeds.front();
  const std::size_t n = std::stoul(digits);
  if (n < 1 || n > seeds.size()) return seeds.front();
  return seeds[n - 1];
}

struct SimDvrkNode::Impl {
  SimDvrkOptions o;
  hw::Scenario scenario;
  hw::SimSettings sim;

  std::unique_ptr<sim::SimBackend> world;
  std::uint64_t seed{0};
  bool world_ok{true};  ///< false after the FEM failed: frozen until laid out again
  long last_sequence{-1};

  // A lay-out builds the next world on its own thread while the current one keeps running,
  // so measured_cp never stops (the dvrk backend would call the arm disconnected).
  struct LayOut {
    std::uint64_t seed{1};
    std::string why;
    bool announce_ready{false};
  };
  std::future<std::unique_ptr<sim::SimBackend>> building;
  LayOut building_what;
  double building_since{0};
  std::optional<LayOut> queued;
  std::optional<double> ready_at;

  // The PSM, as the dVRK's arm component reports it.
  std::string state{"DISABLED"};
  bool homed{false};
  bool busy{false};
  bool moving{false};  ///< a move_cp is under way
  double homing_until{-1};
  Eigen::Isometry3d setpoint{Eigen::Isometry3d::Identity()};
  double jaw{0}, jaw_goal{0};

  // The console.
  bool teleop_enabled{false};
  double teleop_enabled_at{0};
  std::set<std::string> selected;
  bool following{false};
  bool handed_back{false};  ///< the surgeon tapped hand-back in this stretch of following

  // The surgeon at the console.
  std::string supervisor_state;
  double requested_since{0};
  bool answered{false};
  struct Tap {
    ros::Publisher* pub;
    int value;
    double at;
  };
  std::vector<Tap> taps;
  std::string left_error;  ///< the left arm's last refusal (bimanual)

  RealTimeStats stats;
  double last_tick{-1};
  double started{0};

  ros::CallbackQueue queue;  // every callback runs on the loop thread: the world is not shared
  std::unique_ptr<ros::NodeHandle> nh;
  ros::Publisher pub_measured, pub_setpoint, pub_state, pub_error, pub_jaw;
  ros::Publisher pub_enabled, pub_selected, pub_following;
  ros::Publisher pub_cloud, pub_ack, pub_hand_back, pub_present, pub_ready;
  std::vector<ros::Subscriber> subs;

  Impl(SimDvrkOptions options, hw::Scenario sc, hw::SimSettings s)
      : o(std::move(options)), scenario(std::move(sc)), sim(s) {
    if (o.seeds.empty()) throw ConfigError("sim_dvrk: no trial seeds");
    if (!(o.rate_hz > 0)) throw ConfigError("sim_dvrk: rate_hz must be > 0");
    if (!(o.tracking_limit_m > 0)) throw ConfigError("sim_dvrk: tracking_limit_m must be > 0");
    if (o.teleop_pair.find('_') == std::string::npos)
      throw ConfigError("sim_dvrk: teleop pair '" + o.teleop_pair + "' is not MTM_PSM");
    // The camera streams at its rate while the world advances, as a RealSense does.
    sim.real_time = true;
    const double t0 = wall_s();
    world = build(scenario, sim, o.seeds.front());
    seed = o.seeds.front();
    std::cerr << kTag << "laid out trial seed " << seed << " (start, built in "
              << fmt(wall_s() - t0, 1) << " s)\n";
    setpoint = world->sim_arm(0).pose();
    if (o.start_enabled) {
      state = "ENABLED";
      homed = true;
    }
    advertise();
  }

  ~Impl() {
    // A lay-out still building must finish before the scenario it reads goes away.
    if (building.valid()) building.wait();
    for (auto& s : subs) s.shutdown();
  }

  static std::unique_ptr<sim::SimBackend> build(const hw::Scenario& sc, const hw::SimSettings& s,
                                                std::uint64_t trial_seed) {
    auto w = sim::make_sim_backend(sc, s, trial_seed);
    // The simulated arms stay enabled: the PSM's CRTK state is this node's, and it decides
    // which commands reach them.
    for (int a = 0; a < w->arm_count(); ++a) {
      w->sim_arm(a).configure();
      w->sim_arm(a).activate();
    }
    w->camera().configure();
    w->camera().activate();
    return w;
  }

  std::string arm_topic(const std::string& leaf) const {
    return prefix(o.ros_namespace) + "/" + o.arm + "/" + leaf;
  }

  void advertise() {
    nh = std::make_unique<ros::NodeHandle>();
    nh->setCallbackQueue(&queue);
    const auto fast = ros::TransportHints().tcpNoDelay();
    pub_measured = nh->advertise<geometry_msgs::PoseStamped>(arm_topic("measured_cp"), 10);
    pub_setpoint = nh->advertise<geometry_msgs::PoseStamped>(arm_topic("setpoint_cp"), 10);
    // Latched, as the dVRK's event publishers are: late subscribers get the current state.
    pub_state = nh->advertise<crtk_msgs::OperatingState>(arm_topic("operating_state"), 10, true);
    pub_error = nh->advertise<std_msgs::String>(arm_topic("error"), 10);
    pub_jaw = nh->advertise<sensor_msgs::JointState>(arm_topic("jaw/measured_js"), 10);
    subs.push_back(nh->subscribe<geometry_msgs::PoseStamped>(
        arm_topic("servo_cp"), 10,
        [this](const geometry_msgs::PoseStamped::ConstPtr& m) { on_goal(m->pose, false); },
        ros::VoidConstPtr(), fast));
    subs.push_back(nh->subscribe<geometry_msgs::PoseStamped>(
        arm_topic("move_cp"), 10,
        [this](const geometry_msgs::PoseStamped::ConstPtr& m) { on_goal(m->pose, true); },
        ros::VoidConstPtr(), fast));
    subs.push_back(nh->subscribe<crtk_msgs::StringStamped>(
        arm_topic("state_command"), 10,
        [this](const crtk_msgs::StringStamped::ConstPtr& m) { on_state_command(m->string); }));
    subs.push_back(nh->subscribe<std_msgs::Empty>(
        arm_topic("hold"), 10, [this](const std_msgs::Empty::ConstPtr&) { on_hold(); }));
    subs.push_back(nh->subscribe<sensor_msgs::JointState>(
        arm_topic("jaw/servo_jp"), 10, [this](const sensor_msgs::JointState::ConstPtr& m) {
          if (!m->position.empty() && ready() && std::isfinite(m->position.front()))
            jaw_goal = m->position.front();
        }));

    const std::string teleop = prefix(o.ros_namespace) + "/" + o.console + "/teleop/";
    pub_enabled = nh->advertise<std_msgs::Bool>(teleop + "enabled", 10, true);
    pub_selected = nh->advertise<std_msgs::String>(teleop + "selected", 10, true);
    pub_following = nh->advertise<std_msgs::Bool>(
        prefix(o.ros_namespace) + "/" + o.teleop_pair + "/following", 10, true);
    subs.push_back(nh->subscribe<std_msgs::Bool>(teleop + "enable", 10,
                                                 [this](const std_msgs::Bool::ConstPtr& m) {
                                                   teleop_enabled = m->data;
                                                   teleop_enabled_at = wall_s();
                                                   publish_bool(pub_enabled, teleop_enabled);
                                                 }));
    subs.push_back(nh->subscribe<std_msgs::String>(
        teleop + "select", 10, [this](const std_msgs::String::ConstPtr& m) { select(m->data); }));
    subs.push_back(nh->subscribe<std_msgs::String>(
        teleop + "unselect", 10,
        [this](const std_msgs::String::ConstPtr& m) { selected.erase(m->data); }));
    subs.push_back(nh->subscribe<diagnostic_msgs::KeyValue>(
        teleop + "select_teleop_psm", 10, [this](const diagnostic_msgs::KeyValue::ConstPtr& m) {
          // An MTM drives one PSM at a time: drop its other pairs first.
          for (auto it = selected.begin(); it != selected.end();)
            it = it->rfind(m->key + "_", 0) == 0 ? selected.erase(it) : std::next(it);
          if (!m->value.empty()) select(m->key + "_" + m->value);
        }));

    pub_cloud = nh->advertise<sensor_msgs::PointCloud2>(o.camera_topic, 2);
    pub_ack = nh->advertise<sensor_msgs::Joy>(o.pedal_acknowledge_topic, 10);
    pub_hand_back = nh->advertise<sensor_msgs::Joy>(o.pedal_hand_back_topic, 10);
    pub_present = nh->advertise<sensor_msgs::Joy>(o.operator_present_topic, 1, true);

    const std::string sup = prefix(o.supervision_namespace);
    subs.push_back(nh->subscribe<diagnostic_msgs::DiagnosticArray>(
        sup + "/state", 10, [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
          if (!m->status.empty()) on_supervisor_state(m->status.front().message);
        }));
    subs.push_back(nh->subscribe<std_msgs::String>(
        sup + "/protocol/reset", 10, [this](const std_msgs::String::ConstPtr& m) {
          request_lay_out({seed_for_goal_file(m->data, o.seeds), "reset for " + m->data, true});
        }));
    pub_ready = nh->advertise<std_msgs::Empty>(sup + "/protocol/ready", 10);
    subs.push_back(nh->subscribe<std_msgs::Int64>(
        prefix(o.lab_namespace) + "/lay_out", 10, [this](const std_msgs::Int64::ConstPtr& m) {
          if (m->data < 0) {
            std::cerr << kTag << "lay_out: trial seed " << m->data << " < 0 ignored\n";
            return;
          }
          request_lay_out({static_cast<std::uint64_t>(m->data), "lay_out", false});
        }));

    publish_state();
    publish_bool(pub_enabled, false);
    publish_bool(pub_following, false);
    sensor_msgs::Joy present;  // the surgeon sits at the console from the start
    present.header.stamp = ros::Time::now();
    present.buttons = {1};
    pub_present.publish(present);
  }

  bool ready() const { return state == "ENABLED" && homed; }
  sim::SimArm& arm() { return world->sim_arm(0); }

  void publish_bool(ros::Publisher& pub, bool v) {
    std_msgs::Bool m;
    m.data = v;
    pub.publish(m);
  }

  void publish_state() {
    crtk_msgs::OperatingState m;
    m.header.stamp = ros::Time::now();
    m.state = state;
    m.is_homed = homed;
    m.is_busy = busy;
    pub_state.publish(m);
  }

  /// Stops the simulated arm where it is (hold, disable, fault).
  void stop_arm() {
    ArmCommand hold;
    hold.kind = CommandKind::kHold;
    // The simulated arm is always enabled here: a hold is never refused.
    (void)arm().send(hold);
    setpoint = arm().pose();
    moving = false;
  }

  void fault(const std::string& why) {
    stop_arm();
    state = "FAULT";
    busy = false;
    std_msgs::String e;
    e.data = o.arm + ": " + why;
    pub_error.publish(e);
    publish_state();
    std::cerr << kTag << e.data << "\n";
  }

  void on_goal(const geometry_msgs::Pose& p, bool move) {
    if (!ready()) return;  // the dVRK ignores motion commands until enabled and homed
    const Eigen::Vector3d pos(p.position.x, p.position.y, p.position.z);
    const Eigen::Quaterniond q(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
    const double qn = q.norm();
    if (!pos.allFinite() || !std::isfinite(qn) || std::abs(qn - 1.0) > 0.01) {
      fault("invalid goal (non-finite or non-unit quaternion)");
      return;
    }
    Pose goal;
    goal.position_m = pos;
    goal.orientation = q.normalized();
    if (!move) {
      // The PSM's tracking check: a servo goal too far from where the arm is faults it.
      const double track = (pos - arm().pose().translation()).norm();
      if (track > o.tracking_limit_m) {
        char buf[128];
        std::snprintf(buf, sizeof buf, "tracking error (servo_cp jump %.2f mm > %.1f mm)",
                      track * 1000.0, o.tracking_limit_m * 1000.0);
        fault(buf);
        return;
      }
    }
    ArmCommand c;
    c.kind = move ? CommandKind::kMove : CommandKind::kServo;
    c.goal = goal;
    if (const CommandResult r = arm().send(c); !r.was_sent()) {
      fault(std::string(move ? "move_cp" : "servo_cp") + " refused: " + arm().name() + ": " +
            r.reason);
      return;
    }
    setpoint = goal.isometry();
    // move_cp: the arm's own planned motion, busy until it arrives; a servo_cp ends it.
    moving = move;
    const bool was_busy = busy;
    busy = moving || homing_until >= 0;
    if (busy != was_busy) publish_state();
  }

  void on_hold() {
    if (state != "ENABLED") return;
    stop_arm();
    // A hold ends a move_cp trajectory, and with it is_busy (as the dVRK's arm does).
    if (busy && homing_until < 0) {
      busy = false;
      publish_state();
    }
  }

  void on_state_command(const std::string& cmd) {
    if (cmd == "enable") {
      state = "ENABLED";
    } else if (cmd == "disable") {
      stop_arm();
      state = "DISABLED";
      busy = false;
      homing_until = -1;
    } else if (cmd == "home") {
      if (state == "ENABLED") {
        busy = true;
        homing_until = wall_s() + o.homing_s;
      }
    } else if (cmd == "unhome") {
      homed = false;
    } else if (cmd == "pause") {
      if (state == "ENABLED") stop_arm();
      state = "PAUSED";
    } else if (cmd == "resume") {
      if (state == "PAUSED") state = "ENABLED";
    } else {
      std_msgs::String e;
      e.data = o.arm + ": unknown state_command '" + cmd + "'";
      pub_error.publish(e);
      return;
    }
    publish_state();
  }

  void select(const std::string& name) {
    if (name != o.teleop_pair) {
      std::cerr << kTag << "unknown teleop pair '" << name << "'\n";
      return;
    }
    selected.insert(name);
    std_msgs::String m;
    m.data = name;
    pub_selected.publish(m);
  }

  void tap(ros::Publisher& pub, double now) {
    taps.push_back({&pub, 1, now});
    taps.push_back({&pub, 0, now + o.pedal_tap_s});
  }

  void on_supervisor_state(const std::string& s) {
    if (s == "REQUESTED" && supervisor_state != "REQUESTED") {
      requested_since = wall_s();
      answered = false;
    }
    supervisor_state = s;
  }

  void request_lay_out(const LayOut& l) {
    if (building.valid()) {
      queued = l;  // the newest request wins: the lab lays out what was asked last
      return;
    }
    building_what = l;
    building_since = wall_s();
    const hw::Scenario& sc = scenario;
    const hw::SimSettings s = sim;
    const std::uint64_t trial = l.seed;
    building = std::async(std::launch::async, [&sc, s, trial] { return build(sc, s, trial); });
  }

  void poll_lay_out(double now) {
    if (building.valid() &&
        building.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
      const LayOut l = building_what;
      try {
        world = building.get();
        seed = l.seed;
        world_ok = true;
        last_sequence = -1;
        handed_back = false;
        // The gripper is at its grasp in the initial state: nothing left to track or finish.
        setpoint = arm().pose();
        moving = false;
        if (busy && homing_until < 0) {
          busy = false;
          publish_state();
        }
        std::cerr << kTag << "laid out trial seed " << l.seed << " (" << l.why << ", built in "
                  << fmt(now - building_since, 1) << " s)\n";
        if (l.announce_ready) ready_at = now + o.ready_delay_s;
      } catch (const std::exception& e) {
        std::cerr << kTag << "lay-out of trial seed " << l.seed << " failed: " << e.what() << "\n";
      }
    }
    if (!building.valid() && queued) {
      const LayOut next = *queued;
      queued.reset();
      request_lay_out(next);
    }
    if (ready_at && now >= *ready_at) {
      ready_at.reset();
      pub_ready.publish(std_msgs::Empty());
    }
  }

  void console_tick(double now) {
    const bool follow = teleop_enabled && selected.count(o.teleop_pair) > 0 &&
                        now - teleop_enabled_at >= o.follow_delay_s;
    if (follow != following) {
      following = follow;
      handed_back = false;
      publish_bool(pub_following, following);
      std::cerr << kTag << o.teleop_pair << (following ? " following" : " not following") << "\n";
    }
    if (!following || !ready() || !world_ok) return;
    // The surgeon's hand on the MTM: the console streams its servo goals to the PSM.
    Teleop& surgeon = world->surgeon();
    Pose measured = Pose::from_isometry(arm().pose());
    if (auto goal = surgeon.next_goal(measured, world->time_s())) {
      ArmCommand c;
      c.kind = CommandKind::kServo;
      c.goal = *goal;
      if (const CommandResult r = arm().send(c); !r.was_sent()) {
        fault("teleop servo_cp refused: " + arm().name() + ": " + r.reason);
        return;
      }
      setpoint = goal->isometry();
    }
    if (surgeon.finished() && !handed_back) {
      tap(pub_hand_back, now);
      handed_back = true;
      std::cerr << kTag << "the surgeon hands back (" << surgeon.describe() << ")\n";
    }
  }

  /// Bimanual scenarios: the left surgeon always drives the left arm, as in the sim backend.
  void left_arm_tick() {
    Arm* left = world->second_arm();
    Teleop* surgeon = world->left_surgeon();
    if (left == nullptr || surgeon == nullptr || !world_ok) return;
    left->read();
    auto goal = surgeon->next_goal(left->state().measured, world->time_s());
    if (!goal) return;
    ArmCommand c;
    c.kind = CommandKind::kServo;
    c.goal = *goal;
    if (const CommandResult r = left->send(c); !r.was_sent()) {
      // Once per reason: the surgeon asks again every tick.
      const std::string why = left->name() + ": " + r.reason;
      if (left_error != why) std::cerr << kTag << "left arm: " << why << "\n";
      left_error = why;
    }
  }

  void surgeon_answers(double now) {
    if (supervisor_state == "REQUESTED" && !answered && o.answer_after_s >= 0 &&
        now - requested_since >= o.answer_after_s) {
      tap(pub_ack, now);
      answered = true;
      std::cerr << kTag << "the surgeon acknowledges the request\n";
    }
    for (auto it = taps.begin(); it != taps.end();) {
      if (it->at > now) {
        ++it;
        continue;
      }
      sensor_msgs::Joy j;
      j.header.stamp = ros::Time::now();
      j.buttons = {it->value};
      it->pub->publish(j);
      it = taps.erase(it);
    }
  }

  void tick() {
    queue.callAvailable();
    const double now = wall_s();
    if (last_tick < 0) {
      last_tick = started = now;
    }
    poll_lay_out(now);
    if (homing_until >= 0 && now >= homing_until) {
      homing_until = -1;
      if (state == "ENABLED") homed = true;
      busy = moving;
      publish_state();
    }
    console_tick(now);
    left_arm_tick();
    surgeon_answers(now);

    const double dt = std::min(now - last_tick, o.max_tick_s);
    last_tick = now;
    if (world_ok) {
      try {
        const double t0 = wall_s();
        world->advance(dt);
        const double took = wall_s() - t0;
        stats.sim_s += dt;
        stats.world_s += took;
        stats.longest_world_s = std::max(stats.longest_world_s, took);
      } catch (const HardwareError& e) {
        world_ok = false;
        fault(std::string("simulation failed: ") + e.what());
        request_lay_out({seed, "after a simulation failure", false});
      }
    }
    if (moving && !arm().moving()) {
      moving = false;
      busy = homing_until >= 0;
      publish_state();
    }
    const double a = std::min(1.0, dt / 0.02);  // jaw: first-order lag, 20 ms
    jaw += a * (jaw_goal - jaw);

    const ros::Time stamp = ros::Time::now();
    const std::string base = o.arm + "_base";
    pub_measured.publish(pose_msg(arm().pose(), stamp, base));
    pub_setpoint.publish(pose_msg(setpoint, stamp, base));
    sensor_msgs::JointState js;
    js.header.stamp = stamp;
    js.name.push_back("jaw");
    js.position.push_back(jaw);
    pub_jaw.publish(js);

    if (auto f = world->camera().latest(); f && f->sequence != last_sequence) {
      last_sequence = f->sequence;
      // Taken (sim time) this long ago: the stamp says when, as a camera driver's does.
      const double age = std::max(0.0, world->time_s() - f->stamp_s);
      pub_cloud.publish(cloud_msg(*f, stamp - ros::Duration(age), o.camera_frame));
      ++stats.frames;
    }
    ++stats.ticks;
    stats.wall_s = now - started;
  }
};

SimDvrkNode::SimDvrkNode(SimDvrkOptions options, hw::Scenario scenario, hw::SimSettings sim)
    : impl_(std::make_unique<Impl>(std::move(options), std::move(scenario), sim)) {}

SimDvrkNode::~SimDvrkNode() = default;

void SimDvrkNode::tick() { impl_->tick(); }

void SimDvrkNode::run() {
  ros::WallRate rate(impl_->o.rate_hz);
  while (ros::ok()) {
    tick();
    rate.sleep();
  }
}

RealTimeStats SimDvrkNode::stats() const { return impl_->stats; }

}  // namespace tissueguard::hw::sim_dvrk

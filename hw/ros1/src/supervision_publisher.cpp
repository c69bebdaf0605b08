#include "supervision_publisher.h"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_msgs/String.h>

#include <cmath>

namespace tissueguard::hw::ros1 {

namespace {

diagnostic_msgs::KeyValue kv(const std::string& k, const std::string& v) {
  diagnostic_msgs::KeyValue m;
  m.key = k;
  m.value = v;
  return m;
}

// REQUESTED and HOLD need a person: WARN and ERROR, so rqt_runtime_monitor colours them.
unsigned char level_of(const std::string& state) {
  if (state == "HOLD") return diagnostic_msgs::DiagnosticStatus::ERROR;
  if (state == "REQUESTED") return diagnostic_msgs::DiagnosticStatus::WARN;
  return diagnostic_msgs::DiagnosticStatus::OK;
}

std::string topic(const std::string& ns, const std::string& name) {
  std::string t = ns;
  while (!t.empty() && t.back() == '/') t.pop_back();
  if (t.empty() || t.front() != '/') t.insert(t.begin(), '/');
  return t + "/" + name;
}

}  // namespace

SupervisionPublisher::SupervisionPublisher(std::shared_ptr<RosNode> node, const std::string& ns)
    : node_(std::move(node)) {
  ros::NodeHandle& nh = node_->handle();
  state_ = nh.advertise<diagnostic_msgs::DiagnosticArray>(topic(ns, "state"), 10, /*latch=*/true);
  uncertainty_ = nh.advertise<std_msgs::Float64MultiArray>(topic(ns, "uncertainty"), 100);
  events_ = nh.advertise<diagnostic_msgs::DiagnosticArray>(topic(ns, "events"), 100);
  // Latched: a lab tool that starts late still sees which goal to lay the tissue out for.
  reset_ = nh.advertise<std_msgs::String>(topic(ns, "protocol/reset"), 10, /*latch=*/true);
}

void SupervisionPublisher::state(const std::string& state, const std::string& reason, int step,
                                 double time_s) {
  diagnostic_msgs::DiagnosticArray a;
  a.header.stamp = ros::Time::now();
  diagnostic_msgs::DiagnosticStatus s;
  s.name = "tissueguard/supervisor";
  s.hardware_id = "tissueguard";
  s.level = level_of(state);
  s.message = state;
  s.values = {kv("reason", reason), kv("step", std::to_string(step)),
              kv("time_s", std::to_string(time_s))};
  a.status.push_back(s);
  state_.publish(a);
}

void SupervisionPublisher::step(const SupervisionStep& s) {
  std_msgs::Float64MultiArray m;
  std_msgs::MultiArrayDimension d;
  d.label = kUncertaintyLayout;
  d.size = 12;
  d.stride = 12;
  m.layout.dim.push_back(d);
  m.data = {ros::Time::now().toSec(),
            s.time_s,
            static_cast<double>(s.step),
            static_cast<double>(s.t),
            s.var_p_mm2,
            s.var_r_rad,
            s.u_p_mm2,
            s.u_r_rad,
            s.threshold_p_mm2,
            s.threshold_r_rad,
            s.checked ? 1.0 : 0.0,
            s.request ? 1.0 : 0.0};
  uncertainty_.publish(m);
}

void SupervisionPublisher::event(const std::string& kind, const std::string& text, int step,
                                 double time_s) {
  diagnostic_msgs::DiagnosticArray a;
  a.header.stamp = ros::Time::now();
  diagnostic_msgs::DiagnosticStatus s;
  s.name = "tissueguard/" + kind;
  s.hardware_id = "tissueguard";
  s.level = diagnostic_msgs::DiagnosticStatus::OK;
  s.message = text;
  s.values = {kv("step", std::to_string(step)), kv("time_s", std::to_string(time_s))};
  a.status.push_back(s);
  events_.publish(a);
}

void SupervisionPublisher::trial_reset(const std::string& goal_file, int trial, int trials) {
  std_msgs::String m;
  m.data = goal_file;
  reset_.publish(m);
  event("protocol",
        "reset the tissue for trial " + std::to_string(trial) + " of " + std::to_string(trials) +
            ": " + goal_file,
        0, 0.0);
}

}  // namespace tissueguard::hw::ros1

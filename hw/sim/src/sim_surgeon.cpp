#include "tissueguard/hw/sim/sim_surgeon.h"

#include <sstream>

namespace tissueguard::hw::sim {

SimSurgeon::SimSurgeon(std::string arm, std::vector<Eigen::Isometry3d> waypoints, double step_m,
                       double step_rad, double tolerance_m, double tolerance_rad,
                       std::optional<Regrasp> regrasp)
    : arm_(std::move(arm)),
      waypoints_(std::move(waypoints)),
      step_m_(step_m),
      step_rad_(step_rad),
      tol_m_(tolerance_m),
      tol_rad_(tolerance_rad),
      regrasp_(std::move(regrasp)),
      hold_(regrasp_ ? Hold::kPutDown : Hold::kHeld) {}

void SimSurgeon::restart() {
  index_ = 0;
  finished_ = false;
}

std::optional<Pose> SimSurgeon::next_goal(const Pose& measured, double) {
  if (waypoints_.empty()) {
    finished_ = true;
    return std::nullopt;
  }
  const Eigen::Isometry3d m = measured.isometry();
  auto reached = [&](const Eigen::Isometry3d& w) {
    return (w.translation() - m.translation()).norm() <= tol_m_ &&
           rotation_angle(w.rotation(), m.rotation()) <= tol_rad_;
  };
  // The regrasp happens once, however often the surgeon is asked to take over.
  if (hold_ == Hold::kPutDown) {
    finished_ = false;
    if (!reached(regrasp_->put_down))
      return Pose::from_isometry(step_towards(m, regrasp_->put_down, step_m_, step_rad_));
    regrasp_->release();
    hold_ = Hold::kReach;
  }
  if (hold_ == Hold::kReach) {
    // The let-go tissue settles while the free gripper travels: aim at where the point is now.
    const Eigen::Isometry3d at = regrasp_->hold_pose();
    finished_ = false;
    if (!reached(at)) return Pose::from_isometry(step_towards(m, at, step_m_, step_rad_));
    regrasp_->take_hold(m);
    hold_ = Hold::kHeld;
  }
  while (index_ + 1 < waypoints_.size() && reached(waypoints_[index_])) ++index_;
  if (index_ + 1 == waypoints_.size() && reached(waypoints_[index_])) {
    finished_ = true;
    return std::nullopt;
  }
  finished_ = false;
  return Pose::from_isometry(step_towards(m, waypoints_[index_], step_m_, step_rad_));
}

std::string SimSurgeon::describe() const {
  std::ostringstream s;
  s << "simulated surgeon on " << arm_ << ": ";
  if (hold_ == Hold::kPutDown)
    s << "regrasping: putting the tissue down to let go";
  else if (hold_ == Hold::kReach)
    s << "regrasping: reaching the grasp point the goal was made with";
  else
    s << "waypoint " << std::min(index_ + 1, waypoints_.size()) << "/" << waypoints_.size()
      << (finished_ ? " (finished)" : "");
  return s.str();
}

}  // namespace tissueguard::hw::sim

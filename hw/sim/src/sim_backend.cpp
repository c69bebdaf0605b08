#include "tissueguard/hw/sim/sim_backend.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/sample_generator.h"

namespace tissueguard::hw::sim {

std::unique_ptr<SimBackend> make_sim_backend(const hw::Scenario& sc,
                                             const hw::SimSettings& sim,
                                             std::uint64_t trial_seed) {
  return std::make_unique<SimBackend>(sc, sim, trial_seed);
}

namespace {
ArmLimits limits_of(const hw::ArmScenario& a) {
  ArmLimits l;
  l.workspace_min_m = {a.workspace_min_m[0], a.workspace_min_m[1], a.workspace_min_m[2]};
  l.workspace_max_m = {a.workspace_max_m[0], a.workspace_max_m[1], a.workspace_max_m[2]};
  l.max_step_translation_m = a.max_step_translation_m;
  l.max_step_rotation_rad = a.max_step_rotation_rad;
  l.max_speed_m_s = a.max_speed_m_s;
  return l;
}
}  // namespace

SimBackend::SimBackend(const hw::Scenario& sc, const hw::SimSettings& sim,
                       std::uint64_t seed)
    : scenario_(sc), sim_(sim) {
  instance_ = draw_tissue(sc, seed);
  tissue_ = std::make_unique<Tissue>(make_tet_mesh(instance_.shape), instance_.material,
                                     instance_.attachment, instance_.solver);
  // Initial state: at rest on the table.
  sim::settle(*tissue_, sc.solver.settle_speed_m_s, sc.solver.max_settle_s);

  const int arms = sc.bimanual() ? 2 : 1;
  const ArmLimits lim = limits_of(sc.arm);
  for (int a = 0; a < arms; ++a)
    arms_.push_back(std::make_unique<SimArm>(a == 0 ? "PSM1" : "PSM2", lim,
                                             sc.arm.max_rate_rad_s, &clock_s_));
  const Tissue::State rest = tissue_->save();
  const auto& c = sc.camera;
  const CameraModel cam = CameraModel::look_at(
      {c.position_m[0], c.position_m[1], c.position_m[2]}, {c.target_m[0], c.target_m[1], c.target_m[2]},
      c.width_px, c.height_px, c.fov_y_deg, c.min_range_m, c.max_range_m);
  camera_ = std::make_unique<SimCamera>(
      tissue_.get(), cam,
      SensorNoise{sim.depth_noise_m, sim.dropout_fraction, mix_seed(static_cast<std::uint64_t>(sim.seed), seed)},
      parse_render_method(c.method), &clock_s_);

  // Grasp and goal. A drawn goal that breaks the simulation (inverted elements: too coarse a
  // mesh for that fold) is drawn again from the next sub-seed, so a trial seed always gives
  // the same, valid trial.
  std::vector<std::vector<Eigen::Isometry3d>> way(static_cast<std::size_t>(arms));
  std::vector<Eigen::Isometry3d>
      made_with_way;               // made_with_grasp: the waypoints that made the goal
  std::size_t made_with_node = 0;  // ... and the node its grasp point was on
  Tissue::State initial;
  bool valid = false;
  constexpr int kAttempts = 8;
  for (int attempt = 0; attempt < kAttempts && !valid; ++attempt) {
    tissue_->restore(rest);
    tissue_->release(0);
    tissue_->release(1);
    clock_s_ = 0;
    std::mt19937_64 rng(mix_seed(seed, 2 + static_cast<std::uint64_t>(attempt)));
    auto take_hold = [&](int a, const hw::GraspScenario& gs) {
      const Eigen::Vector3d gp =
          draw_grasp_point(gs, instance_, tissue_->mesh(), tissue_->positions(), rng);
      Eigen::Isometry3d g = Eigen::Isometry3d::Identity();
      g.linear() = grasp_orientation();
      g.translation() = gp;
      tissue_->grasp(a, gp, g, gs.radius_m, gs.min_nodes);
      arms_[static_cast<std::size_t>(a)]->place(g);
      return g;
    };
    // The goal is made by the trial's own grasp, or (made_with_grasp) by another one that
    // lets go before the trial's grasp takes hold.
    const bool made_elsewhere = sc.goal.made_with_grasp.has_value();
    for (int a = 0; a < arms; ++a) {
      const auto& gs =
          a == 0 ? (made_elsewhere ? *sc.goal.made_with_grasp : sc.grasp) : sc.goal.left_grasp;
      const Eigen::Isometry3d g = take_hold(a, gs);
      way[static_cast<std::size_t>(a)] =
          sim::goal_waypoints(sc.goal, a == 1, g, instance_.shape.length_m, rng);
    }
    initial = tissue_->save();
    // Goal: the same arms, the same motion code, leg by leg, then settle.
    const std::size_t legs = way[0].size();
    for (std::size_t leg = 0; leg < legs; ++leg) {
      for (int a = 0; a < arms; ++a) {
        const auto& w = way[static_cast<std::size_t>(a)];
        arms_[static_cast<std::size_t>(a)]->drive_to(w[std::min(leg, w.size() - 1)]);
      }
      const double t0 = clock_s_;
      while (std::any_of(arms_.begin(), arms_.end(), [](const auto& p) { return p->moving(); }) &&
             clock_s_ - t0 < 120.0)
        fem_step();
    }
    settle(sc.solver.max_settle_s);
    valid = tissue_->healthy() && tissue_->inverted_count() == 0;
    if (valid && made_elsewhere) {
      // The trial's grasp takes hold of the untouched tissue. Its waypoint is the pose that
      // puts the nodes it holds where the goal shape has them: the best this grasp can do,
      // which need not reproduce the goal.
      const Tissue::State goal = tissue_->save();
      tissue_->restore(rest);
      tissue_->release(0);
      const std::vector<Eigen::Vector3d> rest_x = tissue_->positions();
      const Eigen::Isometry3d made_from = initial.gripper[0];
      made_with_way = way[0];
      made_with_node = 0;
      for (std::size_t n = 1; n < rest_x.size(); ++n)
        if ((rest_x[n] - made_from.translation()).squaredNorm() <
            (rest_x[made_with_node] - made_from.translation()).squaredNorm())
          made_with_node = n;
      const Eigen::Isometry3d g = take_hold(0, sc.grasp);
      // The rigid motion that best carries the held nodes from rest to the goal (least
      // squares, Umeyama), applied to the gripper.
      const std::vector<int>& held = tissue_->grasped_nodes(0);
      Eigen::Matrix3Xd from(3, static_cast<Eigen::Index>(held.size()));
      Eigen::Matrix3Xd to(3, static_cast<Eigen::Index>(held.size()));
      for (std::size_t i = 0; i < held.size(); ++i) {
        from.col(static_cast<Eigen::Index>(i)) = rest_x[static_cast<std::size_t>(held[i])];
        to.col(static_cast<Eigen::Index>(i)) = goal.x[static_cast<std::size_t>(held[i])];
      }
      Eigen::Isometry3d fit(Eigen::umeyama(from, to, false));
      if (!fit.matrix().allFinite()) {  // degenerate nodes (in a line): their mean shift only
        fit = Eigen::Isometry3d::Identity();
        fit.translation() = (to - from).rowwise().mean();
      }
      way[0] = {fit * g};
      initial = tissue_->save();
      tissue_->restore(goal);
    }
  }
  if (!valid)
    throw HardwareError(sc.source_file + ": trial " + std::to_string(seed) + ": " +
                        std::to_string(kAttempts) +
                        " drawn goals all break the simulation (non-finite or inverted "
                        "elements); narrow the goal ranges or refine the grid");
  goal_state_ = tissue_->save();
  goal_frame_ = camera_->render_now(true);
  goal_frame_.sequence = 0;
  goal_clean_ = camera_->render_now(false);

  // Back to the initial state and clock.
  tissue_->restore(initial);
  clock_s_ = 0;
  pending_s_ = 0;
  next_frame_s_ = 0;
  for (int a = 0; a < arms; ++a) arms_[static_cast<std::size_t>(a)]->place(initial.gripper[static_cast<std::size_t>(a)]);
  const double step_m = std::min(sc.arm.max_step_translation_m, 0.01);
  const double step_rad = std::min(sc.arm.max_step_rotation_rad, 0.2);
  oracle_waypoints_ = way[0];
  for (int a = 0; a < arms; ++a) {
    if (a == 0 && sc.goal.made_with_grasp) {
      // The surgeon puts the tissue down where it was taken hold of, lets go, takes hold where
      // the goal was made and drives that grasp's path.
      const hw::GraspScenario made_with = *sc.goal.made_with_grasp;
      Regrasp regrasp{initial.gripper[0], [this] { tissue_->release(0); },
                      [this, made_with_node] {
                        Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
                        p.linear() = grasp_orientation();
                        p.translation() = tissue_->positions()[made_with_node];
                        return p;
                      },
                      [this, made_with](const Eigen::Isometry3d& pose) {
                        tissue_->grasp(0, pose.translation(), pose, made_with.radius_m,
                                       made_with.min_nodes);
                      }};
      surgeons_.push_back(std::make_unique<SimSurgeon>("PSM1", made_with_way, step_m, step_rad,
                                                       5e-4, 5e-3, std::move(regrasp)));
      continue;
    }
    surgeons_.push_back(std::make_unique<SimSurgeon>(a == 0 ? "PSM1" : "PSM2",
                                                     way[static_cast<std::size_t>(a)], step_m, step_rad));
  }
}

SimBackend::~SimBackend() = default;

Arm& SimBackend::arm() { return *arms_[0]; }
Arm* SimBackend::second_arm() { return arms_.size() > 1 ? arms_[1].get() : nullptr; }
DepthCamera& SimBackend::camera() { return *camera_; }
Teleop& SimBackend::surgeon() { return *surgeons_[0]; }
Teleop* SimBackend::left_surgeon() { return surgeons_.size() > 1 ? surgeons_[1].get() : nullptr; }

Eigen::Vector3d SimBackend::grasp_point_m() const { return arms_[0]->pose().translation(); }

std::vector<Eigen::Vector3d> SimBackend::grasp_points_m() const {
  std::vector<Eigen::Vector3d> out;
  for (const auto& a : arms_) out.push_back(a->pose().translation());
  return out;
}

void SimBackend::fem_step() {
  const double dt = tissue_->solver().dt_s;
  for (std::size_t a = 0; a < arms_.size(); ++a)
    tissue_->set_gripper(static_cast<int>(a), arms_[a]->tick(dt));
  tissue_->step();
  clock_s_ += dt;
  if (!tissue_->finite()) throw HardwareError("sim: the tissue simulation became non-finite");
}

void SimBackend::advance(double dt_s) {
  if (!(dt_s >= 0)) return;
  const double dt = tissue_->solver().dt_s;
  pending_s_ += dt_s;
  while (pending_s_ >= dt - 1e-12) {
    pending_s_ -= dt;
    fem_step();
    if (sim_.real_time && clock_s_ + 1e-12 >= next_frame_s_) {
      camera_->trigger();
      next_frame_s_ = clock_s_ + 1.0 / sim_.camera_rate_hz;
    }
  }
}

bool SimBackend::settle(double max_s) {
  const double t0 = clock_s_;
  const double speed = scenario_.solver.settle_speed_m_s;
  while (clock_s_ - t0 < max_s) {
    fem_step();
    const bool moving =
        std::any_of(arms_.begin(), arms_.end(), [](const auto& p) { return p->moving(); });
    if (!moving && tissue_->max_speed_m_s() < speed) return true;
  }
  return false;
}

void SimBackend::inject(const std::string& fault, double value) {
  const double now = clock_s_;
  auto arm_at = [this](int i) -> SimArm& {
    if (i >= static_cast<int>(arms_.size()))
      throw HardwareError("sim: no left arm in this (single-arm) scenario");
    return *arms_[static_cast<std::size_t>(i)];
  };
  const bool left = fault.rfind("left_", 0) == 0;
  const std::string f = left ? fault.substr(5) : fault;
  const int i = left ? 1 : 0;
  if (f == "camera_dropout" && !left) {
    camera_->inject_dropout(now + value);
  } else if (f == "camera_freeze" && !left) {
    camera_->inject_freeze(now + value);
  } else if (f == "camera_latency" && !left) {
    camera_->inject_latency(value);
  } else if (f == "arm_fault") {
    arm_at(i).inject_fault(now + value);
  } else if (f == "arm_disconnect") {
    arm_at(i).inject_disconnect(now + value);
  } else if (f == "arm_lag") {
    arm_at(i).inject_lag(value, value > 0 ? now + 60.0 : -1);
  } else if (f == "clear" && !left) {
    camera_->clear_faults();
    for (auto& a : arms_) a->clear_faults();
  } else {
    throw HardwareError("sim: unknown fault '" + fault +
                        "' (camera_dropout, camera_freeze, camera_latency, arm_fault, "
                        "arm_disconnect, arm_lag, left_arm_*, clear)");
  }
}

double SimBackend::chamfer_to_goal_mm(int points) {
  CameraFrame now_frame = camera_->render_now(false);
  auto a = frame_points_base(now_frame);
  auto b = frame_points_base(goal_clean_);
  if (a.empty() || b.empty()) return std::numeric_limits<double>::infinity();
  // On the dense views themselves (thinned by a stride only beyond 16 x `points`): sampling
  // or thinning both views first adds a floor of about a pixel's footprint (1-2 mm) even
  // between two views of the same shape.
  auto dense = [points](const std::vector<Eigen::Vector3f>& v) {
    const std::size_t cap = 16 * static_cast<std::size_t>(std::max(points, 1));
    const std::size_t stride = std::max<std::size_t>(1, (v.size() + cap - 1) / cap);
    Eigen::Matrix3Xf m(3, static_cast<Eigen::Index>((v.size() + stride - 1) / stride));
    for (std::size_t i = 0, k = 0; i < v.size(); i += stride, ++k) m.col(static_cast<Eigen::Index>(k)) = v[i];
    return m;
  };
  const Eigen::Matrix3Xf pa = dense(a), pb = dense(b);
  auto one_way = [](const Eigen::Matrix3Xf& x, const Eigen::Matrix3Xf& y) {
    double s = 0;
    for (Eigen::Index i = 0; i < x.cols(); ++i)
      s += std::sqrt((y.colwise() - x.col(i)).colwise().squaredNorm().minCoeff());
    return s / static_cast<double>(x.cols());
  };
  return 500.0 * (one_way(pa, pb) + one_way(pb, pa));  // mean of both directions, in mm
}

double SimBackend::node_distance_to_goal_mm() const {
  const auto& x = tissue_->positions();
  double s = 0;
  for (std::size_t i = 0; i < x.size(); ++i) s += (x[i] - goal_state_.x[i]).norm();
  return 1000.0 * s / static_cast<double>(x.size());
}

double SimBackend::surface_node_distance_to_goal_mm() const {
  const auto& x = tissue_->positions();
  std::vector<char> on_surface(x.size(), 0);
  for (const auto& tri : tissue_->mesh().surface)
    for (int i : tri) on_surface[static_cast<std::size_t>(i)] = 1;
  double s = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (on_surface[i]) s += (x[i] - goal_state_.x[i]).norm(), ++n;
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : 1000.0 * s / static_cast<double>(n);
}

CameraFrame SimBackend::goal_frame_again() {
  // Render the goal state with fresh noise, then put the world back as it was.
  const Tissue::State now_state = tissue_->save();
  tissue_->restore(goal_state_);
  // A noise stream no episode frame reaches (their sequences count from 1).
  CameraFrame f = camera_->render_now(true, 1000000007L);
  tissue_->restore(now_state);
  f.sequence = 0;
  return f;
}

const std::vector<Eigen::Isometry3d>& SimBackend::right_goal_waypoints() const {
  return oracle_waypoints_;
}

}  // namespace tissueguard::hw::sim

#pragma once
// The simulated world as a hardware backend: the tissue, the simulated PSM(s), the depth
// camera, the simulated surgeon(s), and the goal of one trial of a scenario.
//
// Fault names for inject() (value: duration [s] unless said otherwise):
//   camera_dropout  no frames at all (latest() empty)      camera_freeze  frames stop (stale)
//   camera_latency  frames arrive this many seconds late (value: latency [s]; 0 clears)
//   arm_fault       FAULT state                            arm_disconnect state stops updating
//   arm_lag         commands take effect this late (value: lag [s], for 60 s; 0 clears)
//   left_arm_fault, left_arm_disconnect, left_arm_lag      the same for the left arm
//   clear           every fault cleared
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tissueguard/core/arm.h"
#include "tissueguard/core/depth_camera.h"
#include "tissueguard/core/point_cloud.h"
#include "tissueguard/core/sim_probe.h"
#include "tissueguard/core/teleop.h"
#include "tissueguard/core/world_clock.h"
#include "tissueguard/hw/scenario.h"
#include "tissueguard/hw/sim/sim_arm.h"
#include "tissueguard/hw/sim/sim_camera.h"
#include "tissueguard/hw/sim/sim_surgeon.h"
#include "tissueguard/hw/sim/tissue.h"
#include "tissueguard/hw/sim/trial.h"
#include "tissueguard/hw/sim_settings.h"

namespace tissueguard::hw::sim {

struct SimBackend;

/// Builds the world for one trial of the scenario (trial_seed picks the instance), grasps
/// the tissue, and makes the goal: drives the arm(s) through the scenario's goal motion from
/// the initial state with the same arm motion code, settles, records the goal cloud as the
/// camera sees it, then resets the tissue, arms and clock to the initial state.
std::unique_ptr<SimBackend> make_sim_backend(const hw::Scenario& sc, const hw::SimSettings& sim,
                                             std::uint64_t trial_seed);

/// The simulator is the one backend with a probe (ground truth, fault injection), and its
/// world runs only when asked (WorldClock::advance, settle).
struct SimBackend final : public SimProbe, public WorldClock {
  SimBackend(const hw::Scenario& sc, const hw::SimSettings& sim, std::uint64_t seed);
  SimBackend(const SimBackend&) = delete;
  SimBackend& operator=(const SimBackend&) = delete;
  ~SimBackend() override;

  Arm& arm();              ///< the autonomous (right) PSM
  Arm* second_arm();       ///< bimanual: the left PSM (nullptr single-arm)
  DepthCamera& camera();   ///< fast mode: trigger() renders a frame now
  Teleop& surgeon();       ///< drives the right arm from any state to the goal
  Teleop* left_surgeon();  ///< bimanual: always drives the left arm
  CameraFrame goal_frame() const { return goal_frame_; }  ///< goal as the camera saw it
  Eigen::Vector3d grasp_point_m() const;                  ///< right gripper now, base [m]
  std::vector<Eigen::Vector3d> grasp_points_m() const;    ///< all grippers now, base [m]
  double time_s() const { return clock_s_; }
  double now_s() const override { return clock_s_; }  ///< WorldClock: time_s()
  /// Advances physics and clock by dt (in FEM steps of the scenario's dt; a remainder is
  /// carried over). Real-time mode also renders frames at the camera rate.
  void advance(double dt_s) override;
  /// Advances until no arm is moving and the tissue has settled, at most max_s of sim time;
  /// true when settled.
  bool settle(double max_s) override;
  bool run_until_settled(double max_s) { return settle(max_s); }
  void inject(const std::string& fault, double value) override;
  bool tissue_torn() const override { return tissue_->torn(); }
  /// SimProbe: surface_node_distance_to_goal_mm().
  double node_distance_mm() const override { return surface_node_distance_to_goal_mm(); }

  /// Ground truth: mean symmetric Chamfer distance [mm] between the current and the goal
  /// views (noise-free renders, on the dense views thinned to at most 16 x `points`).
  double chamfer_to_goal_mm(int points = 1024);
  /// Mean distance of the mesh nodes to their goal positions [mm].
  double node_distance_to_goal_mm() const;
  /// Ground truth for the success test: the mean distance between corresponding surface
  /// nodes of the current and the goal state [mm]. Noise-free and independent of the camera.
  double surface_node_distance_to_goal_mm() const;
  /// A second capture of the settled goal state (new sensor noise): the camera's floor is
  /// the distance between it and goal_frame().
  CameraFrame goal_frame_again() override;
  /// The right arm's goal waypoints from its own grasp [base]: what the oracle policy drives
  /// through, and the simulated surgeon too unless the goal was made by another grasp
  /// (goal.made_with_grasp): then the held nodes' place in the goal, the best this grasp
  /// can do, while the surgeon regrasps and drives the path that made the goal.
  const std::vector<Eigen::Isometry3d>& right_goal_waypoints() const;
  /// SimProbe: a copy of right_goal_waypoints().
  std::vector<Eigen::Isometry3d> goal_waypoints() const override { return right_goal_waypoints(); }

  // For tests and tools.
  SimArm& sim_arm(int i) { return *arms_[static_cast<std::size_t>(i)]; }
  SimCamera& sim_camera() { return *camera_; }
  SimSurgeon& sim_surgeon(int i) { return *surgeons_[static_cast<std::size_t>(i)]; }
  Tissue& tissue() { return *tissue_; }
  const TissueInstance& instance() const { return instance_; }
  const hw::Scenario& scenario() const { return scenario_; }
  const std::vector<Eigen::Vector3d>& goal_nodes() const { return goal_state_.x; }
  int arm_count() const { return static_cast<int>(arms_.size()); }

 private:
  void fem_step();
  hw::Scenario scenario_;
  hw::SimSettings sim_;
  TissueInstance instance_;
  std::unique_ptr<Tissue> tissue_;
  std::vector<std::unique_ptr<SimArm>> arms_;
  std::unique_ptr<SimCamera> camera_;
  std::vector<std::unique_ptr<SimSurgeon>> surgeons_;
  CameraFrame goal_frame_;
  CameraFrame goal_clean_;  ///< the goal view without sensor noise (ground truth)
  Tissue::State goal_state_;
  std::vector<Eigen::Isometry3d> oracle_waypoints_;
  double clock_s_{0};
  double pending_s_{0};
  double next_frame_s_{0};
};

}  // namespace tissueguard::hw::sim

#pragma once
// One trial drawn from a scenario: the scenario gives ranges, the trial seed picks a value
// from each (sizes, material, grasp point, goal motion). Same scenario + seed -> same trial.
#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "tissueguard/hw/scenario.h"
#include "tissueguard/hw/sim/tet_mesh.h"
#include "tissueguard/hw/sim/tissue.h"

namespace tissueguard::hw::sim {

/// The material presets (docs/simulation.md says where the numbers come from).
struct MaterialPreset {
  hw::Interval youngs_modulus_pa, poisson_ratio, density_kg_m3, mass_damping_1_s,
      heterogeneity;
};
MaterialPreset material_preset(const std::string& name);  ///< throws ConfigError

/// splitmix64: decorrelates nearby seeds (trial 1, 2, 3 ...) into independent streams.
std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b = 0);

double draw(const hw::Interval& r, std::mt19937_64& rng);

/// The tissue of a trial (no grasp, no goal yet).
struct TissueInstance {
  SlabShape shape;
  Material material;
  Attachment attachment{Attachment::kEdge};
  SolverSettings solver;
};
TissueInstance draw_tissue(const hw::Scenario& sc, std::uint64_t seed);

/// The gripper's orientation when it takes hold: tool axis pointing down onto the top face.
Eigen::Matrix3d grasp_orientation();

/// A grasp point on the rest top face of `mesh` (the nearest top node to a point drawn from
/// the region, lifted by nothing: the gripper takes hold at the surface). `suboptimal` draws
/// from the near-fixed region / the very edges instead, where a transform is hard to reach.
Eigen::Vector3d draw_grasp_point(const hw::GraspScenario& g, const TissueInstance& t,
                                 const TetMesh& mesh, const std::vector<Eigen::Vector3d>& x,
                                 std::mt19937_64& rng);

/// A rigid goal transform of the gripper: translation [m] (scaled by min(L, 0.3)/0.15 when
/// relative_to_length) and a rotation about a random axis, both in the base frame.
struct GoalTransform {
  Eigen::Vector3d translation_m{Eigen::Vector3d::Zero()};
  Eigen::Matrix3d rotation{Eigen::Matrix3d::Identity()};
};
GoalTransform draw_goal_transform(const hw::MotionScenario& m, double length_m,
                                  std::mt19937_64& rng);

/// Applies the transform to a gripper pose: rotation about the gripper point, then translation.
Eigen::Isometry3d apply(const GoalTransform& a, const Eigen::Isometry3d& gripper);

/// The waypoints of a goal for one arm, from its initial gripper pose: one pose for a
/// transform goal; lift, carry, lay down for a fold.
std::vector<Eigen::Isometry3d> goal_waypoints(const hw::GoalScenario& g, bool left,
                                              const Eigen::Isometry3d& start, double length_m,
                                              std::mt19937_64& rng);

}  // namespace tissueguard::hw::sim

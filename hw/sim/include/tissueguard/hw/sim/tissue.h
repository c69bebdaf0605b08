#pragma once
// A soft-tissue sample simulated with Bullet 3.24's deformable FEM (implicit backward Euler,
// Neo-Hookean elasticity), lying on a table (the plane z = 0), attached to it (bottom glued or
// one end fixed), and held by up to two kinematic grippers. Bullet stays inside tissue.cpp.
//
// The fixes this needs in Bullet 3.24 (measured, see DESIGN.md and docs/simulation.md):
// every tetrahedron edge is added as a link (else the node tree rebuild can loop forever);
// btDeformableNeoHookeanForce with mu' = 4/3 mu, lambda' = lambda + 5/6 mu (its stable
// Neo-Hookean is otherwise about 25 % too soft); CG capped at a few iterations with a
// tolerance of 1e-6; the table is a penalty force, not a Bullet rigid contact.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tissueguard/hw/sim/tet_mesh.h"

namespace tissueguard::hw::sim {

struct Material {
  double youngs_modulus_pa{5000};  ///< E [Pa]
  double poisson_ratio{0.45};      ///< nu [-]
  double density_kg_m3{1000};      ///< rho [kg/m^3]
  double stiffness_damping{0.05};  ///< Rayleigh stiffness damping factor (Bullet's) [s]
  double mass_damping_1_s{8.0};    ///< mass-proportional damping [1/s]
  double heterogeneity{0.0};       ///< relative spread of per-element stiffness (lognormal sigma) [-]
  std::uint64_t seed{1};           ///< which heterogeneous field
};

struct SolverSettings {
  double dt_s{0.05};                 ///< FEM time step [s]
  int cg_iterations{15};             ///< conjugate-gradient cap per step
  double cg_tolerance{1e-6};         ///< relative CG tolerance
  double table_stiffness_1_s2{2e4};  ///< penalty per unit node mass and depth at 1000 kg/m^3 (scaled by 1000/rho) [1/s^2]
  double table_friction_1_s{40.0};   ///< viscous friction of nodes on the table [1/s]
  double table_z_m{0.0};             ///< table height [m]
  double gravity_m_s2{9.81};
  bool line_search{true};            ///< Newton with line search (no blow-ups; about as fast)
  double blowup_speed_m_s{2.0};      ///< a free node faster than this: redo the step in substeps
};

/// "bottom": every bottom node fixed (glued to the table); "edge": the end face x = +L/2 fixed;
/// "none": free on the table.
enum class Attachment { kBottom, kEdge, kNone };
Attachment parse_attachment(const std::string& s);  ///< throws ConfigError

class Tissue {
 public:
  Tissue(TetMesh mesh, Material material, Attachment attachment, SolverSettings solver);
  ~Tissue();
  Tissue(const Tissue&) = delete;
  Tissue& operator=(const Tissue&) = delete;

  const TetMesh& mesh() const { return mesh_; }
  const SolverSettings& solver() const { return solver_; }
  const Material& material() const { return material_; }

  /// Back to the rest shape at rest, grippers released, clock unchanged.
  void reset();

  /// Anchors the top-face nodes within radius_m of `point_m` (at least `min_nodes`, the
  /// nearest ones) to gripper `slot` (0 right, 1 left) whose pose is `gripper_pose`, and the
  /// node below each of them (the jaws pinch; meshes with more than 2 layers); the nodes then
  /// follow the gripper rigidly. Returns the anchored node indices (top nodes first).
  std::vector<int> grasp(int slot, const Eigen::Vector3d& point_m,
                         const Eigen::Isometry3d& gripper_pose, double radius_m = 0.01,
                         int min_nodes = 4);
  void release(int slot);
  bool grasped(int slot) const;
  const std::vector<int>& grasped_nodes(int slot) const;
  /// The gripper pose the anchored nodes reach at the end of the next step().
  void set_gripper(int slot, const Eigen::Isometry3d& pose);
  Eigen::Isometry3d gripper(int slot) const;

  /// One implicit step of solver().dt_s.
  void step();
  double time_s() const { return time_s_; }

  /// Node positions [m] as of the last step.
  const std::vector<Eigen::Vector3d>& positions() const { return x_; }
  /// Largest node speed [m/s] of the free nodes in the last step.
  double max_speed_m_s() const { return max_speed_; }
  /// Number of tetrahedra with non-positive volume now.
  int inverted_count() const;
  bool finite() const;

  /// Everything needed to come back to this instant (goal-making, retries).
  struct State {
    std::vector<Eigen::Vector3d> x, v;
    std::array<Eigen::Isometry3d, 2> gripper;
    std::array<std::vector<int>, 2> grasped;
    std::array<std::vector<Eigen::Vector3d>, 2> local;
    double time_s{0};
  };
  State save() const;
  void restore(const State& s);

  std::uint64_t steps_taken() const { return steps_; }
  /// Steps that had to be redone in substeps, and steps that blew up even so.
  std::uint64_t retried_steps() const { return retried_; }
  std::uint64_t failed_steps() const { return failed_; }
  /// No step blew up since the last reset() / restore().
  bool healthy() const { return failed_since_reset_ == 0 && finite(); }
  /// The mesh broke down (kTearAfterFailedSteps steps in a row blew up even in substeps):
  /// the tissue is treated as torn and no longer integrated, so the grippers move alone.
  /// A broken mesh costs Bullet seconds per step and never recovers; a real tissue
  /// twisted that far has torn. Cleared by reset() / restore().
  bool torn() const { return torn_; }
  static constexpr int kTearAfterFailedSteps = 3;

 private:
  struct Bullet;
  void apply_fixed_masses();
  void pull();
  bool step_once(double dt, const std::array<Eigen::Isometry3d, 2>& from, double s0, double s1);
  TetMesh mesh_;
  Material material_;
  Attachment attachment_;
  SolverSettings solver_;
  std::unique_ptr<Bullet> bt_;
  std::vector<double> mass_kg_;
  std::vector<char> fixed_;
  std::vector<Eigen::Vector3d> x_;
  std::array<std::vector<int>, 2> grasped_;
  std::array<std::vector<Eigen::Vector3d>, 2> local_;  ///< node offsets in the gripper frame
  std::array<Eigen::Isometry3d, 2> gripper_{Eigen::Isometry3d::Identity(),
                                            Eigen::Isometry3d::Identity()};
  std::array<Eigen::Isometry3d, 2> target_{Eigen::Isometry3d::Identity(),
                                           Eigen::Isometry3d::Identity()};
  double time_s_{0};
  double max_speed_{0};
  std::uint64_t steps_{0};
  std::uint64_t retried_{0};
  std::uint64_t failed_{0};
  std::uint64_t failed_since_reset_{0};
  int failed_in_a_row_{0};
  bool torn_{false};
};

}  // namespace tissueguard::hw::sim

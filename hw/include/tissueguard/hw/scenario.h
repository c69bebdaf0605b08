#pragma once
// A scenario file (config/scenarios/*.yaml) describes a family of simulated trials: the
// tissue (shape, size, material, attachment), the grasp, the goal motion, the arm limits and
// the camera. Sizes and materials are ranges: a trial seed draws one instance (see
// hw/sim/trial.h). These are the simulated backend's typed options; app/config reads the
// file strictly (every key checked, errors name file:line:key).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace tissueguard::hw {

/// A closed interval [min, max]; written `x` (fixed) or `[min, max]` in YAML.
struct Interval {
  double min{0};
  double max{0};
  Interval() = default;
  Interval(double v) : min(v), max(v) {}  // NOLINT: a fixed value is an interval
  Interval(double lo, double hi) : min(lo), max(hi) {}
};

struct TissueScenario {
  std::string shape{"box"};          ///< box | tapered | irregular | dome
  Interval length_m{0.10, 0.20};     ///< along x [m]
  Interval width_m{0.075, 0.13};     ///< along y [m]
  Interval thickness_m{0.02, 0.03};  ///< along z [m] (dome: centre height)
  Interval taper{1.0};               ///< tapered: far-end width over near-end width [-]
  Interval irregularity{0.0};        ///< irregular: outline bump amplitude [-]
  double rim_fraction{0.25};         ///< dome: rim thickness over centre height [-]
  std::vector<double> grid{12, 8, 3};///< mesh nodes along x, y, z
  std::string attachment{"edge"};    ///< bottom | edge (x = +L/2 end fixed) | none
};

struct MaterialScenario {
  std::string preset{"5kpa"};      ///< 1kpa | 5kpa | 10kpa | chicken | bovine | custom
  // Overrides of the preset (absent: the preset's value). Units: Pa, -, kg/m^3, 1/s, -.
  Interval youngs_modulus_pa{-1};
  Interval poisson_ratio{-1};
  Interval density_kg_m3{-1};
  Interval mass_damping_1_s{-1};
  Interval heterogeneity{-1};
};

/// The FEM solver and the settling rule.
struct SolverScenario {
  double dt_s{0.05};
  int cg_iterations{30};
  bool line_search{true};          ///< Newton with line search (Bullet blows up without it)
  double cg_tolerance{1e-6};
  double table_stiffness_1_s2{2e4};
  double table_friction_1_s{40};
  double settle_speed_m_s{0.001};  ///< settled when every free node is slower [m/s]
  double max_settle_s{5.0};        ///< give up settling after this much sim time [s]
  double path_step_m{0.004};       ///< gripper path resolution: at most this per FEM step [m]
  double path_step_rad{0.03};      ///< ... and this much rotation per FEM step [rad]
  int min_path_steps{8};           ///< a move takes at least this many FEM steps
};

/// Where the gripper takes hold: a region of the top face in fractions of the half-sizes
/// (x: -1 = the x = -L/2 end, +1 = the x = +L/2 end; y likewise across the width).
struct GraspScenario {
  std::string mode{"top_region"};       ///< top_region | suboptimal
  Interval region_x{-0.8, -0.4};        ///< fraction of L/2 [-]
  Interval region_y{-0.8, 0.8};         ///< fraction of W/2 [-]
  double radius_m{0.01};                ///< anchor top nodes within this radius [m]
  int min_nodes{4};                     ///< anchor at least this many (the nearest) [-]
};

/// One arm's goal motion, as a rigid transform of its gripper from the initial state.
struct MotionScenario {
  Interval translation_x_m{-0.06, 0.06};  ///< [m]
  Interval translation_y_m{0.0, 0.06};
  Interval translation_z_m{0.0, 0.06};
  Interval rotation_rad{0.0, 0.35};       ///< angle about a random axis [rad]
  bool relative_to_length{true};          ///< scale translations by min(L, 0.3)/0.15 [-]
};

struct GoalScenario {
  std::string kind{"transform"};  ///< transform | fold | bimanual
  MotionScenario motion;          ///< transform, and the right arm of bimanual
  MotionScenario left_motion;     ///< bimanual: the left arm
  GraspScenario left_grasp;       ///< bimanual: where the left arm takes hold
  /// transform only: where the grasp that *made* the goal took hold, when it is not the
  /// trial's own grasp. The goal shape is then made by holding the tissue there; the arm
  /// takes hold where `grasp` says, from where that shape may not be reachable (the
  /// paper's sub-optimal grasping point). Unset: the goal is made by the trial's grasp.
  std::optional<GraspScenario> made_with_grasp;
  // fold: lift the grasp, carry it towards +x, and lay it down.
  Interval fold_lift_m{0.04, 0.06};    ///< lift height above the start [m]
  Interval fold_carry_x_m{0.05, 0.08}; ///< carried this far towards +x [m]
  Interval fold_place_z_m{0.03, 0.045};///< laid down at this height above the start [m]
  Interval fold_turn_rad{0.0, 0.5};    ///< the gripper turns this much about -y while carrying [rad]
};

struct ArmScenario {
  std::vector<double> workspace_min_m{-0.15, -0.15, -0.02};  ///< base frame box [m]
  std::vector<double> workspace_max_m{0.15, 0.15, 0.20};
  double max_step_translation_m{0.03};  ///< a servo goal further away is refused [m]
  double max_step_rotation_rad{0.5236}; ///< [rad]
  double max_speed_m_s{0.05};           ///< gripper speed [m/s]
  double max_rate_rad_s{0.5};           ///< gripper angular speed [rad/s]
};

struct CameraScenario {
  std::vector<double> position_m{0.17, -0.20, 0.20};  ///< camera centre, base frame [m]
  std::vector<double> target_m{0.0, 0.0, 0.01};       ///< look-at point [m]
  int width_px{160};
  int height_px{120};
  double fov_y_deg{58.0};  ///< vertical field of view (D405: 58 deg) [deg]
  double min_range_m{0.07};///< D405 minimum range [m]
  double max_range_m{0.6};
  std::string method{"raycast"};  ///< raycast | osmesa
};

struct Scenario {
  std::string source_file;
  std::string name;         ///< short name, e.g. "default"
  long id{0};               ///< scenario id written into dataset records
  std::string description;
  TissueScenario tissue;
  MaterialScenario material;
  SolverScenario solver;
  GraspScenario grasp;
  GoalScenario goal;
  ArmScenario arm;
  CameraScenario camera;
  bool bimanual() const { return goal.kind == "bimanual"; }
};

}  // namespace tissueguard::hw

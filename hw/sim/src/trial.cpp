#include "tissueguard/hw/sim/trial.h"

#include <algorithm>
#include <cmath>

#include "tissueguard/core/error.h"

namespace tissueguard::hw::sim {

MaterialPreset material_preset(const std::string& name) {
  // Training families: E of the reference's three box families (1, 5, 10 kPa), its Poisson
  // ratio 0.3 and density 100 kg/m^3 (its soft-body URDFs). The low density keeps the
  // self-weight strain rho g L / E small, as in the reference's data.
  if (name == "1kpa") return {{1000}, {0.3}, {100}, {8}, {0}};
  if (name == "5kpa") return {{5000}, {0.3}, {100}, {8}, {0}};
  if (name == "10kpa") return {{10000}, {0.3}, {100}, {8}, {0}};
  // Out of distribution. Ex vivo muscle: density ~1060 kg/m^3, nearly incompressible
  // (nu 0.45 here; 0.49 makes the linear solve stiff). Moduli of ex vivo muscle reported in
  // the literature span about 1-100 kPa with the method and strain rate; we do not fit any
  // measurement but bracket the training range: chicken-like below it (softer, floppy under
  // its own real weight), bovine-like above it and heterogeneous (lognormal element
  // stiffness with sigma 0.5: factors ~0.6-1.6 around the mean).
  if (name == "chicken") return {{600, 900}, {0.45}, {1060}, {8}, {0.15}};
  if (name == "bovine") return {{15000, 25000}, {0.45}, {1060}, {8}, {0.5}};
  if (name == "custom") return {{5000}, {0.3}, {100}, {8}, {0}};
  throw ConfigError("unknown material preset '" + name + "'");
}

std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = a + 0x9E3779B97F4A7C15ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double draw(const hw::Interval& r, std::mt19937_64& rng) {
  if (r.max <= r.min) return r.min;
  // Not std::uniform_real_distribution: its algorithm is unspecified across standard
  // libraries, and datasets must be reproducible.
  const double u = static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
  return r.min + u * (r.max - r.min);
}

TissueInstance draw_tissue(const hw::Scenario& sc, std::uint64_t seed) {
  std::mt19937_64 rng(mix_seed(seed, 1));
  TissueInstance t;
  const auto& ts = sc.tissue;
  t.shape.kind = ts.shape;
  t.shape.length_m = draw(ts.length_m, rng);
  t.shape.width_m = draw(ts.width_m, rng);
  t.shape.thickness_m = draw(ts.thickness_m, rng);
  t.shape.taper = draw(ts.taper, rng);
  t.shape.irregularity = draw(ts.irregularity, rng);
  t.shape.rim_fraction = ts.rim_fraction;
  t.shape.nx = static_cast<int>(ts.grid[0]);
  t.shape.ny = static_cast<int>(ts.grid[1]);
  t.shape.nz = static_cast<int>(ts.grid[2]);
  t.shape.outline_seed = rng();
  t.attachment = parse_attachment(ts.attachment);

  const MaterialPreset p = material_preset(sc.material.preset);
  auto pick = [&rng](const hw::Interval& over, const hw::Interval& preset) {
    return draw(over.min >= 0 ? over : preset, rng);
  };
  t.material.youngs_modulus_pa = pick(sc.material.youngs_modulus_pa, p.youngs_modulus_pa);
  t.material.poisson_ratio = pick(sc.material.poisson_ratio, p.poisson_ratio);
  t.material.density_kg_m3 = pick(sc.material.density_kg_m3, p.density_kg_m3);
  t.material.mass_damping_1_s = pick(sc.material.mass_damping_1_s, p.mass_damping_1_s);
  t.material.heterogeneity = pick(sc.material.heterogeneity, p.heterogeneity);
  t.material.stiffness_damping = 0.0;  // mass damping + backward Euler settle fast enough
  t.material.seed = rng();

  const auto& so = sc.solver;
  t.solver.dt_s = so.dt_s;
  t.solver.cg_iterations = so.cg_iterations;
  t.solver.cg_tolerance = so.cg_tolerance;
  t.solver.line_search = so.line_search;
  t.solver.table_stiffness_1_s2 = so.table_stiffness_1_s2;
  t.solver.table_friction_1_s = so.table_friction_1_s;
  return t;
}

Eigen::Matrix3d grasp_orientation() {
  // Tool z axis down (-z of the base), tool x along the base x.
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  return r;
}

Eigen::Vector3d draw_grasp_point(const hw::GraspScenario& g, const TissueInstance& t,
                                 const TetMesh& mesh, const std::vector<Eigen::Vector3d>& x,
                                 std::mt19937_64& rng) {
  const double hl = t.shape.length_m / 2, hw = t.shape.width_m / 2;
  double fx = draw(g.region_x, rng), fy = draw(g.region_y, rng);
  if (g.mode == "suboptimal") {
    // Poor grasps: close to the fixed end (little leverage over the free part) or on the
    // very side edge (the tissue twists away from the gripper).
    if ((rng() & 1u) == 0u) {
      fx = 0.55 + 0.3 * draw(hw::Interval(0, 1), rng);
    } else {
      fy = ((rng() & 1u) ? 1.0 : -1.0) * (0.9 + 0.1 * draw(hw::Interval(0, 1), rng));
    }
  }
  const Eigen::Vector2d want(fx * hl, fy * hw);
  double best = 1e9;
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (int i : mesh.top_nodes) {
    const double d = (x[i].head<2>() - want).norm();
    if (d < best) {
      best = d;
      out = x[i];
    }
  }
  return out;
}

GoalTransform draw_goal_transform(const hw::MotionScenario& m, double length_m,
                                  std::mt19937_64& rng) {
  GoalTransform a;
  const double s = m.relative_to_length ? std::min(length_m, 0.3) / 0.15 : 1.0;
  a.translation_m = Eigen::Vector3d(draw(m.translation_x_m, rng), draw(m.translation_y_m, rng),
                                    draw(m.translation_z_m, rng)) * s;
  const double angle = draw(m.rotation_rad, rng);
  // Uniform axis on the sphere from two uniform numbers.
  const double z = 2 * draw(hw::Interval(0, 1), rng) - 1;
  const double phi = 2 * M_PI * draw(hw::Interval(0, 1), rng);
  const double r = std::sqrt(std::max(0.0, 1 - z * z));
  const Eigen::Vector3d axis(r * std::cos(phi), r * std::sin(phi), z);
  a.rotation = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  return a;
}

Eigen::Isometry3d apply(const GoalTransform& a, const Eigen::Isometry3d& gripper) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = a.rotation * gripper.rotation();
  out.translation() = gripper.translation() + a.translation_m;
  return out;
}

std::vector<Eigen::Isometry3d> goal_waypoints(const hw::GoalScenario& g, bool left,
                                              const Eigen::Isometry3d& start, double length_m,
                                              std::mt19937_64& rng) {
  std::vector<Eigen::Isometry3d> w;
  if (g.kind == "fold") {
    const double lift = draw(g.fold_lift_m, rng);
    const double carry = draw(g.fold_carry_x_m, rng);
    const double place = draw(g.fold_place_z_m, rng);
    Eigen::Isometry3d p = start;
    p.translation().z() += lift;
    w.push_back(p);
    // Carry over the tissue, turning the gripper with the flap (a fold turns the grasped
    // end over about the y axis).
    const double turn = draw(g.fold_turn_rad, rng);
    p.translation().x() += carry;
    p.linear() = Eigen::AngleAxisd(-turn, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                 start.rotation();
    w.push_back(p);
    p.translation().z() = start.translation().z() + place;
    w.push_back(p);
    return w;
  }
  const auto& m = left ? g.left_motion : g.motion;
  w.push_back(apply(draw_goal_transform(m, length_m, rng), start));
  return w;
}

}  // namespace tissueguard::hw::sim

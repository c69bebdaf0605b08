// Physics sanity of the Bullet FEM tissue: mesh, attachment, grasp, lift, robustness, settling.
#include <doctest/doctest.h>

#include <cmath>

#include "tissueguard/config/scenario.h"
#include "tissueguard/hw/sim/gripper_motion.h"
#include "tissueguard/hw/sim/sample_generator.h"
#include "tissueguard/hw/sim/tissue.h"
#include "tissueguard/hw/sim/trial.h"

using namespace tissueguard::hw::sim;

namespace {

SlabShape slab() {
  SlabShape s;
  s.length_m = 0.15;
  s.width_m = 0.10;
  s.thickness_m = 0.025;
  return s;
}

Material material(double e_pa) {
  Material m;
  m.youngs_modulus_pa = e_pa;
  m.poisson_ratio = 0.3;
  m.density_kg_m3 = 100;
  m.stiffness_damping = 0;
  return m;
}

SolverSettings solver() {
  SolverSettings s;
  s.cg_iterations = 30;
  return s;
}

Eigen::Isometry3d gripper_at(const Eigen::Vector3d& p) {
  Eigen::Isometry3d g = Eigen::Isometry3d::Identity();
  g.linear() = grasp_orientation();
  g.translation() = p;
  return g;
}

// Moves gripper 0 from its pose to `to` with the shared motion code, then settles.
bool move_and_settle(Tissue& t, const Eigen::Isometry3d& to) {
  GripperMotion m(t.gripper(0), to, MotionLimits{0.004, 0.03, 8});
  while (!m.done()) {
    t.set_gripper(0, m.next());
    t.step();
  }
  return settle(t, 1e-3, 5.0);
}

}  // namespace

TEST_CASE("the box mesh has the expected elements, volume and a closed outward surface") {
  const TetMesh m = make_tet_mesh(slab());
  // 12 x 8 x 3 nodes: 11 x 7 x 2 cells of 6 tetrahedra each.
  CHECK(m.nodes.size() == 288);
  CHECK(m.tets.size() == 11 * 7 * 2 * 6);
  // Each cell face on the boundary is two triangles: 2 * 2 * (11*7 + 11*2 + 7*2) = 452.
  CHECK(m.surface.size() == 452);
  CHECK(m.volume_m3() == doctest::Approx(0.15 * 0.10 * 0.025).epsilon(1e-9));
  for (const auto& t : m.tets) REQUIRE(TetMesh::signed_volume(t, m.nodes) > 0);
  // Outward orientation: the divergence theorem gives the volume from the surface alone,
  // V = sum over triangles of (a . (b x c)) / 6; it is negative if the faces point inward.
  double v = 0;
  for (const auto& f : m.surface) v += m.nodes[f[0]].dot(m.nodes[f[1]].cross(m.nodes[f[2]])) / 6;
  CHECK(v == doctest::Approx(m.volume_m3()).epsilon(1e-9));
  CHECK(m.top_nodes.size() == 96);
  CHECK(m.edge_nodes.size() == 24);
}

TEST_CASE("the other outlines give valid meshes: tapered, irregular and dome") {
  for (const char* kind : {"tapered", "irregular", "dome"}) {
    SlabShape s = slab();
    s.kind = kind;
    s.taper = 0.5;
    s.irregularity = 0.2;
    s.thickness_m = 0.04;
    const TetMesh m = make_tet_mesh(s);
    CAPTURE(kind);
    for (const auto& t : m.tets) REQUIRE(TetMesh::signed_volume(t, m.nodes) > 0);
    // Tapered and dome fit in the bounding box; irregular bumps reach out by up to 20 %.
    CHECK(m.volume_m3() < (std::string(kind) == "irregular" ? 1.2 : 1.0) * 0.15 * 0.10 * 0.04);
    CHECK(m.volume_m3() > 0.2 * 0.15 * 0.10 * 0.04);
  }
}

TEST_CASE("a slab at rest under gravity stays on the table and comes to rest") {
  Tissue t(make_tet_mesh(slab()), material(5000), Attachment::kNone, solver());
  CHECK(settle(t, 1e-3, 5.0));
  // Penalty table, per unit node mass k = 2e4 * 1000 / rho = 2e5 at 100 kg/m^3: a bottom node
  // carries its column, about 4x its own lumped mass with 3 layers, so it sinks about
  // 4 g / k = 4 * 9.81 / 2e5 ~ 0.2 mm; never above the table, never 3 mm below.
  for (int i : t.mesh().bottom_nodes) {
    CHECK(t.positions()[i].z() < 0.0);
    CHECK(t.positions()[i].z() > -3e-3);
  }
  CHECK(t.inverted_count() == 0);
}

TEST_CASE("fixed nodes stay put while the free end is lifted and the gripper nodes track it") {
  Tissue t(make_tet_mesh(slab()), material(5000), Attachment::kEdge, solver());
  settle(t, 1e-3, 5.0);
  const auto rest = t.positions();
  const Eigen::Vector3d gp(-0.045, 0.0, 0.025);
  const auto held = t.grasp(0, gp, gripper_at(gp));
  REQUIRE(held.size() >= 4);
  Eigen::Isometry3d to = gripper_at(gp + Eigen::Vector3d(0.01, 0.0, 0.04));
  to.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix() * to.linear();
  REQUIRE(move_and_settle(t, to));
  for (int i : t.mesh().edge_nodes) CHECK((t.positions()[i] - t.mesh().nodes[i]).norm() < 1e-12);
  // Held nodes are rigidly attached to the gripper: x = T_to * T_start^-1 * x_rest.
  const Eigen::Isometry3d rel = to * gripper_at(gp).inverse();
  for (int i : held) CHECK((t.positions()[i] - rel * rest[i]).norm() < 1e-9);
  CHECK(t.inverted_count() == 0);
}

TEST_CASE("a lift raises the tissue near the grasp more than far from it") {
  Tissue t(make_tet_mesh(slab()), material(5000), Attachment::kEdge, solver());
  settle(t, 1e-3, 5.0);
  const auto rest = t.positions();
  const Eigen::Vector3d gp(-0.05, 0.0, 0.025);
  const auto held = t.grasp(0, gp, gripper_at(gp));
  REQUIRE(move_and_settle(t, gripper_at(gp + Eigen::Vector3d(0, 0, 0.04))));
  double near_rise = 0, far_rise = 0;
  int near_n = 0, far_n = 0;
  for (int i : t.mesh().top_nodes) {
    if (std::find(held.begin(), held.end(), i) != held.end()) continue;
    const double d = (rest[i] - gp).head<2>().norm();
    const double rise = t.positions()[i].z() - rest[i].z();
    if (d < 0.025) near_rise += rise, ++near_n;
    if (rest[i].x() > 0.05) far_rise += rise, ++far_n;
  }
  near_rise /= near_n;
  far_rise /= far_n;
  // A 4 cm lift: the neighbourhood (within 2.5 cm) follows by well over a centimetre; near the
  // fixed end (x > 5 cm of a 7.5 cm half-length) the tissue barely moves.
  CHECK(near_rise > 0.015);
  CHECK(far_rise < 0.5 * near_rise);
  CHECK(far_rise > -0.002);
}

TEST_CASE("nothing explodes at the extremes of the reference's action ranges") {
  auto sc = tissueguard::config::load_scenario(std::string(TG_SOURCE_DIR) +
                                               "/config/scenarios/default.yaml");
  // The corners of the default ranges for the longest slab (L = 0.2 m: scale 0.2/0.15).
  const double s = 0.2 / 0.15;
  const double tx = sc.goal.motion.translation_x_m.max * s;
  const double ty = sc.goal.motion.translation_y_m.max * s;
  const double tz = sc.goal.motion.translation_z_m.max * s;
  const double rot = sc.goal.motion.rotation_rad.max;
  for (double E : {1000.0, 10000.0})
    for (int corner = 0; corner < 4; ++corner) {
      SlabShape sh = slab();
      sh.length_m = 0.2;
      sh.width_m = 0.13;
      sh.thickness_m = 0.02;
      Tissue t(make_tet_mesh(sh), material(E), Attachment::kEdge, solver());
      settle(t, 1e-3, 5.0);
      const Eigen::Vector3d gp(-0.08, 0.04, 0.02);
      t.grasp(0, gp, gripper_at(gp));
      GoalTransform a;
      a.translation_m = Eigen::Vector3d((corner & 1) ? tx : -tx, (corner & 2) ? ty : 0.0, tz);
      a.rotation = Eigen::AngleAxisd(rot, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
      CAPTURE(E);
      CAPTURE(corner);
      move_and_settle(t, apply(a, gripper_at(gp)));
      CHECK(t.finite());
      CHECK(t.inverted_count() == 0);
      double zmax = -1;
      for (const auto& p : t.positions()) zmax = std::max(zmax, p.z());
      // Nothing flew away: no node above the gripper's height plus the slab's length.
      CHECK(zmax < gp.z() + tz + 0.2);
    }
}

TEST_CASE("settling ends and the settled state then stays put") {
  Tissue t(make_tet_mesh(slab()), material(1000), Attachment::kEdge, solver());
  settle(t, 1e-3, 5.0);
  const Eigen::Vector3d gp(-0.05, 0.02, 0.025);
  t.grasp(0, gp, gripper_at(gp));
  REQUIRE(move_and_settle(t, gripper_at(gp + Eigen::Vector3d(0.03, 0.02, 0.05))));
  const auto settled = t.positions();
  for (int i = 0; i < 20; ++i) t.step();
  double drift = 0;
  for (std::size_t i = 0; i < settled.size(); ++i)
    drift = std::max(drift, (t.positions()[i] - settled[i]).norm());
  // Settled means every node slower than 1 mm/s; one more second may creep < 1 mm.
  CHECK(drift < 1e-3);
}

TEST_CASE("a stiffer tissue deforms less under the same lift") {
  // Same lift, E = 1 kPa vs 10 kPa with the real density of muscle, so gravity matters: the
  // softer slab sags more between the grasp and the fixed end.
  auto sag = [](double E) {
    Material m = material(E);
    m.density_kg_m3 = 1060;
    Tissue t(make_tet_mesh(slab()), m, Attachment::kEdge, solver());
    settle(t, 1e-3, 5.0);
    const Eigen::Vector3d gp(-0.07, 0.0, 0.025);
    t.grasp(0, gp, gripper_at(gp));
    move_and_settle(t, gripper_at(gp + Eigen::Vector3d(0, 0, 0.05)));
    double mid = 0;
    int n = 0;
    for (int i : t.mesh().top_nodes)
      if (std::abs(t.mesh().nodes[i].x()) < 0.01) mid += t.positions()[i].z(), ++n;
    return mid / n;
  };
  CHECK(sag(10000) > sag(1000) + 0.001);
}

TEST_CASE("light tissue pushed together does not sink into the table") {
  // The training density (100 kg/m^3): compressing the slab towards its fixed end presses it
  // down with its elastic forces, far more than its weight. With a penalty per unit mass only
  // (k = 2e4 /s^2 at 100 kg/m^3) this case sank 14 mm; per unit volume it stays within 3 mm.
  Tissue t(make_tet_mesh(slab()), material(5000), Attachment::kEdge, solver());
  settle(t, 1e-3, 5.0);
  const Eigen::Vector3d gp(-0.05, 0.0, 0.025);
  t.grasp(0, gp, gripper_at(gp));
  Eigen::Isometry3d to = gripper_at(gp + Eigen::Vector3d(0.04, 0.0, 0.0));
  to.linear() = Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()).toRotationMatrix() * to.linear();
  move_and_settle(t, to);
  double zmin = 1;
  for (const auto& p : t.positions()) zmin = std::min(zmin, p.z());
  CHECK(zmin > -0.004);
  CHECK(t.healthy());
}

TEST_CASE("a mesh that keeps blowing up is declared torn, then costs nothing and stays put") {
  Tissue t(make_tet_mesh(slab()), material(1000), Attachment::kEdge, solver());
  settle(t, 1e-3, 5.0);
  const Eigen::Vector3d gp(-0.05, 0.0, 0.025);
  t.grasp(0, gp, gripper_at(gp));
  // Violent twists and throws, far beyond any servo step: the mesh inverts and Bullet's
  // Newton steps blow up even in 16 substeps.
  for (int k = 0; k < 60 && !t.torn(); ++k) {
    Eigen::Isometry3d g = gripper_at(gp + Eigen::Vector3d(0.0, 0.0, (k % 2) ? 0.15 : -0.02));
    g.linear() = Eigen::AngleAxisd(2.8 * (k + 1), Eigen::Vector3d::UnitX()).toRotationMatrix() * g.linear();
    t.set_gripper(0, g);
    t.step();
  }
  REQUIRE(t.torn());
  CHECK(t.failed_steps() >= static_cast<std::uint64_t>(Tissue::kTearAfterFailedSteps));
  CHECK_FALSE(t.healthy());
  const auto frozen = t.positions();
  const auto steps = t.steps_taken();
  t.set_gripper(0, gripper_at(gp));
  for (int k = 0; k < 100; ++k) t.step();
  CHECK(t.steps_taken() == steps + 100);
  CHECK(t.max_speed_m_s() == 0.0);
  for (std::size_t i = 0; i < frozen.size(); ++i) CHECK((t.positions()[i] - frozen[i]).norm() == 0.0);
  t.reset();
  CHECK_FALSE(t.torn());
  CHECK(t.healthy());
}

// Bullet's inline containers trip -Wmaybe-uninitialized when inlined here (false positives in
// btAlignedObjectArray / btReducedVector); the project's own code is checked everywhere else.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include "tissueguard/hw/sim/tissue.h"

#include <BulletSoftBody/btDeformableBodySolver.h>
#include <BulletSoftBody/btDeformableGravityForce.h>
#include <BulletSoftBody/btDeformableLagrangianForce.h>
#include <BulletSoftBody/btDeformableMultiBodyConstraintSolver.h>
#include <BulletSoftBody/btDeformableMultiBodyDynamicsWorld.h>
#include <BulletSoftBody/btDeformableNeoHookeanForce.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "tissueguard/core/error.h"

namespace tissueguard::hw::sim {

Attachment parse_attachment(const std::string& s) {
  if (s == "bottom") return Attachment::kBottom;
  if (s == "edge") return Attachment::kEdge;
  if (s == "none") return Attachment::kNone;
  throw ConfigError("tissue attachment '" + s + "' is not one of: bottom, edge, none");
}

namespace {

btVector3 bt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }
Eigen::Vector3d eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

// The table as a penalty force (Bullet's rigid contact with the table explodes or sticks),
// plus mass-proportional damping (Bullet's `drag` is discarded by the implicit solve).
// Per unit node mass m: f = m k (z0 - z) e_z - m c_t v_t when the node is below the table,
// and -m c_m v everywhere. The Jacobians go into the implicit solve so that a stiff k is fine.
class TableAndDampingForce : public btDeformableLagrangianForce {
 public:
  TableAndDampingForce(double z0, double k, double ct, double cm)
      : z0_(z0), k_(k), ct_(ct), cm_(cm) {}

  void addScaledForces(btScalar scale, TVStack& force) override {
    addScaledElastic(scale, force);
    addScaledDampingForce(scale, force);
  }
  void addScaledExplicitForce(btScalar scale, TVStack& force) override {
    addScaledElastic(scale, force);
  }
  void addScaledDampingForce(btScalar scale, TVStack& force) override {
    for_each_node([&](btSoftBody::Node& n, double m) {
      btVector3 f = -cm_ * m * n.m_v;
      if (below(n)) {
        btVector3 vt(n.m_v.x(), n.m_v.y(), 0);
        f -= ct_ * m * vt;
      }
      force[n.index] += scale * f;
    });
  }
  void addScaledElasticForceDifferential(btScalar scale, const TVStack& dx, TVStack& df) override {
    for_each_node([&](btSoftBody::Node& n, double m) {
      if (below(n)) df[n.index] += btVector3(0, 0, -scale * k_ * m * dx[n.index].z());
    });
  }
  void addScaledDampingForceDifferential(btScalar scale, const TVStack& dv, TVStack& df) override {
    for_each_node([&](btSoftBody::Node& n, double m) {
      const btVector3& d = dv[n.index];
      btVector3 g = -cm_ * m * d;
      if (below(n)) g -= ct_ * m * btVector3(d.x(), d.y(), 0);
      df[n.index] += scale * g;
    });
  }
  void buildDampingForceDifferentialDiagonal(btScalar scale, TVStack& diagA) override {
    for_each_node([&](btSoftBody::Node& n, double m) {
      const double c = -(cm_ + (below(n) ? ct_ : 0)) * m;
      diagA[n.index] += btVector3(scale * c, scale * c, scale * -cm_ * m);
    });
  }
  btDeformableLagrangianForceType getForceType() override {
    // Not gravity (the implicit objective treats that type specially) and not picking.
    return BT_MASSSPRING_FORCE;
  }
  double totalEnergy(btScalar) override {
    double e = 0;
    for_each_node([&](btSoftBody::Node& n, double m) {
      const double d = z0_ - n.m_q.z();
      if (d > 0) e += 0.5 * k_ * m * d * d;
    });
    return e;
  }

 private:
  bool below(const btSoftBody::Node& n) const { return n.m_q.z() < z0_; }
  void addScaledElastic(btScalar scale, TVStack& force) {
    for_each_node([&](btSoftBody::Node& n, double m) {
      const double d = z0_ - n.m_q.z();
      if (d > 0) force[n.index] += btVector3(0, 0, scale * k_ * m * d);
    });
  }
  template <typename F>
  void for_each_node(F&& f) {
    for (int i = 0; i < m_softBodies.size(); ++i) {
      btSoftBody* psb = m_softBodies[i];
      for (int j = 0; j < psb->m_nodes.size(); ++j) {
        btSoftBody::Node& n = psb->m_nodes[j];
        if (n.m_im == 0) continue;
        f(n, 1.0 / n.m_im);
      }
    }
  }
  double z0_, k_, ct_, cm_;
};

// btDeformableBodySolver's CG defaults to 300 iterations and a tolerance it never reaches
// on these meshes, so it always runs all 300; cap it.
class CappedDeformableSolver : public btDeformableBodySolver {
 public:
  CappedDeformableSolver(int iterations, double tolerance) {
    m_cg.m_maxIterations = iterations;
    m_cg.setTolerance(tolerance);
    m_cr.m_maxIterations = iterations;
    m_cr.setTolerance(tolerance);
  }
};

}  // namespace

struct Tissue::Bullet {
  btSoftBodyRigidBodyCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  CappedDeformableSolver body_solver;
  btDeformableMultiBodyConstraintSolver constraint_solver;
  std::unique_ptr<btDeformableMultiBodyDynamicsWorld> world;
  btSoftBody* body{nullptr};
  std::unique_ptr<btDeformableGravityForce> gravity;
  std::unique_ptr<btDeformableNeoHookeanForce> elastic;
  std::unique_ptr<TableAndDampingForce> table;

  Bullet(int iters, double tol) : body_solver(iters, tol) {
    constraint_solver.setDeformableSolver(&body_solver);
    world = std::make_unique<btDeformableMultiBodyDynamicsWorld>(
        &dispatcher, &broadphase, &constraint_solver, &config, &body_solver);
  }
  ~Bullet() {
    if (body) {
      world->removeSoftBody(body);
      delete body;
    }
    world.reset();
  }
};

Tissue::Tissue(TetMesh mesh, Material material, Attachment attachment, SolverSettings solver)
    : mesh_(std::move(mesh)), material_(material), attachment_(attachment), solver_(solver) {
  if (!(material_.youngs_modulus_pa > 0) || !(material_.poisson_ratio > 0 && material_.poisson_ratio < 0.5) ||
      !(material_.density_kg_m3 > 0))
    throw ConfigError("tissue material: need E > 0, 0 < nu < 0.5 and density > 0");
  bt_ = std::make_unique<Bullet>(solver_.cg_iterations, solver_.cg_tolerance);
  auto& w = *bt_->world;
  const btVector3 g(0, 0, -solver_.gravity_m_s2);
  w.setGravity(g);
  w.getWorldInfo().m_gravity = g;
  w.getWorldInfo().m_sparsesdf.Initialize();

  const int n = static_cast<int>(mesh_.nodes.size());
  std::vector<btVector3> pos(n);
  for (int i = 0; i < n; ++i) pos[i] = bt(mesh_.nodes[i]);
  auto* psb = new btSoftBody(&w.getWorldInfo(), n, pos.data(), nullptr);
  bt_->body = psb;
  // Every tetrahedron edge as a link: without links Bullet's node-tree rebuild can loop.
  for (const auto& e : mesh_.edges) psb->appendLink(e[0], e[1], nullptr, false);
  for (const auto& t : mesh_.tets) psb->appendTetra(t[0], t[1], t[2], t[3]);
  psb->initializeDmInverse();
  psb->m_tetraScratches.resize(psb->m_tetras.size());
  psb->m_tetraScratchesTn.resize(psb->m_tetras.size());

  // Heterogeneous stiffness: Bullet's elastic forces weight each element by its measure (its
  // rest volume) and nothing else uses it, so scaling it scales that element's stiffness.
  if (material_.heterogeneity > 0) {
    std::mt19937_64 rng(material_.seed);
    std::normal_distribution<double> nd(0, material_.heterogeneity);
    // Smooth field: a few random Fourier modes over the sample, lognormal.
    double kx[4], ky[4], ph[4], a[4];
    std::uniform_real_distribution<double> u(0, 1);
    for (int m = 0; m < 4; ++m) {
      kx[m] = 2 * M_PI * (1 + 2 * u(rng)) / 0.15;
      ky[m] = 2 * M_PI * (1 + 2 * u(rng)) / 0.10;
      ph[m] = 2 * M_PI * u(rng);
      a[m] = nd(rng);
    }
    for (int t = 0; t < psb->m_tetras.size(); ++t) {
      const auto& tt = mesh_.tets[t];
      Eigen::Vector3d c = (mesh_.nodes[tt[0]] + mesh_.nodes[tt[1]] + mesh_.nodes[tt[2]] +
                           mesh_.nodes[tt[3]]) / 4;
      double s = 0;
      for (int m = 0; m < 4; ++m) s += a[m] * std::sin(kx[m] * c.x() + ky[m] * c.y() + ph[m]);
      psb->m_tetras[t].m_element_measure *= std::exp(s / std::sqrt(2.0));
    }
  }

  // Lumped masses: a quarter of each element's mass to each of its nodes.
  mass_kg_.assign(n, 0.0);
  for (const auto& t : mesh_.tets) {
    const double m = material_.density_kg_m3 * TetMesh::signed_volume(t, mesh_.nodes) / 4;
    for (int c = 0; c < 4; ++c) mass_kg_[t[c]] += m;
  }
  fixed_.assign(n, 0);
  if (attachment_ == Attachment::kBottom)
    for (int i : mesh_.bottom_nodes) fixed_[i] = 1;
  if (attachment_ == Attachment::kEdge)
    for (int i : mesh_.edge_nodes) fixed_[i] = 1;

  psb->m_cfg.collisions = 0;  // no Bullet contact at all; the table is a force
  psb->m_sleepingThreshold = 0;
  psb->setActivationState(DISABLE_DEACTIVATION);
  psb->getCollisionShape()->setMargin(0.001);
  w.addSoftBody(psb);

  const double E = material_.youngs_modulus_pa, nu = material_.poisson_ratio;
  const double mu = E / (2 * (1 + nu));
  const double lambda = E * nu / ((1 + nu) * (1 - 2 * nu));
  // Bullet's stable Neo-Hookean is ~25 % softer than the material it is given; these
  // corrected Lame parameters make its small-strain response match (E, nu).
  bt_->elastic = std::make_unique<btDeformableNeoHookeanForce>(4.0 / 3.0 * mu, lambda + 5.0 / 6.0 * mu,
                                                               material_.stiffness_damping);
  bt_->gravity = std::make_unique<btDeformableGravityForce>(g);
  // The penalty is set per unit mass at 1000 kg/m^3 and scaled by 1000 / rho, i.e. it is a
  // stiffness per unit volume: light tissue (the reference's 100 kg/m^3) pressed down by its
  // elastic forces would otherwise sink centimetres into the table.
  const double table_k = solver_.table_stiffness_1_s2 * 1000.0 / material_.density_kg_m3;
  bt_->table = std::make_unique<TableAndDampingForce>(solver_.table_z_m, table_k,
                                                      solver_.table_friction_1_s,
                                                      material_.mass_damping_1_s);
  w.addForce(psb, bt_->gravity.get());
  w.addForce(psb, bt_->elastic.get());
  w.addForce(psb, bt_->table.get());
  w.setImplicit(true);
  w.setLineSearch(solver_.line_search);
  w.setUseProjection(true);
  reset();
}

Tissue::~Tissue() = default;

void Tissue::apply_fixed_masses() {
  btSoftBody* psb = bt_->body;
  std::vector<char> kin(fixed_);
  for (int s = 0; s < 2; ++s)
    for (int i : grasped_[s]) kin[i] = 1;
  for (int i = 0; i < psb->m_nodes.size(); ++i) psb->setMass(i, kin[i] ? 0.0 : mass_kg_[i]);
}

void Tissue::reset() {
  btSoftBody* psb = bt_->body;
  for (int i = 0; i < psb->m_nodes.size(); ++i) {
    auto& nd = psb->m_nodes[i];
    nd.m_x = nd.m_q = bt(mesh_.nodes[i]);
    nd.m_v.setZero();
    nd.m_vn.setZero();
    nd.m_splitv.setZero();
    nd.m_f.setZero();
  }
  grasped_ = {};
  local_ = {};
  apply_fixed_masses();
  max_speed_ = 0;
  failed_since_reset_ = 0;
  failed_in_a_row_ = 0;
  torn_ = false;
  pull();
}

std::vector<int> Tissue::grasp(int slot, const Eigen::Vector3d& point_m,
                               const Eigen::Isometry3d& gripper_pose, double radius_m,
                               int min_nodes) {
  if (slot < 0 || slot > 1) throw HardwareError("sim tissue: gripper slot must be 0 or 1");
  std::vector<std::pair<double, int>> d;
  for (int i : mesh_.top_nodes) {
    if (fixed_[i]) continue;
    d.emplace_back((x_[i] - point_m).norm(), i);
  }
  std::sort(d.begin(), d.end());
  std::vector<int> nodes;
  for (std::size_t k = 0; k < d.size(); ++k)
    if (d[k].first <= radius_m || static_cast<int>(k) < min_nodes) nodes.push_back(d[k].second);
  // The jaws pinch the tissue: the node under each held top node is held too, so that a
  // rotation of the gripper turns a block instead of shearing one layer of elements inside out.
  const int layer = mesh_.nx * mesh_.ny;
  const std::size_t top_count = nodes.size();
  for (std::size_t k = 0; k < top_count && mesh_.nz > 2; ++k)
    if (!fixed_[nodes[k] - layer]) nodes.push_back(nodes[k] - layer);
  grasped_[slot] = nodes;
  local_[slot].clear();
  const Eigen::Isometry3d inv = gripper_pose.inverse();
  for (int i : nodes) local_[slot].push_back(inv * x_[i]);
  gripper_[slot] = target_[slot] = gripper_pose;
  apply_fixed_masses();
  return nodes;
}

void Tissue::release(int slot) {
  grasped_[slot].clear();
  local_[slot].clear();
  apply_fixed_masses();
}

bool Tissue::grasped(int slot) const { return !grasped_[slot].empty(); }
const std::vector<int>& Tissue::grasped_nodes(int slot) const { return grasped_[slot]; }
void Tissue::set_gripper(int slot, const Eigen::Isometry3d& pose) { target_[slot] = pose; }
Eigen::Isometry3d Tissue::gripper(int slot) const { return gripper_[slot]; }

namespace {
Eigen::Isometry3d blend(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double s) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::Quaterniond(a.rotation()).slerp(s, Eigen::Quaterniond(b.rotation()))
                   .normalized().toRotationMatrix();
  p.translation() = (1 - s) * a.translation() + s * b.translation();
  return p;
}
}  // namespace

// One Bullet step of dt that takes the grippers from blend(from, target, s0) to s1.
bool Tissue::step_once(double dt, const std::array<Eigen::Isometry3d, 2>& from, double s0,
                       double s1) {
  btSoftBody* psb = bt_->body;
  // Kinematic nodes: zero inverse mass (Bullet projects them out of the solve) and the
  // velocity that brings them to the gripper's target by the end of the step; the implicit
  // solver keeps v_n for such nodes, so set both.
  for (int s = 0; s < 2; ++s) {
    const Eigen::Isometry3d a = blend(from[s], target_[s], s0), b = blend(from[s], target_[s], s1);
    for (std::size_t k = 0; k < grasped_[s].size(); ++k) {
      auto& nd = psb->m_nodes[grasped_[s][k]];
      nd.m_x = nd.m_q = bt(a * local_[s][k]);
      const btVector3 v = (bt(b * local_[s][k]) - nd.m_x) / dt;
      nd.m_v = nd.m_vn = v;
    }
  }
  for (int i = 0; i < psb->m_nodes.size(); ++i)
    if (fixed_[i]) psb->m_nodes[i].m_v = psb->m_nodes[i].m_vn = btVector3(0, 0, 0);
  bt_->world->stepSimulation(dt, 0, dt);
  double vmax = 0;
  for (int i = 0; i < psb->m_nodes.size(); ++i) {
    const auto& nd = psb->m_nodes[i];
    if (nd.m_im > 0) vmax = std::max(vmax, static_cast<double>(nd.m_v.length()));
    if (!std::isfinite(nd.m_x.x() + nd.m_x.y() + nd.m_x.z())) return false;
  }
  return vmax < solver_.blowup_speed_m_s;
}

void Tissue::step() {
  btSoftBody* psb = bt_->body;
  const double dt = solver_.dt_s;
  const std::array<Eigen::Isometry3d, 2> from = gripper_;
  if (torn_) {
    gripper_ = target_;
    max_speed_ = 0;
    time_s_ += dt;
    ++steps_;
    return;
  }
  // Bullet's Newton step can blow up (an indefinite Neo-Hookean Hessian under strong
  // compression makes its CG bail out). A quasi-static tissue never moves at metres per
  // second, so such a step is undone and redone in 4, then 16 substeps.
  std::vector<btVector3> x0(static_cast<std::size_t>(psb->m_nodes.size())), v0(x0.size());
  for (int i = 0; i < psb->m_nodes.size(); ++i) {
    x0[i] = psb->m_nodes[i].m_x;
    v0[i] = psb->m_nodes[i].m_v;
  }
  bool ok = step_once(dt, from, 0.0, 1.0);
  for (int n : {4, 16}) {
    if (ok) break;
    ++retried_;
    for (int i = 0; i < psb->m_nodes.size(); ++i) {
      psb->m_nodes[i].m_x = psb->m_nodes[i].m_q = x0[i];
      psb->m_nodes[i].m_v = psb->m_nodes[i].m_vn = v0[i];
    }
    ok = true;
    for (int k = 0; k < n && ok; ++k) ok = step_once(dt / n, from, double(k) / n, double(k + 1) / n);
  }
  if (!ok) {
    ++failed_;
    ++failed_since_reset_;
    if (++failed_in_a_row_ >= kTearAfterFailedSteps) torn_ = true;
  } else {
    failed_in_a_row_ = 0;
  }
  // Snap the kinematic nodes exactly onto their targets (no drift from rounding).
  for (int s = 0; s < 2; ++s) {
    for (std::size_t k = 0; k < grasped_[s].size(); ++k) {
      auto& nd = psb->m_nodes[grasped_[s][k]];
      nd.m_x = nd.m_q = bt(target_[s] * local_[s][k]);
      nd.m_v = nd.m_vn = btVector3(0, 0, 0);
    }
    gripper_[s] = target_[s];
  }
  for (int i = 0; i < psb->m_nodes.size(); ++i)
    if (fixed_[i]) {
      auto& nd = psb->m_nodes[i];
      nd.m_x = nd.m_q = bt(mesh_.nodes[i]);
      nd.m_v = nd.m_vn = btVector3(0, 0, 0);
    }
  time_s_ += dt;
  ++steps_;
  pull();
}

void Tissue::pull() {
  btSoftBody* psb = bt_->body;
  x_.resize(psb->m_nodes.size());
  double vmax = 0;
  for (int i = 0; i < psb->m_nodes.size(); ++i) {
    const auto& nd = psb->m_nodes[i];
    x_[i] = eig(nd.m_x);
    if (nd.m_im > 0) vmax = std::max(vmax, static_cast<double>(nd.m_v.length()));
  }
  max_speed_ = vmax;
}

int Tissue::inverted_count() const {
  int bad = 0;
  for (const auto& t : mesh_.tets)
    if (!(TetMesh::signed_volume(t, x_) > 0)) ++bad;
  return bad;
}

bool Tissue::finite() const {
  for (const auto& p : x_)
    if (!p.allFinite()) return false;
  return true;
}

Tissue::State Tissue::save() const {
  State s;
  const btSoftBody* psb = bt_->body;
  s.x = x_;
  s.v.resize(x_.size());
  for (int i = 0; i < psb->m_nodes.size(); ++i) s.v[i] = eig(psb->m_nodes[i].m_v);
  s.gripper = gripper_;
  s.grasped = grasped_;
  s.local = local_;
  s.time_s = time_s_;
  return s;
}

void Tissue::restore(const State& s) {
  btSoftBody* psb = bt_->body;
  if (s.x.size() != static_cast<std::size_t>(psb->m_nodes.size()))
    throw HardwareError("sim tissue: state of another mesh");
  for (int i = 0; i < psb->m_nodes.size(); ++i) {
    auto& nd = psb->m_nodes[i];
    nd.m_x = nd.m_q = bt(s.x[i]);
    nd.m_v = nd.m_vn = bt(s.v[i]);
    nd.m_splitv.setZero();
  }
  gripper_ = target_ = s.gripper;
  grasped_ = s.grasped;
  local_ = s.local;
  time_s_ = s.time_s;
  failed_since_reset_ = 0;
  failed_in_a_row_ = 0;
  torn_ = false;
  apply_fixed_masses();
  pull();
}

}  // namespace tissueguard::hw::sim

#include "tissueguard/hw/sim/sample_generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <random>

#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/gripper_motion.h"

namespace tissueguard::hw::sim {

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
}  // namespace

Eigen::Matrix3Xf farthest_point_sample(const std::vector<Eigen::Vector3f>& all, int n) {
  // FPS costs N*n; a dense depth image gives N >> n. Thin it to about 4n with a fixed stride
  // first (a coarser image, in effect): the n farthest points barely change.
  std::vector<Eigen::Vector3f> thinned;
  const std::vector<Eigen::Vector3f>* src = &all;
  if (static_cast<int>(all.size()) > 4 * n) {
    const std::size_t stride = (all.size() + 4 * static_cast<std::size_t>(n) - 1) / (4 * static_cast<std::size_t>(n));
    for (std::size_t i = 0; i < all.size(); i += stride) thinned.push_back(all[i]);
    src = &thinned;
  }
  const std::vector<Eigen::Vector3f>& pts = *src;
  const int N = static_cast<int>(pts.size());
  if (N < n)
    throw CloudError("farthest point sampling: " + std::to_string(N) + " points, need " +
                     std::to_string(n));
  Eigen::Vector3f c = Eigen::Vector3f::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<float>(N);
  int cur = 0;
  float best = std::numeric_limits<float>::infinity();
  for (int i = 0; i < N; ++i) {
    const float d = (pts[i] - c).squaredNorm();
    if (d < best) {
      best = d;
      cur = i;
    }
  }
  std::vector<float> dist(static_cast<std::size_t>(N), std::numeric_limits<float>::infinity());
  Eigen::Matrix3Xf out(3, n);
  for (int k = 0; k < n; ++k) {
    out.col(k) = pts[cur];
    const Eigen::Vector3f q = pts[cur];
    int next = 0;
    float far = -1;
    for (int i = 0; i < N; ++i) {
      const float d = (pts[i] - q).squaredNorm();
      float& di = dist[static_cast<std::size_t>(i)];
      if (d < di) di = d;
      if (di > far) {
        far = di;
        next = i;
      }
    }
    cur = next;
  }
  return out;
}

std::vector<int> nearest_indices(const Eigen::Matrix3Xf& cloud, const Eigen::Vector3f& p, int k) {
  std::vector<std::pair<float, int>> d(static_cast<std::size_t>(cloud.cols()));
  for (Eigen::Index i = 0; i < cloud.cols(); ++i)
    d[static_cast<std::size_t>(i)] = {(cloud.col(i) - p).squaredNorm(), static_cast<int>(i)};
  k = std::min<int>(k, static_cast<int>(d.size()));
  std::partial_sort(d.begin(), d.begin() + k, d.end());
  std::vector<int> out;
  for (int i = 0; i < k; ++i) out.push_back(d[static_cast<std::size_t>(i)].second);
  return out;
}

bool settle(Tissue& t, double speed_m_s, double max_s) {
  const int max_steps = std::max(1, static_cast<int>(std::ceil(max_s / t.solver().dt_s)));
  for (int i = 0; i < max_steps; ++i) {
    t.step();
    if (!t.finite()) return false;
    if (t.max_speed_m_s() < speed_m_s) return true;
  }
  return false;
}

std::vector<double> edge_lengths(const TetMesh& m, const std::vector<Eigen::Vector3d>& x) {
  std::vector<double> out;
  out.reserve(m.edges.size());
  for (const auto& e : m.edges) out.push_back((x[e[0]] - x[e[1]]).norm());
  return out;
}

double max_edge_stretch(const Tissue& t, const std::vector<double>& rest) {
  const auto& m = t.mesh();
  const auto& x = t.positions();
  double worst = 0;
  for (std::size_t i = 0; i < m.edges.size(); ++i)
    worst = std::max(worst, (x[m.edges[i][0]] - x[m.edges[i][1]]).norm() / rest[i]);
  return worst;
}

SampleGenerator::SampleGenerator(const hw::Scenario& sc, const hw::SimSettings& sim,
                                 GeneratorOptions opt)
    : scenario_(sc), sim_(sim), opt_(opt) {
  // A sample's label is the motion of the grasp that makes its goal; a goal made by another
  // grasp than the one the sample holds has no such label.
  if (sc.goal.made_with_grasp)
    throw ConfigError(sc.source_file +
                      ": goal.made_with_grasp: a goal made by another grasp is for trials, "
                      "not for datagen (its samples hold the grasp that makes the goal)");
  const auto& c = sc.camera;
  camera_ = CameraModel::look_at({c.position_m[0], c.position_m[1], c.position_m[2]},
                                 {c.target_m[0], c.target_m[1], c.target_m[2]}, c.width_px,
                                 c.height_px, c.fov_y_deg, c.min_range_m, c.max_range_m);
  method_ = parse_render_method(c.method);
}

SampleGenerator::~SampleGenerator() = default;

void SampleGenerator::ensure_instance(std::uint64_t base_seed, std::uint64_t instance) {
  if (tissue_ && instance == instance_ && base_seed == instance_seed_) return;
  instance_ = instance;
  instance_seed_ = base_seed;
  tissue_instance_ = draw_tissue(scenario_, mix_seed(base_seed, 1000003ull + instance));
  tissue_ = std::make_unique<Tissue>(make_tet_mesh(tissue_instance_.shape),
                                     tissue_instance_.material, tissue_instance_.attachment,
                                     tissue_instance_.solver);
  // The initial state: at rest on the table under gravity.
  settle(*tissue_, scenario_.solver.settle_speed_m_s, scenario_.solver.max_settle_s);
  rest_ = tissue_->save();
  rest_edge_ = edge_lengths(tissue_->mesh(), tissue_->mesh().nodes);
}

bool SampleGenerator::group(std::uint64_t base_seed, std::uint64_t g, std::vector<io::Sample>& out,
                            std::string& reason, GroupStats* stats) {
  out.clear();
  ensure_instance(base_seed, g / static_cast<std::uint64_t>(std::max(1, opt_.groups_per_instance)));
  Tissue& t = *tissue_;
  const std::uint64_t steps0 = t.steps_taken();
  t.restore(rest_);
  t.release(0);
  t.release(1);
  const std::uint64_t group_seed = mix_seed(base_seed, g);
  std::mt19937_64 rng(group_seed);
  const int arms = scenario_.bimanual() ? 2 : 1;
  const auto& sc = scenario_;

  // Grasp(s) and goal waypoints.
  std::array<Eigen::Isometry3d, 2> start;
  std::array<std::vector<Eigen::Isometry3d>, 2> way;
  for (int a = 0; a < arms; ++a) {
    const auto& gs = a == 0 ? sc.grasp : sc.goal.left_grasp;
    const Eigen::Vector3d gp = draw_grasp_point(gs, tissue_instance_, t.mesh(), t.positions(), rng);
    start[a] = Eigen::Isometry3d::Identity();
    start[a].linear() = grasp_orientation();
    start[a].translation() = gp;
    t.grasp(a, gp, start[a], gs.radius_m, gs.min_nodes);
    way[a] = goal_waypoints(sc.goal, a == 1, start[a], tissue_instance_.shape.length_m, rng);
  }

  // Move, recording states along the way (each waypoint leg of each arm in lockstep).
  struct Recorded {
    std::vector<Eigen::Vector3f> cloud;
    std::array<Eigen::Isometry3d, 2> grip;
  };
  std::vector<Recorded> rec;
  const MotionLimits lim{sc.solver.path_step_m, sc.solver.path_step_rad, sc.solver.min_path_steps};
  SensorNoise noise{sim_.depth_noise_m, sim_.dropout_fraction, mix_seed(group_seed, 7)};
  long seq = 0;
  double render_s = 0, fem_s = 0;
  auto record = [&] {
    const auto t0 = Clock::now();
    auto depth = render_depth(method_, camera_, t.positions(), t.mesh().surface);
    auto frame = depth_to_frame(camera_, depth, noise, t.time_s(), seq++);
    Recorded r;
    r.cloud = frame_points_base(frame);
    r.grip = {t.gripper(0), t.gripper(1)};
    rec.push_back(std::move(r));
    render_s += seconds_since(t0);
  };
  const int legs = static_cast<int>(way[0].size());
  int step_count = 0;
  const auto t_fem = Clock::now();
  record();                        // the start, at rest with the grasp
  if (opt_.zero_pairs) record();   // and a second capture of it (a zero-target pair below)
  for (int leg = 0; leg < legs; ++leg) {
    std::array<GripperMotion, 2> mv;
    int n = 0;
    for (int a = 0; a < arms; ++a) {
      const auto& w = way[a];
      mv[a] = GripperMotion(t.gripper(a), w[std::min(static_cast<std::size_t>(leg), w.size() - 1)], lim);
      n = std::max(n, mv[a].steps());
    }
    for (int k = 1; k <= n; ++k) {
      for (int a = 0; a < arms; ++a) t.set_gripper(a, mv[a].at(double(k) / n));
      t.step();
      ++step_count;
      if (!t.healthy()) {
        reason = t.finite() ? "blew_up" : "non_finite";
        return false;
      }
      const bool last = leg == legs - 1 && k == n;
      if (!last && step_count % std::max(1, opt_.record_every) == 0) record();
    }
  }
  const bool settled = settle(t, sc.solver.settle_speed_m_s, sc.solver.max_settle_s);
  fem_s = seconds_since(t_fem) - render_s;  // the renders along the motion are not FEM
  if (stats) {
    stats->fem_steps = static_cast<int>(t.steps_taken() - steps0);
    stats->fem_s = fem_s;
  }
  if (!t.healthy()) {
    reason = t.finite() ? "blew_up" : "non_finite";
    return false;
  }
  if (!settled) {
    reason = "not_settled";
    return false;
  }
  if (t.inverted_count() > 0) {
    reason = "inverted_element";
    return false;
  }
  if (max_edge_stretch(t, rest_edge_) > opt_.max_edge_stretch) {
    reason = "overstretched";
    return false;
  }
  // The tissue followed the gripper: its anchored nodes are where the gripper is, and the
  // nodes next to them did not stay behind (more than the anchor radius plus 2 cm away).
  for (int a = 0; a < arms; ++a) {
    const Eigen::Vector3d gp = t.gripper(a).translation();
    double nearest_free = 1e9;
    const auto& anchored = t.grasped_nodes(a);
    for (const auto& e : t.mesh().edges) {
      const bool in0 = std::find(anchored.begin(), anchored.end(), e[0]) != anchored.end();
      const bool in1 = std::find(anchored.begin(), anchored.end(), e[1]) != anchored.end();
      if (in0 == in1) continue;
      const int free_node = in0 ? e[1] : e[0];
      nearest_free = std::min(nearest_free, (t.positions()[free_node] - gp).norm());
    }
    if (nearest_free > sc.grasp.radius_m + 0.02) {
      reason = "tissue_left_gripper";
      return false;
    }
  }
  // The settled states of this group, each a possible goal: the start (rec[0], at rest
  // with the grasp), the goal G, and excursions around G. A second capture of each (new
  // sensor noise) is the current of its zero-target pair.
  const std::size_t motion_end = rec.size();  // rec[0..motion_end): start and the motion
  record();                                    // G
  const std::size_t goal_index = rec.size() - 1;
  std::vector<std::size_t> again;  // second captures, parallel to `settled`
  if (opt_.zero_pairs) {
    record();
    again.push_back(rec.size() - 1);  // G again (the start's second capture is below)
  }
  // Excursions: settled states around G on every side, so that the network sees targets
  // that point back, sideways and nowhere (the loop must learn to stop and to come back).
  std::mt19937_64 ex_rng(mix_seed(group_seed, 11));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto random_axis = [&] {
    Eigen::Vector3d v(gauss(ex_rng), gauss(ex_rng), gauss(ex_rng));
    return v.norm() > 1e-9 ? Eigen::Vector3d(v.normalized()) : Eigen::Vector3d(Eigen::Vector3d::UnitZ());
  };
  const std::array<Eigen::Isometry3d, 2> goal_grip = rec[goal_index].grip;
  std::vector<std::size_t> excursion;
  for (int k = 0; k < opt_.excursions; ++k) {
    std::array<GripperMotion, 2> mv;
    int n = 0;
    for (int a = 0; a < arms; ++a) {
      Eigen::Isometry3d target = goal_grip[static_cast<std::size_t>(a)];
      target.translation() += random_axis() * (opt_.excursion_translation_m * unit(ex_rng));
      target.linear() = Eigen::AngleAxisd(opt_.excursion_rotation_rad * unit(ex_rng), random_axis())
                            .toRotationMatrix() *
                        target.rotation();
      mv[a] = GripperMotion(t.gripper(a), target, lim);
      n = std::max(n, mv[a].steps());
    }
    for (int s = 1; s <= n; ++s) {
      for (int a = 0; a < arms; ++a) t.set_gripper(a, mv[a].at(double(s) / n));
      t.step();
    }
    // An excursion that breaks or will not settle ends the excursions; what came before stays.
    if (!t.healthy() || !settle(t, sc.solver.settle_speed_m_s, sc.solver.max_settle_s) ||
        t.inverted_count() > 0 || max_edge_stretch(t, rest_edge_) > opt_.max_edge_stretch)
      break;
    record();
    excursion.push_back(rec.size() - 1);
    if (opt_.zero_pairs) {
      record();
      again.push_back(rec.size() - 1);
    }
  }
  const auto t_sample = Clock::now();
  const int P = opt_.points;
  if (static_cast<int>(rec[goal_index].cloud.size()) < P) {
    reason = "too_few_points";
    return false;
  }
  const int k_manip = std::max(1, static_cast<int>(std::lround(opt_.manipulation_neighbours * P / 1024.0)));
  std::map<std::size_t, Eigen::Matrix3Xf> sampled;  // FPS once per recorded state
  auto fps = [&](std::size_t r) -> const Eigen::Matrix3Xf* {
    if (static_cast<int>(rec[r].cloud.size()) < P) return nullptr;  // fewer samples, counted by the caller
    auto it = sampled.find(r);
    if (it == sampled.end()) it = sampled.emplace(r, farthest_point_sample(rec[r].cloud, P)).first;
    return &it->second;
  };
  // One sample: the view of state `cur` and the goal view of state `goal`; the label is the
  // gripper motion that takes cur's grip to goal's.
  auto pair = [&](std::size_t cur, std::size_t goal, const std::array<Eigen::Isometry3d, 2>& goal_pose) {
    const Eigen::Matrix3Xf* c = fps(cur);
    const Eigen::Matrix3Xf* gc = fps(goal);
    if (!c || !gc) return;
    io::Sample s;
    s.seed = group_seed;
    s.scenario_id = static_cast<std::uint32_t>(sc.id);
    s.current = Eigen::MatrixXf::Zero(channels(), P);
    s.current.topRows(3) = *c;
    for (int a = 0; a < arms; ++a) {
      const Eigen::Isometry3d& gk = rec[cur].grip[static_cast<std::size_t>(a)];
      const Eigen::Isometry3d& fin = goal_pose[static_cast<std::size_t>(a)];
      const Eigen::Vector3f gpf = gk.translation().cast<float>();
      for (int i : nearest_indices(*c, gpf, k_manip)) s.current(3 + a, i) = 1.0f;
      s.grasp_m.push_back(gpf);
      s.translation_m.push_back((fin.translation() - gk.translation()).cast<float>());
      s.rotation.push_back((fin.rotation() * gk.rotation().transpose()).cast<float>());
    }
    s.goal = *gc;
    out.push_back(std::move(s));
  };
  // Forward along the motion: every state before G, towards G (as the reference collects).
  for (std::size_t r = 0; r < motion_end; ++r) pair(r, goal_index, goal_grip);
  if (opt_.backward_pairs) {
    // Backward: G and the states along the motion, towards the start.
    pair(goal_index, 0, rec[0].grip);
    for (std::size_t r = 1; r < motion_end; r += 2) pair(r, 0, rec[0].grip);
  }
  // Around the goal, both ways.
  for (std::size_t e : excursion) {
    pair(e, goal_index, goal_grip);
    pair(goal_index, e, rec[e].grip);
  }
  // Zero targets: a second capture of a settled state, with that state as the goal.
  if (opt_.zero_pairs) {
    for (std::size_t i = 0; i < again.size(); ++i) {
      const std::size_t s_index = i == 0 ? goal_index : excursion[i - 1];
      pair(again[i], s_index, rec[s_index].grip);
    }
    pair(1, 0, rec[0].grip);  // the start's second capture
  }
  if (stats) {
    stats->render_s = render_s;
    stats->sample_s = seconds_since(t_sample);
  }
  if (out.empty()) {
    reason = "too_few_points";
    return false;
  }
  return true;
}

}  // namespace tissueguard::hw::sim

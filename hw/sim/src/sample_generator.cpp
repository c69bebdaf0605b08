#include "tissueguard/hw/sim/sample_generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "tissueguard/core/error.h"
#include "tissueguard/core/sampling.h"
#include "tissueguard/hw/sim/gripper_motion.h"

namespace tissueguard::hw::sim {

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
}  // namespace

Eigen::Matrix3Xf sample_frame(const CameraFrame& frame, const cloud::PreprocessOptions& input,
                              int points) {
  Eigen::Matrix3Xf view;
  try {
    view = cloud::filter_frame(frame, input);
  } catch (const CloudError&) {
    return {};  // the loop would refuse this frame: no sample holds it
  }
  if (view.cols() < points) return {};
  return farthest_points(view, points);
}

NetworkInput sample_input(const Eigen::Matrix3Xf& current, const Eigen::Matrix3Xf& goal,
                          const std::vector<Eigen::Vector3d>& grasps_m,
                          const GeneratorOptions& options) {
  return make_network_input(current, goal, grasps_m, options.input.manipulation_neighbours);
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
  tissue_ =
      std::make_unique<Tissue>(make_tet_mesh(tissue_instance_.shape), tissue_instance_.material,
                               tissue_instance_.attachment, tissue_instance_.solver);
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
    Eigen::Matrix3Xf cloud;  // sampled to P points; empty when the loop would refuse the view
    std::array<Eigen::Isometry3d, 2> grip;
  };
  std::vector<Recorded> rec;
  const MotionLimits lim{sc.solver.path_step_m, sc.solver.path_step_rad, sc.solver.min_path_steps};
  SensorNoise noise{sim_.depth_noise_m, sim_.dropout_fraction, mix_seed(group_seed, 7)};
  long seq = 0;
  double render_s = 0, fem_s = 0, sample_s = 0;
  const int P = opt_.points;
  auto record = [&] {
    const auto t0 = Clock::now();
    auto depth = render_depth(method_, camera_, t.positions(), t.mesh().surface);
    auto frame = depth_to_frame(camera_, depth, noise, t.time_s(), seq++);
    const auto t1 = Clock::now();
    Recorded r;
    r.cloud = sample_frame(frame, opt_.input, P);
    r.grip = {t.gripper(0), t.gripper(1)};
    rec.push_back(std::move(r));
    sample_s += seconds_since(t1);
    render_s += std::chrono::duration<double>(t1 - t0).count();
  };
  const int legs = static_cast<int>(way[0].size());
  int step_count = 0;
  const auto t_fem = Clock::now();
  record();                       // the start, at rest with the grasp
  if (opt_.zero_pairs) record();  // and a second capture of it (a zero-target pair below)
  for (int leg = 0; leg < legs; ++leg) {
    std::array<GripperMotion, 2> mv;
    int n = 0;
    for (int a = 0; a < arms; ++a) {
      const auto& w = way[a];
      mv[a] = GripperMotion(t.gripper(a), w[std::min(static_cast<std::size_t>(leg), w.size() - 1)],
                            lim);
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
  fem_s = seconds_since(t_fem) - render_s - sample_s;  // nor are the renders along the motion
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
  record();                                   // G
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
    return v.norm() > 1e-9 ? Eigen::Vector3d(v.normalized())
                           : Eigen::Vector3d(Eigen::Vector3d::UnitZ());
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
  if (rec[goal_index].cloud.cols() < P) {
    reason = "too_few_points";
    return false;
  }
  // One sample: the view of state `cur` and the goal view of state `goal`; the label is the
  // gripper motion that takes cur's grip to goal's.
  auto pair = [&](std::size_t cur, std::size_t goal,
                  const std::array<Eigen::Isometry3d, 2>& goal_pose) {
    const Eigen::Matrix3Xf& c = rec[cur].cloud;
    const Eigen::Matrix3Xf& gc = rec[goal].cloud;
    if (c.cols() < P || gc.cols() < P) return;  // fewer samples, counted by the caller
    io::Sample s;
    s.seed = group_seed;
    s.scenario_id = static_cast<std::uint32_t>(sc.id);
    std::vector<Eigen::Vector3d> grasps;
    for (int a = 0; a < arms; ++a) {
      const Eigen::Isometry3d& gk = rec[cur].grip[static_cast<std::size_t>(a)];
      const Eigen::Isometry3d& fin = goal_pose[static_cast<std::size_t>(a)];
      grasps.push_back(gk.translation());
      s.grasp_m.push_back(gk.translation().cast<float>());
      s.translation_m.push_back((fin.translation() - gk.translation()).cast<float>());
      s.rotation.push_back((fin.rotation() * gk.rotation().transpose()).cast<float>());
    }
    NetworkInput in = sample_input(c, gc, grasps, opt_);
    s.current = std::move(in.current);
    s.goal = std::move(in.goal);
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
    stats->sample_s = sample_s + seconds_since(t_sample);
  }
  if (out.empty()) {
    reason = "too_few_points";
    return false;
  }
  return true;
}

}  // namespace tissueguard::hw::sim

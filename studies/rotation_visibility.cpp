// How far the tissue's surface moves when the gripper turns, beside how far it moves when
// the gripper translates: the floor of what any policy can learn about the rotation from
// views of the tissue. For each of N tissues of a scenario (drawn as datagen draws them,
// grasped in the scenario's region), the gripper makes each small motion from the settled
// grasp, the tissue settles, and the mean (and 95th percentile) displacement of the surface
// nodes is taken at full resolution: an upper bound on what a depth camera sees.
// Prints one JSON object.
// usage: rotation_visibility [--scenario FILE] [--tissues N] [--seed S]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "tissueguard/config/scenario.h"
#include "tissueguard/hw/sim/gripper_motion.h"
#include "tissueguard/hw/sim/sample_generator.h"
#include "tissueguard/hw/sim/tet_mesh.h"
#include "tissueguard/hw/sim/tissue.h"
#include "tissueguard/hw/sim/trial.h"

using namespace tissueguard;
using namespace tissueguard::hw::sim;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Motion {
  std::string kind;  // "rotation" [deg] or "translation" [mm]
  double size;
  int axis;  // 0 x, 1 y, 2 z (base frame)
};

struct Displacement {
  std::vector<double> mean_mm, p95_mm;  // one per tissue
};

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr,
               "rotation_visibility: %s\nusage: rotation_visibility [--scenario FILE] "
               "[--tissues N] [--seed S]\n",
               why);
  std::exit(2);
}

// A whole non-negative number, or exit 2 naming the flag.
unsigned long long whole(const std::string& flag, const char* text) {
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text, &end, 10);
  if (errno != 0 || end == text || *end != '\0' || text[0] == '-')
    usage((flag + " needs a whole number, not '" + text + "'").c_str());
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario_path = "config/scenarios/default.yaml";
  int tissues = 6;
  std::uint64_t seed = 7;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage(("missing value for " + a).c_str());
    if (a == "--scenario")
      scenario_path = argv[++i];
    else if (a == "--tissues")
      tissues = static_cast<int>(std::min(whole(a, argv[++i]), 1000ull));
    else if (a == "--seed")
      seed = whole(a, argv[++i]);
    else
      usage(("unknown flag " + a).c_str());
  }
  if (tissues < 1) usage("--tissues must be at least 1");
  hw::Scenario sc;
  try {
    sc = config::load_scenario(scenario_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rotation_visibility: %s\n", e.what());
    return 2;
  }

  std::vector<Motion> motions;
  for (int axis = 0; axis < 3; ++axis) {
    for (double deg : {1.5, 4.0, 10.0, 20.0}) motions.push_back({"rotation", deg, axis});
    for (double mm : {0.5, 1.0, 2.0, 5.0}) motions.push_back({"translation", mm, axis});
  }
  std::vector<Displacement> out(motions.size());
  const MotionLimits lim{sc.solver.path_step_m, sc.solver.path_step_rad, sc.solver.min_path_steps};
  int used = 0;
  for (int k = 0; k < tissues; ++k) {
    const TissueInstance inst = draw_tissue(sc, mix_seed(seed, 1000003ull + k));
    Tissue t(make_tet_mesh(inst.shape), inst.material, inst.attachment, inst.solver);
    if (!settle(t, sc.solver.settle_speed_m_s, sc.solver.max_settle_s)) continue;
    std::mt19937_64 rng(mix_seed(seed, k));
    const Eigen::Vector3d gp = draw_grasp_point(sc.grasp, inst, t.mesh(), t.positions(), rng);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = grasp_orientation();
    pose.translation() = gp;
    t.grasp(0, gp, pose, sc.grasp.radius_m, sc.grasp.min_nodes);
    if (!settle(t, sc.solver.settle_speed_m_s, sc.solver.max_settle_s)) continue;
    const Tissue::State base = t.save();
    std::set<int> surface;
    for (const auto& tri : t.mesh().surface) surface.insert(tri.begin(), tri.end());
    ++used;
    for (std::size_t m = 0; m < motions.size(); ++m) {
      t.restore(base);
      Eigen::Isometry3d target = pose;
      const Eigen::Vector3d axis = Eigen::Vector3d::Unit(motions[m].axis);
      if (motions[m].kind == "rotation")
        target.linear() =
            Eigen::AngleAxisd(motions[m].size * kPi / 180.0, axis).toRotationMatrix() *
            pose.rotation();
      else
        target.translation() += axis * (motions[m].size * 1e-3);
      GripperMotion mv(t.gripper(0), target, lim);
      for (int s = 1; s <= mv.steps(); ++s) {
        t.set_gripper(0, mv.at(double(s) / mv.steps()));
        t.step();
      }
      settle(t, sc.solver.settle_speed_m_s, sc.solver.max_settle_s);
      std::vector<double> d;
      for (int i : surface) d.push_back((t.positions()[i] - base.x[i]).norm() * 1e3);
      double sum = 0;
      for (double v : d) sum += v;
      std::sort(d.begin(), d.end());
      out[m].mean_mm.push_back(sum / d.size());
      out[m].p95_mm.push_back(d[static_cast<std::size_t>(0.95 * (d.size() - 1))]);
    }
  }
  std::printf("{\"scenario\": \"%s\", \"tissues\": %d, \"seed\": %llu,\n \"motions\": [\n",
              scenario_path.c_str(), used, static_cast<unsigned long long>(seed));
  for (std::size_t m = 0; m < motions.size(); ++m)
    std::printf(
        "  {\"kind\": \"%s\", \"size\": %g, \"unit\": \"%s\", \"axis\": \"%c\", "
        "\"surface_mean_mm\": %.4f, \"surface_p95_mm\": %.4f}%s\n",
        motions[m].kind.c_str(), motions[m].size, motions[m].kind == "rotation" ? "deg" : "mm",
        "xyz"[motions[m].axis], median(out[m].mean_mm), median(out[m].p95_mm),
        m + 1 < motions.size() ? "," : "");
  std::printf(" ]}\n");
  return used > 0 ? 0 : 1;
}

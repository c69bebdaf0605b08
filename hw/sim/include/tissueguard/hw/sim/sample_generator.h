#pragma once
// Self-supervised DeformerNet samples (P_c, P_g, m, A) from the simulated world: grasp the
// tissue, move the gripper by a random transform A, record the partial-view cloud at
// intermediate states along the motion, settle, and pair each recorded state with the settled
// final state G as its goal (as the reference collects). Because a servo loop must also learn
// to stop and to come back, a group adds two-sided pairs: settled excursions around G paired
// both ways, states paired back towards the start, and zero-target pairs. One such motion is a
// "group"; group g of base seed S is fully determined by (scenario, S, g).
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "tissueguard/cloud/preprocess.h"
#include "tissueguard/hw/scenario.h"
#include "tissueguard/hw/sim/depth_renderer.h"
#include "tissueguard/hw/sim/tissue.h"
#include "tissueguard/hw/sim/trial.h"
#include "tissueguard/hw/sim_settings.h"
#include "tissueguard/io/dataset.h"

namespace tissueguard::hw::sim {

/// A rendered frame as a sample holds it, the way the servo loop makes its input: filtered
/// as the loop filters its frames (cloud::filter_frame with the loop's settings) and
/// farthest-point sampled from point 0 to `points` (tissueguard/core/sampling.h). Empty when
/// the filter refuses the frame or fewer than `points` points remain.
Eigen::Matrix3Xf sample_frame(const CameraFrame& frame, const cloud::PreprocessOptions& input,
                              int points);

struct GeneratorOptions;

/// A sample's network input (its current and goal clouds) from two sampled views and the
/// grasp of each arm, made as the loop makes its input (make_network_input with the loop's
/// manipulation_neighbours).
NetworkInput sample_input(const Eigen::Matrix3Xf& current, const Eigen::Matrix3Xf& goal,
                          const std::vector<Eigen::Vector3d>& grasps_m,
                          const GeneratorOptions& options);

struct GeneratorOptions {
  int points{1024};              ///< per cloud
  int record_every{2};           ///< record the state every this many FEM steps of the motion
  int groups_per_instance{20};   ///< motions on one drawn tissue before drawing another
  double max_edge_stretch{3.0};  ///< reject when an element edge exceeds this times its rest length
  /// The servo loop's view filter and manipulation channel (servo.cloud): a sample is made
  /// from its frames as the loop makes its input (sample_frame, make_network_input).
  cloud::PreprocessOptions input;
  /// Two-sided data: settled excursions around the goal (both directions paired), pairs
  /// back towards the start, and zero-target pairs (a second capture of a settled state).
  int excursions{4};                      ///< settled perturbations around the goal per group
  double excursion_translation_m{0.012};  ///< largest excursion from the goal [m]
  double excursion_rotation_rad{0.12};    ///< largest excursion rotation [rad]
  bool backward_pairs{true};              ///< G and every other motion state towards the start
  bool zero_pairs{true};                  ///< current = a second capture of the goal, target zero
};

struct GroupStats {
  int fem_steps{0};
  double fem_s{0}, render_s{0}, sample_s{0};
};

class SampleGenerator {
 public:
  SampleGenerator(const hw::Scenario& sc, const hw::SimSettings& sim, GeneratorOptions opt = {});
  ~SampleGenerator();
  int channels() const { return scenario_.bimanual() ? 5 : 4; }
  /// The samples of group g; false (and `reject_reason`) when the group failed validation.
  bool group(std::uint64_t base_seed, std::uint64_t g, std::vector<io::Sample>& out,
             std::string& reject_reason, GroupStats* stats = nullptr);
  const hw::Scenario& scenario() const { return scenario_; }

 private:
  void ensure_instance(std::uint64_t base_seed, std::uint64_t instance);
  hw::Scenario scenario_;
  hw::SimSettings sim_;
  GeneratorOptions opt_;
  CameraModel camera_;
  RenderMethod method_;
  std::uint64_t instance_{~0ull};
  std::uint64_t instance_seed_{0};
  TissueInstance tissue_instance_;
  std::unique_ptr<Tissue> tissue_;
  Tissue::State rest_;
  std::vector<double> rest_edge_;
};

/// Settles the tissue: steps until every free node is slower than `speed_m_s`, at most
/// `max_s` of sim time. Returns true when settled.
bool settle(Tissue& t, double speed_m_s, double max_s);

/// Largest ratio of current to rest length over the mesh's edges.
double max_edge_stretch(const Tissue& t, const std::vector<double>& rest_lengths);
std::vector<double> edge_lengths(const TetMesh& m, const std::vector<Eigen::Vector3d>& x);

}  // namespace tissueguard::hw::sim

#pragma once
// The numbers that define one DeformerNet of the family: the reference network of
// Kuntz-Lab/deformernet_core (single arm and bimanual) and the smaller `lite` network that
// trains on a laptop-class CPU. Everything that changes a tensor shape lives here, so that a
// model file can carry it and a loader can check it.
#include <string>
#include <vector>

namespace tissueguard::policy {

/// One PointConvDensitySetAbstraction layer.
struct SetAbstractionSpec {
  int centres{0};         ///< npoint: FPS centres (ignored when group_all)
  int neighbours{0};      ///< nsample: kNN group size (group_all: all input points)
  std::vector<int> mlp;   ///< output channels of the 1x1 convolutions, in order
  double bandwidth_m{0};  ///< Gaussian kernel bandwidth of the density estimate [m]
  bool group_all{false};  ///< one group of all points, centred on their mean
  bool operator==(const SetAbstractionSpec& o) const;
};

struct Architecture {
  std::string name;                        ///< reference | reference_bimanual | lite
  int points{1024};                        ///< points per cloud P
  int current_channels{4};                 ///< xyz + one manipulation channel per arm
  int arms{1};                             ///< outputs: 9 per arm (3 mm + 6D rotation)
  std::vector<SetAbstractionSpec> levels;  ///< the three set-abstraction layers per tower
  std::vector<int> weightnet_hidden{8, 8};
  int weight_channels{16};  ///< WeightNet output channels
  std::vector<int> densitynet_hidden{16, 8};
  std::vector<int> head_hidden{256, 128, 64};  ///< fc1, fc3, fc4 (the reference's names)
  /// Each point of either cloud also carries its offset to the nearest point of the other
  /// cloud [cm] (three more input channels per tower; see tower_inputs). Off in the
  /// reference: its towers meet only after the global pooling, where millimetre differences
  /// between the clouds are already lost.
  bool cross_offsets{false};
  /// Both clouds are moved so that the current cloud's grasp (the mean of the points its
  /// first manipulation channel marks) is the origin: the towers see the shapes relative to
  /// the grasp, not where the tissue lies in the base frame, and the prediction does not
  /// change when both clouds are shifted together. No new channels. Off in the reference.
  bool grasp_centred{false};

  int outputs() const { return 9 * arms; }
  /// Input channels per point of the current tower: xyz, manipulation, cross offsets.
  int current_features() const { return current_channels + (cross_offsets ? 3 : 0); }
  /// Input channels per point of the goal tower: xyz, cross offsets.
  int goal_features() const { return 3 + (cross_offsets ? 3 : 0); }
  int feature_channels() const { return levels.back().mlp.back(); }
  /// Throws ModelError naming the field when the numbers do not make a network.
  void validate() const;
  bool operator==(const Architecture& o) const;
  bool operator!=(const Architecture& o) const { return !(*this == o); }
  /// One line with every number, for logs and error messages.
  std::string summary() const;
};

/// The reference single-arm network (3.02 M parameters).
Architecture reference_architecture();
/// The reference bimanual network: 5 input channels, 18 outputs.
Architecture reference_bimanual_architecture();
/// The CPU-trainable network of the same family (see docs/policy.md for its sizing).
Architecture lite_architecture();
/// By name: reference, reference_bimanual, lite. Throws ModelError for others.
Architecture architecture_by_name(const std::string& name);

/// `a` with P points per cloud (each level's centres scaled with them, neighbours kept) and
/// every convolution and head layer `width` times as wide (rounded, at least 1): the
/// resolution and capacity levers of the training study.
/// The name stays; model files carry every number, so a loader sees the real shapes.
/// Throws ModelError when the result does not make a network (Architecture::validate).
Architecture resized(Architecture a, int points, double width);

/// `a` with cross offsets on (Architecture::cross_offsets): the correspondence lever.
Architecture with_cross_offsets(Architecture a);
/// `a` with grasp-centred inputs on (Architecture::grasp_centred): the normalisation lever.
Architecture with_grasp_centring(Architecture a);

/// A parameter's name (as in the reference state dict) and shape.
struct ParameterSpec {
  std::string name;
  std::vector<long> shape;
  enum class Kind { kWeight, kBias, kNormWeight, kNormBias } kind{Kind::kWeight};
  long numel() const;
};

/// Every parameter of one member, in the reference state dict's order and naming.
std::vector<ParameterSpec> parameter_specs(const Architecture& arch);
long parameter_count(const Architecture& arch);

}  // namespace tissueguard::policy

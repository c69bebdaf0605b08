#pragma once
// The part of DeformerNet that depends only on the input cloud: farthest point sampling,
// kNN grouping and the inverse kernel density of every set-abstraction layer. Computed
// once per cloud in plain C++ and shared by every ensemble member and every MC-dropout
// sample (the learned layers never change which points are grouped).
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "tissueguard/core/sampling.h"
#include "tissueguard/policy/architecture.h"

namespace tissueguard::policy {

/// The grouping of one set-abstraction layer. Arrays are point-major (channels last).
struct LevelGeometry {
  int inputs{0};                        ///< N: points entering the layer
  int centres{0};                       ///< S (1 for group-all)
  int neighbours{0};                    ///< K (N for group-all)
  std::vector<std::int64_t> group_idx;  ///< S*K indices into the layer's input points
  std::vector<float> offsets;           ///< S*K*3: neighbour xyz - centre xyz [m]
  std::vector<float> density_scale;     ///< S*K: inverse density / its max over the group
  std::vector<float> centre_xyz;        ///< S*3: the layer's output points [m]
};

/// All layers of one tower (the current or the goal cloud).
struct TowerGeometry {
  std::vector<LevelGeometry> levels;
  std::size_t bytes() const;  ///< the arrays' size
};

/// What a level's grouping is made of: the sampled centres, the neighbours' indices and
/// the input points' inverse densities. The offsets, the centres' xyz and the density
/// scales follow from these and the points (expand); about a fifth of the memory, for a
/// trainer that keeps every sample's geometry (1.2 MB a sample for `reference` in full).
struct CompactLevelGeometry {
  int inputs{0}, centres{0}, neighbours{0};
  bool group_all{false};                 ///< one group of every input point, in order
  std::vector<std::int32_t> centre_idx;  ///< S indices into the level's input points
  std::vector<std::int32_t> group_idx;   ///< S*K (empty for group-all)
  std::vector<float> inverse_density;    ///< N: of the level's input points
};

struct CompactTowerGeometry {
  std::vector<float> xyz;  ///< the cloud, point-major [m]
  std::vector<CompactLevelGeometry> levels;
  std::size_t bytes() const;  ///< the arrays' size
};

/// Farthest point sampling is the loop's and the dataset's (tissueguard/core/sampling.h):
/// each layer starts at index 0, as the reference does.
using tissueguard::farthest_point_sample;

/// The `k` nearest of `n` points (point-major xyz) to `query` (3 floats), unordered.
void nearest_neighbours(const float* xyz, int n, const float* query, int k, std::int64_t* out,
                        float* scratch);

/// Inverse Gaussian-kernel density of each point: 1 / mean_j exp(-d_ij^2 / (2 h^2)) / (2.5 h).
std::vector<float> inverse_density(const float* xyz, int n, double bandwidth_m);

/// Cross offsets are given in centimetres: a millimetre offset is then of the order of the
/// coordinates' spread [m], so neither part of the first convolution's input dwarfs the other.
inline constexpr float kCrossOffsetScale = 100.0f;

/// What the two towers take per point, point-major: `current` has arch.current_features()
/// channels per point, `goal` arch.goal_features().
struct TowerInputs {
  std::vector<float> current, goal;
};

/// The towers' inputs from the network's clouds, point-major with arch.points points each
/// (current: arch.current_channels per point, goal: xyz). With arch.cross_offsets each point
/// gets its offset to the nearest point of the other cloud [cm] after its own channels;
/// with arch.grasp_centred both clouds' xyz are taken relative to the current cloud's
/// grasp (grasp_centre); without either, the clouds are copied as they are.
TowerInputs tower_inputs(const Architecture& arch, const float* current, const float* goal);

/// The mean xyz of the points of `current` (point-major, `channels` per point) whose first
/// manipulation channel (index 3) is set; the mean of all points when none is.
std::array<float, 3> grasp_centre(const float* current, int n, int channels);

/// The whole tower's geometry for one cloud given channel-major (x row, y row, z row) with
/// `n` == arch.points columns: expand(compact_tower_geometry(...)).
/// @throw CloudError when n is not arch.points or a coordinate is not finite.
TowerGeometry tower_geometry(const float* xyz_channel_major, int n, const Architecture& arch);

/// The sampling, grouping and densities of tower_geometry, without what follows from them.
/// @throw CloudError as tower_geometry.
CompactTowerGeometry compact_tower_geometry(const float* xyz_channel_major, int n,
                                            const Architecture& arch);

/// The full geometry from its compact form (the same arithmetic as tower_geometry, which
/// is this of compact_tower_geometry: equal to the bit).
TowerGeometry expand(const CompactTowerGeometry& compact);

}  // namespace tissueguard::policy

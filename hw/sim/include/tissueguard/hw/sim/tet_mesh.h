#pragma once
// The tetrahedral mesh of a tissue sample: a structured grid of nodes (along the length x,
// the width y, the thickness z) mapped onto the sample's outline, each grid cell split into six
// tetrahedra (Kuhn's split, conforming across cells). The table is the plane z = 0 of the base
// frame; the sample lies on it, centred on the origin in x and y.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace tissueguard::hw::sim {

/// The outline and size of the sample, and its grid resolution.
struct SlabShape {
  std::string kind{"box"};  ///< box | tapered | irregular | dome
  double length_m{0.15};    ///< along x [m]
  double width_m{0.10};     ///< along y [m]
  double thickness_m{0.025};///< along z [m] (dome: height at the centre)
  double taper{1.0};        ///< tapered: width at x = +L/2 over width at x = -L/2 [-]
  double irregularity{0.0}; ///< irregular: relative amplitude of outline bumps [-]
  double rim_fraction{0.25};///< dome: thickness at the rim over the centre height [-]
  int nx{12}, ny{8}, nz{3}; ///< grid nodes along x, y, z
  std::uint64_t outline_seed{1};  ///< irregular: which outline
};

struct TetMesh {
  std::vector<Eigen::Vector3d> nodes;     ///< rest positions [m]
  std::vector<std::array<int, 4>> tets;   ///< positively oriented (det[b-a, c-a, d-a] > 0)
  std::vector<std::array<int, 3>> surface;///< boundary triangles, counter-clockwise seen from outside
  std::vector<int> top_nodes;             ///< nodes of the top face (grid k = nz-1)
  std::vector<int> bottom_nodes;          ///< nodes of the bottom face (k = 0)
  std::vector<int> edge_nodes;            ///< nodes of the end face x = max (i = nx-1)
  std::vector<std::array<int, 2>> edges;  ///< every tetrahedron edge once
  int nx{0}, ny{0}, nz{0};
  int node_index(int i, int j, int k) const { return (k * ny + j) * nx + i; }
  double volume_m3() const;
  /// Signed volume of tetrahedron t at positions x (positive when not inverted).
  static double signed_volume(const std::array<int, 4>& t, const std::vector<Eigen::Vector3d>& x);
};

/// Builds the mesh; throws ConfigError on a degenerate shape (fewer than 2 nodes a side,
/// non-positive size).
TetMesh make_tet_mesh(const SlabShape& shape);

}  // namespace tissueguard::hw::sim

#include "tissueguard/hw/sim/tet_mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "tissueguard/core/error.h"

namespace tissueguard::hw::sim {

double TetMesh::signed_volume(const std::array<int, 4>& t, const std::vector<Eigen::Vector3d>& x) {
  const Eigen::Vector3d a = x[t[1]] - x[t[0]];
  const Eigen::Vector3d b = x[t[2]] - x[t[0]];
  const Eigen::Vector3d c = x[t[3]] - x[t[0]];
  return a.dot(b.cross(c)) / 6.0;
}

double TetMesh::volume_m3() const {
  double v = 0;
  for (const auto& t : tets) v += signed_volume(t, nodes);
  return v;
}

namespace {

// Maps grid coordinates (u, v in [-1/2, 1/2], w in [0, 1]) to a point of the sample.
struct OutlineMap {
  SlabShape s;
  std::array<double, 4> phase{};
  std::array<double, 4> amp{};

  Eigen::Vector3d operator()(double u, double v, double w) const {
    const double L = s.length_m, W = s.width_m, T = s.thickness_m;
    if (s.kind == "dome") {
      // Square -> disc (elliptical grid mapping), then a spherical cap profile with a rim.
      const double a = 2 * u, b = 2 * v;
      const double x = a * std::sqrt(std::max(0.0, 1 - b * b / 2));
      const double y = b * std::sqrt(std::max(0.0, 1 - a * a / 2));
      const double r2 = std::min(1.0, x * x + y * y);
      const double h = T * std::max(s.rim_fraction, std::sqrt(1 - r2));
      return {x * L / 2, y * W / 2, w * h};
    }
    double width = W;
    if (s.kind == "tapered") width = W * (1 + (s.taper - 1) * (u + 0.5));
    if (s.kind == "irregular") {
      double bump = 0;
      for (int k = 0; k < 4; ++k) bump += amp[k] * std::sin((k + 1) * M_PI * (u + 0.5) + phase[k]);
      width = W * (1 + s.irregularity * bump);
    }
    return {u * L, v * width, w * T};
  }
};

}  // namespace

TetMesh make_tet_mesh(const SlabShape& shape) {
  if (shape.nx < 2 || shape.ny < 2 || shape.nz < 2)
    throw ConfigError("tissue mesh: need at least 2 nodes along each axis, got " +
                      std::to_string(shape.nx) + "x" + std::to_string(shape.ny) + "x" +
                      std::to_string(shape.nz));
  if (!(shape.length_m > 0 && shape.width_m > 0 && shape.thickness_m > 0))
    throw ConfigError("tissue mesh: length, width and thickness must be positive");
  if (shape.kind != "box" && shape.kind != "tapered" && shape.kind != "irregular" &&
      shape.kind != "dome")
    throw ConfigError("tissue mesh: unknown shape '" + shape.kind + "'");

  OutlineMap map{shape, {}, {}};
  std::mt19937_64 rng(shape.outline_seed);
  std::uniform_real_distribution<double> ph(0, 2 * M_PI), am(0.3, 1.0);
  for (int k = 0; k < 4; ++k) {
    map.phase[k] = ph(rng);
    map.amp[k] = am(rng) / (k + 1);
  }

  TetMesh m;
  m.nx = shape.nx;
  m.ny = shape.ny;
  m.nz = shape.nz;
  m.nodes.resize(static_cast<std::size_t>(shape.nx * shape.ny * shape.nz));
  for (int k = 0; k < shape.nz; ++k)
    for (int j = 0; j < shape.ny; ++j)
      for (int i = 0; i < shape.nx; ++i) {
        const double u = double(i) / (shape.nx - 1) - 0.5;
        const double v = double(j) / (shape.ny - 1) - 0.5;
        const double w = double(k) / (shape.nz - 1);
        const int id = m.node_index(i, j, k);
        m.nodes[id] = map(u, v, w);
        if (k == shape.nz - 1) m.top_nodes.push_back(id);
        if (k == 0) m.bottom_nodes.push_back(id);
        if (i == shape.nx - 1) m.edge_nodes.push_back(id);
      }

  // Kuhn's split of each cell: one tetrahedron per ordering of the three axes, all sharing
  // the cell's main diagonal. The same split in every cell makes neighbouring faces agree.
  static const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                  {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int k = 0; k + 1 < shape.nz; ++k)
    for (int j = 0; j + 1 < shape.ny; ++j)
      for (int i = 0; i + 1 < shape.nx; ++i)
        for (const auto& p : perms) {
          int c[3] = {0, 0, 0};
          std::array<int, 4> t{};
          t[0] = m.node_index(i, j, k);
          for (int s = 0; s < 3; ++s) {
            c[p[s]] = 1;
            t[s + 1] = m.node_index(i + c[0], j + c[1], k + c[2]);
          }
          if (TetMesh::signed_volume(t, m.nodes) < 0) std::swap(t[2], t[3]);
          if (TetMesh::signed_volume(t, m.nodes) <= 1e-15)
            throw ConfigError("tissue mesh: degenerate element for shape '" + shape.kind +
                              "' (outline too thin or folded)");
          m.tets.push_back(t);
        }

  // Boundary faces appear in exactly one tetrahedron. Outward orientation for a positive
  // tetrahedron (a, b, c, d): (a, c, b), (a, b, d), (a, d, c), (b, c, d).
  std::map<std::array<int, 3>, std::pair<int, std::array<int, 3>>> faces;
  std::map<std::array<int, 2>, int> edges;
  for (const auto& t : m.tets) {
    const std::array<std::array<int, 3>, 4> f = {{{t[0], t[2], t[1]},
                                                  {t[0], t[1], t[3]},
                                                  {t[0], t[3], t[2]},
                                                  {t[1], t[2], t[3]}}};
    for (const auto& tri : f) {
      auto key = tri;
      std::sort(key.begin(), key.end());
      auto& e = faces[key];
      e.first += 1;
      e.second = tri;
    }
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) edges[{std::min(t[a], t[b]), std::max(t[a], t[b])}] = 1;
  }
  for (const auto& [key, e] : faces)
    if (e.first == 1) m.surface.push_back(e.second);
  for (const auto& [e, one] : edges) m.edges.push_back(e);
  return m;
}

}  // namespace tissueguard::hw::sim

#include "tissueguard/policy/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "knn.h"
#include "simd.h"
#include "tissueguard/core/error.h"

namespace tissueguard::policy {

namespace {

using simd::v16;

// Points as structure of arrays, padded with 16 far-away points so that vector loops may
// read past the end (a padded point is 1e6 m away: its Gaussian weight is 0).
struct Columns {
  std::vector<float> x, y, z;
  int n{0};
  Columns(const float* xyz, int count) : n(count) {
    const std::size_t padded = static_cast<std::size_t>(count) + 16;
    x.assign(padded, 1e6f);
    y.assign(padded, 1e6f);
    z.assign(padded, 1e6f);
    for (int j = 0; j < count; ++j) {
      x[static_cast<std::size_t>(j)] = xyz[3 * j];
      y[static_cast<std::size_t>(j)] = xyz[3 * j + 1];
      z[static_cast<std::size_t>(j)] = xyz[3 * j + 2];
    }
  }
};

// Sum over j of exp(-|p_i - p_j|^2 / (2 h^2)) for every i, each pair evaluated once (the
// kernel is symmetric): row i's vector loop covers j > i and adds each term to j's sum too.
TG_VECTOR_CLONES void kernel_sums(const float* x, const float* y, const float* z, int n,
                                  float inv2h2, float* sums) {
  for (int j = 0; j < n + 16; ++j) sums[j] = 1.0f;  // exp(0): the point itself
  for (int i = 0; i < n; ++i) {
    const float xi = x[i], yi = y[i], zi = z[i];
    v16 row = {};
    for (int j = i + 1; j < n; j += 16) {
      const v16 dx = simd::load<v16>(x + j) - xi, dy = simd::load<v16>(y + j) - yi,
                dz = simd::load<v16>(z + j) - zi;
      const v16 e = simd::exp_nonpositive(-(dx * dx + dy * dy + dz * dz) * inv2h2);
      row += e;
      simd::store(sums + j, simd::load<v16>(sums + j) + e);
    }
    sums[i] += simd::hsum(row);
  }
}

// Squared distances of every point to q (vector loop; padded points are far away).
TG_VECTOR_CLONES void squared_distances(const Columns& c, const float* q, float* out) {
  const float* x = c.x.data();
  const float* y = c.y.data();
  const float* z = c.z.data();
  for (int j = 0; j < c.n; j += 16) {
    const v16 dx = simd::load<v16>(x + j) - q[0], dy = simd::load<v16>(y + j) - q[1],
              dz = simd::load<v16>(z + j) - q[2];
    simd::store(out + j, dx * dx + dy * dy + dz * dz);
  }
}

// Inverse density over points already in columns (tower_geometry shares them with kNN).
std::vector<float> inverse_density(const Columns& c, double bandwidth_m) {
  const int n = c.n;
  const float inv2h2 = static_cast<float>(1.0 / (2.0 * bandwidth_m * bandwidth_m));
  const float norm = static_cast<float>(1.0 / (2.5 * bandwidth_m));
  std::vector<float> sums(static_cast<std::size_t>(n) + 32);
  kernel_sums(c.x.data(), c.y.data(), c.z.data(), n, inv2h2, sums.data());
  std::vector<float> out(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    out[static_cast<std::size_t>(i)] =
        1.0f / (sums[static_cast<std::size_t>(i)] / static_cast<float>(n) * norm);
  return out;
}

}  // namespace

std::vector<float> inverse_density(const float* xyz, int n, double bandwidth_m) {
  return inverse_density(Columns(xyz, n), bandwidth_m);
}

void nearest_neighbours(const float* xyz, int n, const float* query, int k, std::int64_t* out,
                        float* scratch) {
  for (int j = 0; j < n; ++j) {
    const float dx = xyz[3 * j] - query[0], dy = xyz[3 * j + 1] - query[1],
                dz = xyz[3 * j + 2] - query[2];
    scratch[j] = dx * dx + dy * dy + dz * dz;
  }
  detail::smallest_k(scratch, n, k, out);
}

namespace {

void fill_density_scale(LevelGeometry& g, const std::vector<float>& inv) {
  g.density_scale.resize(g.group_idx.size());
  for (int s = 0; s < g.centres; ++s) {
    const std::size_t base = static_cast<std::size_t>(s) * g.neighbours;
    float mx = 0.0f;
    for (int k = 0; k < g.neighbours; ++k) mx = std::max(mx, inv[g.group_idx[base + k]]);
    for (int k = 0; k < g.neighbours; ++k)
      g.density_scale[base + k] = inv[g.group_idx[base + k]] / mx;
  }
}

}  // namespace

CompactTowerGeometry compact_tower_geometry(const float* xyz_cm, int n, const Architecture& arch) {
  if (n != arch.points)
    throw CloudError("cloud has " + std::to_string(n) + " points, the network expects " +
                     std::to_string(arch.points));
  CompactTowerGeometry t;
  t.xyz.resize(static_cast<std::size_t>(3 * n));
  for (int j = 0; j < n; ++j)
    for (int c = 0; c < 3; ++c) {
      const float v = xyz_cm[static_cast<std::size_t>(c) * n + j];
      if (!std::isfinite(v))
        throw CloudError("cloud point " + std::to_string(j) + " is not finite");
      t.xyz[static_cast<std::size_t>(3 * j + c)] = v;
    }
  std::vector<float> pts = t.xyz;
  std::vector<std::int64_t> idx;
  for (const auto& spec : arch.levels) {
    CompactLevelGeometry g;
    g.inputs = n;
    g.group_all = spec.group_all;
    const Columns columns(pts.data(), n);
    g.inverse_density = inverse_density(columns, spec.bandwidth_m);
    if (spec.group_all) {  // the last level (Architecture::validate)
      g.centres = 1;
      g.neighbours = n;
      t.levels.push_back(std::move(g));
      break;
    }
    g.centres = spec.centres;
    g.neighbours = spec.neighbours;
    const auto fps = farthest_point_sample(pts.data(), n, g.centres, 0);
    g.centre_idx.assign(fps.begin(), fps.end());
    idx.resize(static_cast<std::size_t>(g.centres) * g.neighbours);
    detail::group_nearest(columns.x.data(), columns.y.data(), columns.z.data(), n, fps.data(),
                          g.centres, g.neighbours, idx.data());
    g.group_idx.assign(idx.begin(), idx.end());
    std::vector<float> centres(static_cast<std::size_t>(3 * g.centres));
    for (int s = 0; s < g.centres; ++s)
      std::copy_n(&pts[static_cast<std::size_t>(3 * fps[s])], 3,
                  &centres[static_cast<std::size_t>(3 * s)]);
    pts = std::move(centres);
    n = g.centres;
    t.levels.push_back(std::move(g));
  }
  return t;
}

TowerGeometry expand(const CompactTowerGeometry& compact) {
  TowerGeometry t;
  std::vector<float> pts = compact.xyz;
  for (const CompactLevelGeometry& c : compact.levels) {
    const int n = c.inputs;
    LevelGeometry g;
    g.inputs = n;
    g.centres = c.centres;
    g.neighbours = c.neighbours;
    if (c.group_all) {
      g.group_idx.resize(static_cast<std::size_t>(n));
      std::iota(g.group_idx.begin(), g.group_idx.end(), 0);
      double m[3] = {0, 0, 0};
      for (int j = 0; j < n; ++j)
        for (int d = 0; d < 3; ++d) m[d] += pts[static_cast<std::size_t>(3 * j + d)];
      g.centre_xyz = {static_cast<float>(m[0] / n), static_cast<float>(m[1] / n),
                      static_cast<float>(m[2] / n)};
      g.offsets.resize(static_cast<std::size_t>(3 * n));
      for (int j = 0; j < n; ++j)
        for (int d = 0; d < 3; ++d)
          g.offsets[static_cast<std::size_t>(3 * j + d)] =
              pts[static_cast<std::size_t>(3 * j + d)] - g.centre_xyz[static_cast<std::size_t>(d)];
    } else {
      g.group_idx.assign(c.group_idx.begin(), c.group_idx.end());
      g.centre_xyz.resize(static_cast<std::size_t>(3 * g.centres));
      g.offsets.resize(g.group_idx.size() * 3);
      for (int s = 0; s < g.centres; ++s) {
        const float* centre =
            &pts[static_cast<std::size_t>(3 * c.centre_idx[static_cast<std::size_t>(s)])];
        std::copy(centre, centre + 3, &g.centre_xyz[static_cast<std::size_t>(3 * s)]);
        const std::int64_t* idx = &g.group_idx[static_cast<std::size_t>(s) * g.neighbours];
        for (int k = 0; k < g.neighbours; ++k)
          for (int d = 0; d < 3; ++d)
            g.offsets[(static_cast<std::size_t>(s) * g.neighbours + k) * 3 + d] =
                pts[static_cast<std::size_t>(3 * idx[k] + d)] - centre[d];
      }
    }
    fill_density_scale(g, c.inverse_density);
    pts = g.centre_xyz;
    t.levels.push_back(std::move(g));
  }
  return t;
}

TowerGeometry tower_geometry(const float* xyz_cm, int n, const Architecture& arch) {
  return expand(compact_tower_geometry(xyz_cm, n, arch));
}

std::size_t CompactTowerGeometry::bytes() const {
  std::size_t b = xyz.size() * sizeof(float);
  for (const CompactLevelGeometry& l : levels)
    b += (l.centre_idx.size() + l.group_idx.size()) * sizeof(std::int32_t) +
         l.inverse_density.size() * sizeof(float);
  return b;
}

std::size_t TowerGeometry::bytes() const {
  std::size_t b = 0;
  for (const LevelGeometry& l : levels)
    b += l.group_idx.size() * sizeof(std::int64_t) +
         (l.offsets.size() + l.density_scale.size() + l.centre_xyz.size()) * sizeof(float);
  return b;
}

std::array<float, 3> grasp_centre(const float* current, int n, int channels) {
  double sum[3] = {0, 0, 0}, all[3] = {0, 0, 0};
  int marked = 0;
  for (int j = 0; j < n; ++j) {
    const float* p = current + static_cast<std::ptrdiff_t>(j) * channels;
    const bool grasp = channels > 3 && p[3] > 0.5f;
    marked += grasp ? 1 : 0;
    for (int c = 0; c < 3; ++c) {
      all[c] += p[c];
      if (grasp) sum[c] += p[c];
    }
  }
  const double* s = marked > 0 ? sum : all;
  const double count = marked > 0 ? marked : std::max(n, 1);
  return {static_cast<float>(s[0] / count), static_cast<float>(s[1] / count),
          static_cast<float>(s[2] / count)};
}

TowerInputs tower_inputs(const Architecture& arch, const float* current, const float* goal) {
  const int n = arch.points, cc = arch.current_channels;
  const int fc = arch.current_features(), fg = arch.goal_features();
  TowerInputs t;
  t.current.resize(static_cast<std::size_t>(n) * fc);
  t.goal.resize(static_cast<std::size_t>(n) * fg);
  for (int j = 0; j < n; ++j) {
    std::copy(current + j * cc, current + (j + 1) * cc,
              &t.current[static_cast<std::size_t>(j) * fc]);
    std::copy(goal + j * 3, goal + (j + 1) * 3, &t.goal[static_cast<std::size_t>(j) * fg]);
  }
  if (arch.grasp_centred) {
    const auto o = grasp_centre(current, n, cc);
    for (int j = 0; j < n; ++j)
      for (int c = 0; c < 3; ++c) {
        t.current[static_cast<std::size_t>(j) * fc + c] -= o[static_cast<std::size_t>(c)];
        t.goal[static_cast<std::size_t>(j) * fg + c] -= o[static_cast<std::size_t>(c)];
      }
  }
  if (!arch.cross_offsets) return t;
  std::vector<float> cur_xyz(static_cast<std::size_t>(3 * n));
  for (int j = 0; j < n; ++j)
    for (int c = 0; c < 3; ++c) cur_xyz[static_cast<std::size_t>(3 * j + c)] = current[j * cc + c];
  const Columns cur_cols(cur_xyz.data(), n), goal_cols(goal, n);
  std::vector<float> d(static_cast<std::size_t>(n) + 16);
  // Each point of `from` gets (nearest point of `to`) - itself in its last three channels.
  auto offsets = [&](const Columns& to, const float* from, int stride, std::vector<float>& out,
                     int features) {
    for (int i = 0; i < n; ++i) {
      const float* q = from + static_cast<std::ptrdiff_t>(i) * stride;
      squared_distances(to, q, d.data());
      const auto best =
          static_cast<std::size_t>(std::min_element(d.begin(), d.begin() + n) - d.begin());
      float* o =
          &out[static_cast<std::size_t>(i) * features + static_cast<std::size_t>(features - 3)];
      o[0] = (to.x[best] - q[0]) * kCrossOffsetScale;
      o[1] = (to.y[best] - q[1]) * kCrossOffsetScale;
      o[2] = (to.z[best] - q[2]) * kCrossOffsetScale;
    }
  };
  offsets(goal_cols, current, cc, t.current, fc);
  offsets(cur_cols, goal, 3, t.goal, fg);
  return t;
}

}  // namespace tissueguard::policy

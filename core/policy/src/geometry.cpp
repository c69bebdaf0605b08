#include "tissueguard/policy/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "tissueguard/core/error.h"

namespace tissueguard::policy {

std::vector<int> farthest_point_sample(const float* xyz, int n, int count, int start) {
  std::vector<int> out(static_cast<std::size_t>(count));
  std::vector<float> dist(static_cast<std::size_t>(n), 1e10f);
  int farthest = start;
  for (int i = 0; i < count; ++i) {
    out[static_cast<std::size_t>(i)] = farthest;
    const float cx = xyz[3 * farthest], cy = xyz[3 * farthest + 1], cz = xyz[3 * farthest + 2];
    float best = -1.0f;
    int best_j = 0;
    for (int j = 0; j < n; ++j) {
      const float dx = xyz[3 * j] - cx, dy = xyz[3 * j + 1] - cy, dz = xyz[3 * j + 2] - cz;
      const float d = dx * dx + dy * dy + dz * dz;
      float& dj = dist[static_cast<std::size_t>(j)];
      if (d < dj) dj = d;
      if (dj > best) {
        best = dj;
        best_j = j;
      }
    }
    farthest = best_j;
  }
  return out;
}

void nearest_neighbours(const float* xyz, int n, const float* query, int k, std::int64_t* out,
                        float* scratch) {
  for (int j = 0; j < n; ++j) {
    const float dx = xyz[3 * j] - query[0], dy = xyz[3 * j + 1] - query[1],
                dz = xyz[3 * j + 2] - query[2];
    scratch[j] = dx * dx + dy * dy + dz * dz;
  }
  // A k-element max-heap of (distance, index): one pass, O(n log k).
  std::vector<std::pair<float, int>> heap;
  heap.reserve(static_cast<std::size_t>(k));
  for (int j = 0; j < n; ++j) {
    if (static_cast<int>(heap.size()) < k) {
      heap.emplace_back(scratch[j], j);
      std::push_heap(heap.begin(), heap.end());
    } else if (scratch[j] < heap.front().first) {
      std::pop_heap(heap.begin(), heap.end());
      heap.back() = {scratch[j], j};
      std::push_heap(heap.begin(), heap.end());
    }
  }
  for (int i = 0; i < k; ++i) out[i] = heap[static_cast<std::size_t>(i)].second;
}

std::vector<float> inverse_density(const float* xyz, int n, double bandwidth_m) {
  const float inv2h2 = static_cast<float>(1.0 / (2.0 * bandwidth_m * bandwidth_m));
  const float norm = static_cast<float>(1.0 / (2.5 * bandwidth_m));
  std::vector<float> x(static_cast<std::size_t>(n)), y(x.size()), z(x.size()), row(x.size());
  for (int j = 0; j < n; ++j) {
    x[j] = xyz[3 * j];
    y[j] = xyz[3 * j + 1];
    z[j] = xyz[3 * j + 2];
  }
  std::vector<float> out(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const float xi = x[i], yi = y[i], zi = z[i];
    // Structure of arrays so that this loop and its expf vectorise.
    for (int j = 0; j < n; ++j) {
      const float dx = x[j] - xi, dy = y[j] - yi, dz = z[j] - zi;
      row[j] = std::exp(-(dx * dx + dy * dy + dz * dz) * inv2h2);
    }
    float sum = 0.0f;
    for (int j = 0; j < n; ++j) sum += row[j];
    out[i] = 1.0f / (sum / static_cast<float>(n) * norm);
  }
  return out;
}

namespace {

void fill_density_scale(LevelGeometry& g, const std::vector<float>& inv) {
  g.density_scale.resize(g.group_idx.size());
  for (int s = 0; s < g.centres; ++s) {
    const std::size_t base = static_cast<std::size_t>(s) * g.neighbours;
    float mx = 0.0f;
    for (int k = 0; k < g.neighbours; ++k) mx = std::max(mx, inv[g.group_idx[base + k]]);
    for (int k = 0; k < g.neighbours; ++k) g.density_scale[base + k] = inv[g.group_idx[base + k]] / mx;
  }
}

}  // namespace

TowerGeometry tower_geometry(const float* xyz_cm, int n, const Architecture& arch) {
  if (n != arch.points)
    throw CloudError("cloud has " + std::to_string(n) + " points, the network expects " +
                     std::to_string(arch.points));
  std::vector<float> pts(static_cast<std::size_t>(3 * n));
  for (int j = 0; j < n; ++j)
    for (int c = 0; c < 3; ++c) {
      const float v = xyz_cm[static_cast<std::size_t>(c) * n + j];
      if (!std::isfinite(v)) throw CloudError("cloud point " + std::to_string(j) + " is not finite");
      pts[static_cast<std::size_t>(3 * j + c)] = v;
    }
  TowerGeometry t;
  std::vector<float> scratch;
  for (const auto& spec : arch.levels) {
    LevelGeometry g;
    g.inputs = n;
    const auto inv = inverse_density(pts.data(), n, spec.bandwidth_m);
    if (spec.group_all) {
      g.centres = 1;
      g.neighbours = n;
      g.group_idx.resize(static_cast<std::size_t>(n));
      std::iota(g.group_idx.begin(), g.group_idx.end(), 0);
      double m[3] = {0, 0, 0};
      for (int j = 0; j < n; ++j)
        for (int c = 0; c < 3; ++c) m[c] += pts[static_cast<std::size_t>(3 * j + c)];
      g.centre_xyz = {static_cast<float>(m[0] / n), static_cast<float>(m[1] / n),
                      static_cast<float>(m[2] / n)};
      g.offsets.resize(static_cast<std::size_t>(3 * n));
      for (int j = 0; j < n; ++j)
        for (int c = 0; c < 3; ++c)
          g.offsets[static_cast<std::size_t>(3 * j + c)] = pts[static_cast<std::size_t>(3 * j + c)] - g.centre_xyz[c];
    } else {
      g.centres = spec.centres;
      g.neighbours = spec.neighbours;
      const auto fps = farthest_point_sample(pts.data(), n, g.centres, 0);
      g.centre_xyz.resize(static_cast<std::size_t>(3 * g.centres));
      g.group_idx.resize(static_cast<std::size_t>(g.centres) * g.neighbours);
      g.offsets.resize(g.group_idx.size() * 3);
      scratch.resize(static_cast<std::size_t>(n));
      for (int s = 0; s < g.centres; ++s) {
        const float* c = &pts[static_cast<std::size_t>(3 * fps[s])];
        std::copy(c, c + 3, &g.centre_xyz[static_cast<std::size_t>(3 * s)]);
        std::int64_t* idx = &g.group_idx[static_cast<std::size_t>(s) * g.neighbours];
        nearest_neighbours(pts.data(), n, c, g.neighbours, idx, scratch.data());
        for (int k = 0; k < g.neighbours; ++k)
          for (int d = 0; d < 3; ++d)
            g.offsets[(static_cast<std::size_t>(s) * g.neighbours + k) * 3 + d] =
                pts[static_cast<std::size_t>(3 * idx[k] + d)] - c[d];
      }
    }
    fill_density_scale(g, inv);
    pts = g.centre_xyz;
    n = g.centres;
    t.levels.push_back(std::move(g));
  }
  return t;
}

}  // namespace tissueguard::policy

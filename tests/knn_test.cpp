// The vector k-nearest selection of the set-abstraction grouping (core/policy/src/knn.h)
// against the one-pass max-heap it replaced, which is the judge: the same set of indices
// for every size the architectures use, and on ties at the k-th distance the lower indices.
#include "knn.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "tissueguard/core/sampling.h"

using tissueguard::policy::detail::group_nearest;
using tissueguard::policy::detail::smallest_k;

namespace {

// The selection before the vector one: a k-element max-heap of (distance, index).
std::vector<std::int64_t> heap_k(const std::vector<float>& d, int k) {
  std::vector<std::pair<float, int>> heap;
  for (int j = 0; j < static_cast<int>(d.size()); ++j) {
    const float v = d[static_cast<std::size_t>(j)];
    if (static_cast<int>(heap.size()) < k) {
      heap.emplace_back(v, j);
      std::push_heap(heap.begin(), heap.end());
    } else if (v < heap.front().first) {
      std::pop_heap(heap.begin(), heap.end());
      heap.back() = {v, j};
      std::push_heap(heap.begin(), heap.end());
    }
  }
  std::vector<std::int64_t> out;
  for (const auto& e : heap) out.push_back(e.second);
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::int64_t> vector_k(const std::vector<float>& d, int k) {
  std::vector<std::int64_t> out(static_cast<std::size_t>(k), -1);
  smallest_k(d.data(), static_cast<int>(d.size()), k, out.data());
  std::sort(out.begin(), out.end());
  return out;
}

// A random slab's points as padded columns (16 far-away points after the last, as
// geometry.cpp lays them out) and point-major.
struct Cloud {
  std::vector<float> x, y, z, xyz;
  int n{0};
};

Cloud slab_cloud(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(-0.06f, 0.06f), uy(-0.04f, 0.04f), uz(0.0f, 0.02f);
  Cloud c;
  c.n = n;
  c.x.assign(static_cast<std::size_t>(n) + 16, 1e6f);
  c.y = c.x;
  c.z = c.x;
  for (int j = 0; j < n; ++j) {
    const auto a = static_cast<std::size_t>(j);
    c.x[a] = ux(rng);
    c.y[a] = uy(rng);
    c.z[a] = uz(rng);
    c.xyz.insert(c.xyz.end(), {c.x[a], c.y[a], c.z[a]});
  }
  return c;
}

// Each centre's group of a grouping [count][k], sorted.
std::vector<std::vector<std::int64_t>> groups(const std::vector<std::int64_t>& idx, int k) {
  std::vector<std::vector<std::int64_t>> out;
  for (std::size_t s = 0; s < idx.size(); s += static_cast<std::size_t>(k)) {
    out.emplace_back(idx.begin() + static_cast<long>(s), idx.begin() + static_cast<long>(s) + k);
    std::sort(out.back().begin(), out.back().end());
  }
  return out;
}

// Squared distances of a random slab's points to each of its first `centres` points.
std::vector<std::vector<float>> slab_distances(int n, int centres, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(-0.06f, 0.06f), uy(-0.04f, 0.04f), uz(0.0f, 0.02f);
  std::vector<float> x(static_cast<std::size_t>(n)), y(x), z(x);
  for (int j = 0; j < n; ++j) {
    x[static_cast<std::size_t>(j)] = ux(rng);
    y[static_cast<std::size_t>(j)] = uy(rng);
    z[static_cast<std::size_t>(j)] = uz(rng);
  }
  std::vector<std::vector<float>> out;
  for (int s = 0; s < centres; ++s) {
    std::vector<float> d(static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j) {
      const auto a = static_cast<std::size_t>(j), b = static_cast<std::size_t>(s);
      const float dx = x[a] - x[b], dy = y[a] - y[b], dz = z[a] - z[b];
      d[a] = dx * dx + dy * dy + dz * dz;
    }
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace

TEST_CASE("the vector kNN selection keeps the heap's neighbours at every size the networks use") {
  // (points, k): reference sa1 and sa2, lite sa1 and sa2, and the edges (k = n, k = 1, a
  // tail shorter than one vector).
  const std::pair<int, int> sizes[] = {{1024, 32}, {512, 64}, {256, 16}, {64, 16},
                                       {16, 16},   {37, 37},  {1000, 1}, {23, 5}};
  for (const auto& [n, k] : sizes) {
    CAPTURE(n);
    CAPTURE(k);
    int centre = 0;
    for (const auto& d : slab_distances(n, std::min(n, 40), 11u + static_cast<unsigned>(n))) {
      CAPTURE(centre);
      CHECK(vector_k(d, k) == heap_k(d, k));
      ++centre;
    }
  }
}

TEST_CASE("on ties at the k-th distance the vector kNN selection keeps the lower indices") {
  // Five distinct distances over 300 points: every cut falls inside a run of equal ones.
  std::vector<float> d(300);
  for (std::size_t j = 0; j < d.size(); ++j) d[j] = static_cast<float>((j * 7) % 5);
  for (int k : {1, 7, 32, 61, 64, 150, 299}) {
    CAPTURE(k);
    const auto got = vector_k(d, k);
    CHECK(got == heap_k(d, k));
    // By hand: all of the smaller distances, then the lowest indices of the k-th.
    std::vector<std::pair<float, std::int64_t>> pairs;
    for (std::size_t j = 0; j < d.size(); ++j)
      pairs.emplace_back(d[j], static_cast<std::int64_t>(j));
    std::sort(pairs.begin(), pairs.end());
    std::vector<std::int64_t> want;
    for (int i = 0; i < k; ++i) want.push_back(pairs[static_cast<std::size_t>(i)].second);
    std::sort(want.begin(), want.end());
    CHECK(got == want);
  }
}

TEST_CASE("the vector kNN selection finds near points that come last") {
  // Distances falling with the index: every point improves on the ones before it, the
  // worst order for a threshold that only falls (each vector of them passes).
  std::vector<float> d(1024);
  for (std::size_t j = 0; j < d.size(); ++j) d[j] = static_cast<float>(d.size() - j);
  const auto got = vector_k(d, 32);
  CHECK(got == heap_k(d, 32));
  CHECK(got.front() == 1024 - 32);
}

TEST_CASE("the kNN grouping bounded by earlier centres keeps the heap's neighbours") {
  // (points, centres, k) of reference sa1 and sa2, lite sa1 and sa2, and k = n.
  struct Size {
    int n, centres, k;
  };
  for (const Size sz : {Size{1024, 512, 32}, Size{512, 128, 64}, Size{256, 64, 16},
                        Size{64, 16, 16}, Size{37, 12, 37}}) {
    CAPTURE(sz.n);
    CAPTURE(sz.k);
    const Cloud c = slab_cloud(sz.n, 5u + static_cast<unsigned>(sz.n));
    // The centres in farthest-point order, as the layers take them.
    const std::vector<int> fps = tissueguard::farthest_point_sample(c.xyz.data(), sz.n, sz.centres);
    const auto cells = static_cast<std::size_t>(sz.centres) * static_cast<std::size_t>(sz.k);
    std::vector<std::int64_t> bounded(cells), plain(cells);
    std::vector<float> d(static_cast<std::size_t>(sz.centres) * static_cast<std::size_t>(sz.n));
    group_nearest(c.x.data(), c.y.data(), c.z.data(), sz.n, fps.data(), sz.centres, sz.k,
                  bounded.data(), true, d.data());
    group_nearest(c.x.data(), c.y.data(), c.z.data(), sz.n, fps.data(), sz.centres, sz.k,
                  plain.data(), false);
    const auto got = groups(bounded, sz.k);
    CHECK(got == groups(plain, sz.k));
    for (int s = 0; s < sz.centres; ++s) {
      CAPTURE(s);
      const auto row = d.begin() + static_cast<long>(s) * sz.n;
      CHECK(got[static_cast<std::size_t>(s)] == heap_k(std::vector<float>(row, row + sz.n), sz.k));
    }
  }
}

TEST_CASE("the bounded kNN grouping keeps the lower indices where points coincide") {
  // 300 points at 5 places: each centre's bound from a coinciding earlier centre is 0, and
  // every cut falls inside a run of equal distances.
  const int n = 300, k = 70;
  Cloud c;
  c.n = n;
  c.x.assign(n + 16, 1e6f);
  c.y = c.x;
  c.z = c.x;
  for (int j = 0; j < n; ++j) {
    c.x[static_cast<std::size_t>(j)] = 0.01f * static_cast<float>((j * 7) % 5);
    c.y[static_cast<std::size_t>(j)] = 0.0f;
    c.z[static_cast<std::size_t>(j)] = 0.0f;
  }
  const std::vector<int> centres = {0, 1, 2, 3, 4, 5, 6, 10, 299};
  const int count = static_cast<int>(centres.size());
  std::vector<std::int64_t> idx(static_cast<std::size_t>(count * k));
  std::vector<float> d(static_cast<std::size_t>(count * n));
  group_nearest(c.x.data(), c.y.data(), c.z.data(), n, centres.data(), count, k, idx.data(), true,
                d.data());
  const auto got = groups(idx, k);
  for (int s = 0; s < count; ++s) {
    const auto row = d.begin() + static_cast<long>(s) * n;
    CHECK(got[static_cast<std::size_t>(s)] == heap_k(std::vector<float>(row, row + n), k));
  }
}

TEST_CASE("a bound that too few distances are below does not change the kNN selection") {
  for (const auto& d : slab_distances(512, 8, 3u)) {
    std::vector<std::int64_t> out(64);
    // Below the least distance but one: one point passes, 64 are wanted.
    const float kth = smallest_k(d.data(), 512, 64, out.data(), 1e-12f);
    std::sort(out.begin(), out.end());
    CHECK(out == heap_k(d, 64));
    float want = 0;
    for (std::int64_t j : out) want = std::max(want, d[static_cast<std::size_t>(j)]);
    CHECK(kth == want);
  }
}

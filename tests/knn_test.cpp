// The vector k-nearest selection of the set-abstraction grouping (core/policy/src/knn.h)
// against the one-pass max-heap it replaced, which is the judge: the same set of indices
// for every size the architectures use, and on ties at the k-th distance the lower indices.
#include "knn.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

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
